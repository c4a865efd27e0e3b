// The segment test of the result check's fast test (core/src/result_check_fast.hpp) on SIMD lanes,
// one pair per lane, from the capsule records already in registers: shared by the batch result
// check (core/src/check_batch.cpp, which loads the records itself) and the exact batch kernel
// (backends/exact), which runs it on the answers it has just computed, while the records are still
// in registers, instead of leaving a second pass to load and transpose them again (see
// DistanceBackend::do_signed_distance_batch_fused). One test, written once: both callers compile
// this function, with -ffp-contract=off, so that they decide every lane alike. Compiled once per
// Highway target by each file that includes it after hwy/foreach_target.h, hence the toggling
// include guard.

#if defined(CAPWATCH_CORE_SIMD_RESULT_CHECK_LANES_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef CAPWATCH_CORE_SIMD_RESULT_CHECK_LANES_INL_H_
#undef CAPWATCH_CORE_SIMD_RESULT_CHECK_LANES_INL_H_
#else
#define CAPWATCH_CORE_SIMD_RESULT_CHECK_LANES_INL_H_
#endif

#include "capwatch/core/capsule.hpp"
#include "capwatch/core/capsule_buffer.hpp"

#include <hwy/highway.h>

#include <cstddef>

HWY_BEFORE_NAMESPACE();
namespace capwatch {
namespace simd_check {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

/// The lanes whose signed distance `dist` passes passes_segment_test (result_check_fast.hpp):
/// domain, consistency with the axis distance dist + r_a + r_b, the endpoint upper bound and the
/// bounding-sphere lower bound, with the fast test's tolerance h = half_ct * max(1 m, r_a, r_b)
/// (half_ct = check_tolerance / 2). fa and fb hold the records (CapsuleBuffer::RecordField) of the
/// lanes' capsules a and b. NaN anywhere fails. `axis` and `h` receive the axis distance and the
/// tolerance, for the points test of the caller that has points.
template <class D, class V = hn::Vec<D>>
HWY_INLINE hn::Mask<D> SegmentPassLanes(D d, const V* HWY_RESTRICT fa, const V* HWY_RESTRICT fb,
                                        V dist, V half_ct, V& axis, V& h) {
  using RF = CapsuleBuffer::RecordField;
  const V ra = fa[RF::kRecordRadius], rb = fb[RF::kRecordRadius];
  const V zero = hn::Zero(d);
  const V half = hn::Set(d, 0.5);
  const V max_axis = hn::Set(d, kMaxAxisDistance_m);
  // half_tolerance_m
  h = hn::Mul(half_ct, hn::Max(hn::Set(d, 1.0), hn::Max(ra, rb)));
  const V radii = hn::Add(ra, rb);
  axis = hn::Add(hn::Add(dist, ra), rb);
  // Domain and consistency (NaN fails every comparison).
  auto ok = hn::And(hn::Ge(dist, hn::Sub(hn::Neg(radii), h)), hn::Le(dist, max_axis));
  ok = hn::And(ok, hn::And(hn::Ge(axis, hn::Neg(h)), hn::Le(axis, max_axis)));
  ok = hn::And(ok, hn::Le(hn::Abs(hn::Sub(dist, hn::Sub(axis, radii))), h));
  // Upper and lower bounds, as passes_segment_test (plain products and sums, as the plain loop).
  V e00 = zero, e01 = zero, e10 = zero, e11 = zero, uu = zero, aa = zero, bb = zero;
  for (std::size_t k = 0; k < 3; ++k) {
    const V da = fa[RF::kRecordDx + k], db = fb[RF::kRecordDx + k];
    const V r = hn::Sub(fb[RF::kRecordP0x + k], fa[RF::kRecordP0x + k]);
    const V r01 = hn::Add(r, db);
    const V r10 = hn::Sub(r, da);
    const V r11 = hn::Sub(r01, da);
    const V u = hn::Add(r, hn::Mul(half, hn::Sub(db, da)));
    e00 = hn::Add(e00, hn::Mul(r, r));
    e01 = hn::Add(e01, hn::Mul(r01, r01));
    e10 = hn::Add(e10, hn::Mul(r10, r10));
    e11 = hn::Add(e11, hn::Mul(r11, r11));
    uu = hn::Add(uu, hn::Mul(u, u));
    aa = hn::Add(aa, hn::Mul(da, da));
    bb = hn::Add(bb, hn::Mul(db, db));
  }
  const V ub2 = hn::Min(hn::Min(e00, e01), hn::Min(e10, e11));
  const V axis_m = hn::Add(dist, radii);
  const V lim = hn::Sub(axis_m, h);
  ok = hn::AndNot(hn::And(hn::Gt(lim, zero), hn::Gt(hn::Mul(lim, lim), ub2)), ok);
  const V y = hn::Add(hn::Add(axis_m, h), hn::Mul(half, hn::Add(hn::Sqrt(aa), hn::Sqrt(bb))));
  return hn::And(ok, hn::And(hn::Ge(y, zero), hn::Le(uu, hn::Mul(y, y))));
}

/// The lanes of `ok` that did not pass, in increasing order, each handed to decide(context,
/// first + k) for k < n (n <= Lanes(d)); nothing when every lane passed (one branch per vector).
template <class D, class Decide>
HWY_INLINE void ForEachFailedLane(D d, hn::Mask<D> ok, std::size_t first, std::size_t n,
                                  Decide&& decide) {
  if (hn::AllTrue(d, ok)) return;
  constexpr std::size_t kMaxLanes = HWY_MAX_BYTES / sizeof(double);
  HWY_ALIGN double pass[kMaxLanes];
  hn::Store(hn::VecFromMask(d, ok), d, pass);
  for (std::size_t k = 0; k < n; ++k) {
    if (pass[k] == 0.0) decide(first + k);  // an all-ones lane is a NaN, not 0
  }
}

// NOLINTNEXTLINE(google-readability-namespace-comments)
}  // namespace HWY_NAMESPACE
}  // namespace simd_check
}  // namespace capwatch
HWY_AFTER_NAMESPACE();

#endif  // include guard toggle
