// Loading the 64-byte capsule records of a CapsuleBuffer into SIMD registers, one pair per lane:
// shared by the exact batch kernel (backends/exact) and the batch result check (core). Also what
// the kernels that fill capsules in lanes share (core's buffer refill, kinematics' lanes): a
// Capsule's layout and the buffer's 1/|d|^2 rule. Compiled
// once per Highway target by each file that includes it after hwy/foreach_target.h, hence the
// toggling include guard instead of #pragma once. Requires Google Highway.
//
// Pairs index capsules in any order, so the fields of one vector of pairs are not consecutive in
// memory. A hardware gather moves well under one double per cycle (see capsule_buffer.hpp); one
// aligned load per capsule record and an in-register transpose cost about as much as the
// arithmetic of a pair.

#if defined(CAPWATCH_CORE_SIMD_CAPSULE_RECORDS_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef CAPWATCH_CORE_SIMD_CAPSULE_RECORDS_INL_H_
#undef CAPWATCH_CORE_SIMD_CAPSULE_RECORDS_INL_H_
#else
#define CAPWATCH_CORE_SIMD_CAPSULE_RECORDS_INL_H_
#endif

#include "capwatch/core/capsule.hpp"
#include "capwatch/core/capsule_buffer.hpp"

#include <hwy/highway.h>

#include <cstddef>
#include <cstdint>
#include <limits>

HWY_BEFORE_NAMESPACE();
namespace capwatch {
namespace simd_records {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

constexpr std::size_t kFields = CapsuleBuffer::kRecordDoubles;

/// The doubles of a Capsule, in its order: p0 x, y, z, p1 x, y, z, radius (the kernels that read
/// or write Capsule arrays as vectors rely on it).
constexpr std::size_t kCapsuleDoubles = 7;
static_assert(sizeof(Capsule) == kCapsuleDoubles * sizeof(double),
              "a Capsule is its seven doubles, without padding");

/// CapsuleBuffer::inverse_length_sq on lanes, bit for bit: 1/|d|^2, and 0 for a point (|d|^2 not
/// above 0, NaN included) and where the quotient overflows.
template <class D>
HWY_INLINE hn::Vec<D> InverseLengthSq(D d, hn::Vec<D> length_sq) {
  const auto segment = hn::Gt(length_sq, hn::Zero(d));
  const auto inv =
      hn::IfThenElseZero(segment, hn::Div(hn::Set(d, 1.0), hn::IfThenElse(segment, length_sq,
                                                                          hn::Set(d, 1.0))));
  return hn::IfThenElseZero(hn::Le(inv, hn::Set(d, std::numeric_limits<double>::max())), inv);
}

// In-place transpose of kN vectors of kN doubles: afterwards v[f] lane k is what v[k] lane f was.
// The cheapest shuffles of each width (one instruction each, no index vectors): lane pairs within
// 128-bit blocks, then 128-bit blocks, then 256-bit halves.
template <class D, std::size_t kN>
HWY_INLINE void Transpose(D d, hn::Vec<D> (&v)[kN]) {
  (void)d;
  (void)v;
#if HWY_TARGET != HWY_SCALAR  // one lane: nothing to do
  // Lane pairs: t[2m] = (v[2m][0], v[2m+1][0], v[2m][2], v[2m+1][2], ...), t[2m+1] the odd lanes.
  hn::Vec<D> t[kN];
  for (std::size_t m = 0; m < kN / 2; ++m) {
    t[2 * m] = hn::InterleaveLower(d, v[2 * m], v[2 * m + 1]);
    t[2 * m + 1] = hn::InterleaveUpper(d, v[2 * m], v[2 * m + 1]);
  }
#if HWY_MAX_BYTES == 16
  for (std::size_t k = 0; k < kN; ++k) v[k] = t[k];
#elif HWY_MAX_BYTES == 32
  // Halves: field f (f < 2) of rows 0-1 in t[f] low, rows 2-3 in t[2 + f] low; f + 2 in the highs.
  v[0] = hn::ConcatLowerLower(d, t[2], t[0]);
  v[1] = hn::ConcatLowerLower(d, t[3], t[1]);
  v[2] = hn::ConcatUpperUpper(d, t[2], t[0]);
  v[3] = hn::ConcatUpperUpper(d, t[3], t[1]);
#elif HWY_MAX_BYTES == 64
  // Blocks: u[...] puts rows 0-1 and 2-3 (or 4-5 and 6-7) side by side in adjacent blocks.
  hn::Vec<D> u[kN];
  for (std::size_t q = 0; q < 2; ++q) {    // rows 0-3, rows 4-7
    for (std::size_t f = 0; f < 2; ++f) {  // even, odd fields
      const hn::Vec<D> lo = t[4 * q + f], hi = t[4 * q + 2 + f];
      u[4 * q + f] = hn::OddEvenBlocks(hn::SwapAdjacentBlocks(hi), lo);      // fields f, f + 4
      u[4 * q + 2 + f] = hn::OddEvenBlocks(hi, hn::SwapAdjacentBlocks(lo));  // fields f + 2, f + 6
    }
  }
  // Halves: rows 0-3 in the low half, rows 4-7 in the high half.
  for (std::size_t f = 0; f < 4; ++f) {
    v[f] = hn::ConcatLowerLower(d, u[4 + f], u[f]);
    v[f + 4] = hn::ConcatUpperUpper(d, u[4 + f], u[f]);
  }
#else
#error "unexpected vector width"
#endif
#endif  // HWY_TARGET != HWY_SCALAR
}

// fields[f] lane k = record field f of capsule pairs[k].*side (side: &PairIndex::a or ::b), for the
// Lanes(d) pairs of one vector: per block of kN fields, kN aligned loads (one per capsule) and a
// kN x kN transpose.
template <class D>
HWY_INLINE void LoadRecords(D d, const double* HWY_RESTRICT records,
                            const PairIndex* HWY_RESTRICT pairs, std::uint32_t PairIndex::*side,
                            hn::Vec<D> (&fields)[kFields]) {
  constexpr std::size_t kN = hn::MaxLanes(D());
  static_assert(kFields % kN == 0, "a record is a whole number of vectors");
  for (std::size_t block = 0; block < kFields / kN; ++block) {
    hn::Vec<D> v[kN];
    for (std::size_t k = 0; k < kN; ++k) {
      v[k] = hn::Load(d, records + kFields * std::size_t{pairs[k].*side} + block * kN);
    }
    Transpose(d, v);
    for (std::size_t k = 0; k < kN; ++k) fields[block * kN + k] = v[k];
  }
}

// NOLINTNEXTLINE(google-readability-namespace-comments)
}  // namespace HWY_NAMESPACE
}  // namespace simd_records
}  // namespace capwatch
HWY_AFTER_NAMESPACE();

#endif  // include guard toggle
