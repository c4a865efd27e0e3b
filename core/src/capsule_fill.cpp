// CapsuleBuffer::assign's refill in SIMD registers (detail::fill_capsule_vectors in
// capsule_buffer.hpp): Lanes(d) capsules at a time, read as whole vectors from the Capsule array,
// transposed into one vector per field, their per-capsule quantities computed, and transposed back
// into their 64-byte records. One capsule at a time, the refill was seven scalar stores into the
// arrays and eight scalar loads and stores into the records per capsule: on the 16-robot ring
// (112 capsules) the largest part of the watchdog cycle after the distances (docs/design.md). Compiled once per
// Highway target (hwy/foreach_target.h), dispatched as the batch check is.
//
// The values are the scalar refill's bit for bit: the same differences and the same unfused
// products and sums in the same order (this file compiles with -ffp-contract=off), the same
// choice for a point and for an overflowing 1/|d|^2 (CapsuleBuffer::inverse_length_sq), and the
// same validity test (is_valid_capsule). The test
// CapsuleBufferRefill.TheVectorRefillStoresTheBitsOfSetOnEveryTarget compares them on every target
// (in tests/backends/exact/test_exact_batch.cpp, where a target can be forced).

#ifndef HWY_DISABLED_TARGETS
#define HWY_DISABLED_TARGETS HWY_SSSE3  // as in the exact kernel: SSE4 or the fallback instead
#endif

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "capsule_fill.cpp"  // this file, found through the private include path
#include <hwy/foreach_target.h>                // must come before highway.h

#include <hwy/highway.h>

#include "capwatch/core/capsule_buffer.hpp"
#include "capwatch/core/simd/capsule_records-inl.h"

#include <cstddef>

HWY_BEFORE_NAMESPACE();
namespace capwatch {
namespace capsule_fill {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using simd_records::HWY_NAMESPACE::kCapsuleDoubles;
using simd_records::HWY_NAMESPACE::kFields;  // 8: a Capsule's seven doubles and one more

HWY_NOINLINE std::size_t FillVectors(const Capsule* HWY_RESTRICT capsules, std::size_t n,
                                     const detail::CapsuleArrays& a, double* HWY_RESTRICT records,
                                     std::size_t& invalid) {
  using D = hn::ScalableTag<double>;
  using V = hn::Vec<D>;
  const D d;
  constexpr std::size_t kN = hn::MaxLanes(D());
  if constexpr (kN == 1) {
    return 0;  // one lane: the caller's loop is the same work
  } else {
    static_assert(kFields % kN == 0, "a record is a whole number of vectors");
    using simd_records::HWY_NAMESPACE::Transpose;
    const V zero = hn::Zero(d);
    const V max_coordinate = hn::Set(d, kMaxCoordinate_m);
    const V max_radius = hn::Set(d, kMaxRadius_m);
    std::size_t bad = 0;
    // One vector of kN capsules from `from` (capsule m at from + m, read as kFields doubles:
    // its seven and the first of the next one, a lane that is never used) into entries
    // [i, i + kN) of the arrays, and the records of the first `records_to_store` of them.
    const auto fill = [&](const Capsule* from, std::size_t i, std::size_t records_to_store) {
      const double* src = reinterpret_cast<const double*>(from);
      V f[kFields];  // p0 x, y, z, p1 x, y, z, radius, (unused)
      for (std::size_t c = 0; c < kFields / kN; ++c) {
        V v[kN];
        for (std::size_t m = 0; m < kN; ++m) v[m] = hn::LoadU(d, src + kCapsuleDoubles * m + c * kN);
        Transpose(d, v);
        for (std::size_t m = 0; m < kN; ++m) f[c * kN + m] = v[m];
      }
      const V p0x = f[0], p0y = f[1], p0z = f[2], p1x = f[3], p1y = f[4], p1z = f[5];
      const V radius = f[6];
      // derive_quantities, lane by lane.
      const V dx = hn::Sub(p1x, p0x), dy = hn::Sub(p1y, p0y), dz = hn::Sub(p1z, p0z);
      const V dd = hn::Add(hn::Add(hn::Mul(dx, dx), hn::Mul(dy, dy)), hn::Mul(dz, dz));
      const V inv = simd_records::HWY_NAMESPACE::InverseLengthSq(d, dd);
      auto valid = hn::And(hn::Ge(radius, zero), hn::Le(radius, max_radius));
      const V coordinates[] = {p0x, p0y, p0z, p1x, p1y, p1z};
      for (const V& x : coordinates) valid = hn::And(valid, hn::Le(hn::Abs(x), max_coordinate));
      bad += hn::CountTrue(d, hn::Not(valid));
      const V given[] = {p0x, p0y, p0z, p1x, p1y, p1z, radius, dx, dy, dz, dd, inv};
      double* const to[] = {a.p0x, a.p0y, a.p0z, a.p1x, a.p1y, a.p1z, a.radius,
                            a.dx,  a.dy,  a.dz,  a.length_sq, a.inv_length_sq};
      for (std::size_t k = 0; k < sizeof(given) / sizeof(given[0]); ++k) {
        hn::Store(given[k], d, to[k] + i);  // i is a multiple of Lanes: aligned
      }
      // The records (CapsuleBuffer::RecordField order), transposed back, kN fields at a time.
      const V record[kFields] = {p0x, p0y, p0z, dx, dy, dz, inv, radius};
      for (std::size_t c = 0; c < kFields / kN; ++c) {
        V v[kN];
        for (std::size_t m = 0; m < kN; ++m) v[m] = record[c * kN + m];
        Transpose(d, v);
        for (std::size_t m = 0; m < records_to_store; ++m) {
          hn::Store(v[m], d, records + kFields * (i + m) + c * kN);
        }
      }
    };
    std::size_t i = 0;
    // Straight from the array while the vector's reads stay in it (its last capsule is not the
    // array's last).
    for (; i + kN < n; i += kN) fill(capsules + i, i, kN);
    // The last vector from a copy, its lanes past the last capsule zero capsules: the arrays'
    // padding (valid, and its quantities zeros), whose records are not stored.
    Capsule last[kN + 1] = {};
    for (std::size_t m = 0; i + m < n; ++m) last[m] = capsules[i + m];
    fill(last, i, n - i);
    i += kN;
    invalid = bad;
    return i;
  }
}

// NOLINTNEXTLINE(google-readability-namespace-comments)
}  // namespace HWY_NAMESPACE
}  // namespace capsule_fill
}  // namespace capwatch
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace capwatch {
namespace capsule_fill {
HWY_EXPORT(FillVectors);
}  // namespace capsule_fill

std::size_t detail::fill_capsule_vectors(const Capsule* capsules, std::size_t n,
                                         const CapsuleArrays& arrays, double* records,
                                         std::size_t& invalid) {
  invalid = 0;
  return HWY_DYNAMIC_DISPATCH(capsule_fill::FillVectors)(capsules, n, arrays, records, invalid);
}

}  // namespace capwatch
#endif  // HWY_ONCE
