// The segment test of the result check's fast test (core/src/result_check_fast.hpp) on SIMD lanes,
// one pair per lane, from the capsule records already in registers: shared by the batch result
// check (core/src/check_batch.cpp, which loads the records itself) and the exact batch kernel
// (backends/exact), which runs it on the answers it has just computed, while the records are still
// in registers, instead of leaving a second pass to load and transpose them again (see
// DistanceBackend::do_signed_distance_batch_fused). One test, written once: both callers compile
// this function, with -ffp-contract=off, so that they decide every lane alike. Compiled once per
// Highway target by each file that includes it after hwy/foreach_target.h, hence the toggling
// include guard. Its products and sums are written out (MulAdd is fused where the target has FMA),
// so that no compiler contraction changes them.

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
  // Upper and lower bounds from six dot products, as segment_bounds (result_check_fast.hpp, whose
  // mul_add is MulAdd here). ab, r.da and r.db are the exact kernel's, written alike, so the fused
  // kernel computes them once.
  const V dax = fa[RF::kRecordDx], day = fa[RF::kRecordDy], daz = fa[RF::kRecordDz];
  const V dbx = fb[RF::kRecordDx], dby = fb[RF::kRecordDy], dbz = fb[RF::kRecordDz];
  const V rx = hn::Sub(fb[RF::kRecordP0x], fa[RF::kRecordP0x]);
  const V ry = hn::Sub(fb[RF::kRecordP0y], fa[RF::kRecordP0y]);
  const V rz = hn::Sub(fb[RF::kRecordP0z], fa[RF::kRecordP0z]);
  const auto dot = [](V x0, V x1, V x2, V y0, V y1, V y2) {
    return hn::MulAdd(x0, y0, hn::MulAdd(x1, y1, hn::Mul(x2, y2)));
  };
  const V ab = dot(dax, day, daz, dbx, dby, dbz);
  const V rda = dot(rx, ry, rz, dax, day, daz);
  const V rdb = dot(rx, ry, rz, dbx, dby, dbz);
  const V e00 = dot(rx, ry, rz, rx, ry, rz);
  const V aa = dot(dax, day, daz, dax, day, daz);
  const V bb = dot(dbx, dby, dbz, dbx, dby, dbz);
  const V two = hn::Set(d, 2.0), minus_two = hn::Set(d, -2.0);
  const V e01 = hn::Add(hn::MulAdd(two, rdb, e00), bb);
  const V e10 = hn::Add(hn::MulAdd(minus_two, rda, e00), aa);
  const V e11 = hn::MulAdd(minus_two, ab, hn::Sub(hn::Add(e01, e10), e00));
  const V uu = hn::MulAdd(hn::Set(d, 0.25), hn::MulAdd(minus_two, ab, hn::Add(aa, bb)),
                          hn::Add(e00, hn::Sub(rdb, rda)));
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
