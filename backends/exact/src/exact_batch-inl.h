// The SIMD kernel of the exact method, one pair per lane; compiled once per Highway target by
// exact_batch.cpp (hwy/foreach_target.h re-includes this file with a different HWY_TARGET each
// time, hence the toggling include guard instead of #pragma once).
//
// The arithmetic is segment_kernel.hpp's, operation for operation (see there and exact.cpp for why
// it is exact). It has no data-dependent branch at all: the method needs none (clamps are Min/Max),
// and the one guard (parallel or degenerate, |da x db|^2 = 0) is a mask. Per pair it reads the
// 64-byte record of each capsule (CapsuleBuffer::records: 8 doubles, one aligned load per lane
// width) and transposes the records of one vector of pairs in registers, which is four times
// cheaper than gathering the same doubles from the arrays (see capsule_buffer.hpp). With the
// points it also gathers the p1 arrays, for endpoints that are bit-exact. It allocates nothing.

#if defined(CAPWATCH_BACKENDS_EXACT_BATCH_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef CAPWATCH_BACKENDS_EXACT_BATCH_INL_H_
#undef CAPWATCH_BACKENDS_EXACT_BATCH_INL_H_
#else
#define CAPWATCH_BACKENDS_EXACT_BATCH_INL_H_
#endif

#include "exact_batch.hpp"

#include <hwy/highway.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

HWY_BEFORE_NAMESPACE();
namespace capwatch {
namespace exact_batch {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

static_assert(sizeof(PairIndex) == sizeof(std::uint64_t) && alignof(PairIndex) == 4,
              "pairs are loaded as one 64-bit lane each: a in the low half, b in the high half");

constexpr std::size_t kFields = CapsuleBuffer::kRecordDoubles;

// In-place transpose of kN vectors of kN doubles: afterwards v[f] lane k is what v[k] lane f was.
// The cheapest shuffles of each width (one instruction each, no index vectors): lane pairs within
// 128-bit blocks, then 128-bit blocks, then 256-bit halves.
template <class D, std::size_t kN>
HWY_INLINE void Transpose(D d, hn::Vec<D> (&v)[kN]) {
  (void)d;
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

// Pairs [i, i + Lanes(d)) of `pairs`: distances (and points) written to `out` at those entries.
template <bool kWithPoints, class D>
HWY_INLINE void PairLanes(D d, const Arrays& arr, const PairIndex* HWY_RESTRICT pairs,
                          std::size_t i, const Outputs& out) {
  using RF = CapsuleBuffer::RecordField;
  hn::Vec<D> fa[kFields], fb[kFields];
  LoadRecords(d, arr.records, pairs + i, &PairIndex::a, fa);
  LoadRecords(d, arr.records, pairs + i, &PairIndex::b, fb);
  const auto a0x = fa[RF::kRecordP0x], a0y = fa[RF::kRecordP0y], a0z = fa[RF::kRecordP0z];
  const auto b0x = fb[RF::kRecordP0x], b0y = fb[RF::kRecordP0y], b0z = fb[RF::kRecordP0z];
  const auto dax = fa[RF::kRecordDx], day = fa[RF::kRecordDy], daz = fa[RF::kRecordDz];
  const auto dbx = fb[RF::kRecordDx], dby = fb[RF::kRecordDy], dbz = fb[RF::kRecordDz];
  const auto inv_aa = fa[RF::kRecordInvLengthSq];
  const auto inv_bb = fb[RF::kRecordInvLengthSq];

  // r = b0 - a0: the problem in the frame at a0.
  const auto rx = hn::Sub(b0x, a0x);
  const auto ry = hn::Sub(b0y, a0y);
  const auto rz = hn::Sub(b0z, a0z);

  // s_line = ((r x db) . n) / |n|^2 with n = da x db (cross-product form, see exact.cpp).
  const auto nx = hn::MulSub(day, dbz, hn::Mul(daz, dby));
  const auto ny = hn::MulSub(daz, dbx, hn::Mul(dax, dbz));
  const auto nz = hn::MulSub(dax, dby, hn::Mul(day, dbx));
  const auto nn = hn::MulAdd(nx, nx, hn::MulAdd(ny, ny, hn::Mul(nz, nz)));
  const auto wx = hn::MulSub(ry, dbz, hn::Mul(rz, dby));
  const auto wy = hn::MulSub(rz, dbx, hn::Mul(rx, dbz));
  const auto wz = hn::MulSub(rx, dby, hn::Mul(ry, dbx));
  const auto wn = hn::MulAdd(wx, nx, hn::MulAdd(wy, ny, hn::Mul(wz, nz)));
  const auto zero = hn::Zero(d);
  const auto one = hn::Set(d, 1.0);
  // Parallel or degenerate lanes (nn == 0) take s_line = 0; their 0/0 is computed and discarded.
  const auto s_line = hn::IfThenElseZero(nn > zero, hn::Div(wn, nn));
  const auto s1 = hn::Min(hn::Max(zero, s_line), one);

  const auto ab = hn::MulAdd(dax, dbx, hn::MulAdd(day, dby, hn::Mul(daz, dbz)));
  const auto ra = hn::MulAdd(rx, dax, hn::MulAdd(ry, day, hn::Mul(rz, daz)));
  const auto rb = hn::MulAdd(rx, dbx, hn::MulAdd(ry, dby, hn::Mul(rz, dbz)));
  // Clamp and reproject: t = clamp(T(s1)), s = clamp(S(t)).
  const auto t = hn::Min(hn::Max(zero, hn::Mul(hn::MulSub(ab, s1, rb), inv_bb)), one);
  const auto s = hn::Min(hn::Max(zero, hn::Mul(hn::MulAdd(ab, t, ra), inv_aa)), one);

  // a(s) - b(t) = s da - (t db + r).
  const auto ex = hn::MulSub(s, dax, hn::MulAdd(t, dbx, rx));
  const auto ey = hn::MulSub(s, day, hn::MulAdd(t, dby, ry));
  const auto ez = hn::MulSub(s, daz, hn::MulAdd(t, dbz, rz));
  const auto axis_m = hn::Sqrt(hn::MulAdd(ex, ex, hn::MulAdd(ey, ey, hn::Mul(ez, ez))));
  hn::StoreU(hn::Sub(hn::Sub(axis_m, fa[RF::kRecordRadius]), fb[RF::kRecordRadius]), d,
             out.distance_m + i);

  if constexpr (kWithPoints) {
    if (out.axis_distance_m != nullptr) hn::StoreU(axis_m, d, out.axis_distance_m + i);
    // World-frame points; an endpoint at parameter 1 is the stored p1 bit-exactly (at 0,
    // p0 + 0 * d is p0 already).
    const hn::RebindToUnsigned<D> du;
    const hn::RebindToSigned<D> di;
    // PairIndex {uint32 a, uint32 b} read as one little-endian uint64: a | b << 32.
    const auto packed = hn::LoadU(du, reinterpret_cast<const std::uint64_t*>(pairs + i));
    const auto ia = hn::BitCast(di, hn::And(packed, hn::Set(du, 0xFFFFFFFFull)));
    const auto ib = hn::BitCast(di, hn::ShiftRight<32>(packed));
    const auto s_is_1 = s == one;
    const auto t_is_1 = t == one;
    const auto pax =
        hn::IfThenElse(s_is_1, hn::GatherIndex(d, arr.p1_W[0], ia), hn::MulAdd(s, dax, a0x));
    const auto pay =
        hn::IfThenElse(s_is_1, hn::GatherIndex(d, arr.p1_W[1], ia), hn::MulAdd(s, day, a0y));
    const auto paz =
        hn::IfThenElse(s_is_1, hn::GatherIndex(d, arr.p1_W[2], ia), hn::MulAdd(s, daz, a0z));
    const auto pbx =
        hn::IfThenElse(t_is_1, hn::GatherIndex(d, arr.p1_W[0], ib), hn::MulAdd(t, dbx, b0x));
    const auto pby =
        hn::IfThenElse(t_is_1, hn::GatherIndex(d, arr.p1_W[1], ib), hn::MulAdd(t, dby, b0y));
    const auto pbz =
        hn::IfThenElse(t_is_1, hn::GatherIndex(d, arr.p1_W[2], ib), hn::MulAdd(t, dbz, b0z));
    hn::StoreInterleaved3(pax, pay, paz, d, out.point_a_W + 3 * i);
    hn::StoreInterleaved3(pbx, pby, pbz, d, out.point_b_W + 3 * i);
  }
}

template <bool kWithPoints>
HWY_INLINE void RunPairs(const Arrays& arr, const PairIndex* HWY_RESTRICT pairs, std::size_t count,
                         const Outputs& out) {
  const hn::ScalableTag<double> d;
  const std::size_t lanes = hn::Lanes(d);
  std::size_t i = 0;
  for (; i + lanes <= count; i += lanes) PairLanes<kWithPoints>(d, arr, pairs, i, out);
  if (i == count) return;

  // The last, partial vector: run a full one on a copy padded with the last pair, into local
  // outputs, and copy back the lanes that exist. Fixed-size stack arrays: no allocation.
  constexpr std::size_t kMaxLanes = HWY_MAX_BYTES / sizeof(double);
  const std::size_t rest = count - i;
  PairIndex tail_pairs[kMaxLanes];
  HWY_ALIGN double tail_distance[kMaxLanes];
  HWY_ALIGN double tail_axis[kMaxLanes];
  HWY_ALIGN double tail_a[3 * kMaxLanes];
  HWY_ALIGN double tail_b[3 * kMaxLanes];
  for (std::size_t k = 0; k < lanes; ++k) tail_pairs[k] = pairs[i + (k < rest ? k : rest - 1)];
  const Outputs tail{tail_distance, out.axis_distance_m != nullptr ? tail_axis : nullptr, tail_a,
                     tail_b};
  PairLanes<kWithPoints>(d, arr, tail_pairs, 0, tail);
  std::memcpy(out.distance_m + i, tail_distance, rest * sizeof(double));
  if constexpr (kWithPoints) {
    if (out.axis_distance_m != nullptr) {
      std::memcpy(out.axis_distance_m + i, tail_axis, rest * sizeof(double));
    }
    std::memcpy(out.point_a_W + 3 * i, tail_a, 3 * rest * sizeof(double));
    std::memcpy(out.point_b_W + 3 * i, tail_b, 3 * rest * sizeof(double));
  }
}

// The largest capsule index of `pairs` (0 for none): the bounds check of the batch entry points,
// one vector Max per Lanes / 2 pairs where a scalar loop would cost a sizeable part of the kernel.
HWY_NOINLINE std::uint32_t MaxPairIndex(const PairIndex* HWY_RESTRICT pairs, std::size_t count) {
  const hn::ScalableTag<std::uint32_t> du;
  const std::size_t lanes = hn::Lanes(du);
  // The pairs as one array of uint32: a, b, a, b, ... (PairIndex is two uint32, see above).
  const std::uint32_t* HWY_RESTRICT indices = reinterpret_cast<const std::uint32_t*>(pairs);
  auto max = hn::Zero(du);
  std::size_t i = 0;
  for (; i + lanes <= 2 * count; i += lanes) max = hn::Max(max, hn::LoadU(du, indices + i));
  std::uint32_t result = hn::GetLane(hn::MaxOfLanes(du, max));
  for (std::size_t k = i / 2; k < count; ++k) {
    result = HWY_MAX(result, HWY_MAX(pairs[k].a, pairs[k].b));
  }
  return result;
}

// The per-target entry points that exact_batch.cpp exports for dynamic dispatch.
HWY_NOINLINE void Run(const Arrays& arr, const PairIndex* HWY_RESTRICT pairs, std::size_t count,
                      const Outputs& out) {
  if (out.point_a_W != nullptr) {
    RunPairs<true>(arr, pairs, count, out);
  } else {
    RunPairs<false>(arr, pairs, count, out);
  }
}

HWY_NOINLINE const char* ActiveTargetName() { return hwy::TargetName(HWY_TARGET); }

// NOLINTNEXTLINE(google-readability-namespace-comments)
}  // namespace HWY_NAMESPACE
}  // namespace exact_batch
}  // namespace capwatch
HWY_AFTER_NAMESPACE();

#endif  // include guard toggle
