// The arithmetic of the exact method on SIMD lanes, one segment pair per lane: shared by the exact
// batch kernel (backends/exact, pairs in lanes) and the configuration batch (kinematics, one pair
// in configurations in lanes). It is backends/exact/src/segment_kernel.hpp's closest_parameters,
// operation for operation (every a*b + c there is MulAdd(a, b, c) here; see exact.cpp for why the
// method is exact). It has no data-dependent branch: the clamps are Min/Max and the one guard
// (parallel or degenerate, |da x db|^2 = 0) is a mask. Compiled once per Highway target by each
// file that includes it after hwy/foreach_target.h, hence the toggling include guard. The files
// that include it compile with -ffp-contract=off, so that no other product is fused.

#if defined(CAPWATCH_CORE_SIMD_SEGMENT_LANES_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef CAPWATCH_CORE_SIMD_SEGMENT_LANES_INL_H_
#undef CAPWATCH_CORE_SIMD_SEGMENT_LANES_INL_H_
#else
#define CAPWATCH_CORE_SIMD_SEGMENT_LANES_INL_H_
#endif

#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace capwatch {
namespace simd_segment {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

/// Closest parameters (s on a, t on b) and the difference e = a(s) - b(t) of segments
/// a(s) = a0 + s da and b(t) = b0 + t db, given r = b0 - a0 and the inverse squared lengths
/// (0 for a point, CapsuleBuffer::inverse_length_sq).
template <class D>
struct Closest {
  hn::Vec<D> s, t, ex, ey, ez;
};

template <class D, class V = hn::Vec<D>>
HWY_INLINE Closest<D> ClosestLanes(D d, V rx, V ry, V rz, V dax, V day, V daz, V inv_aa, V dbx,
                                   V dby, V dbz, V inv_bb) {
  // s_line = ((r x db) . n) / |n|^2 with n = da x db (cross-product form, see exact.cpp).
  const V nx = hn::MulSub(day, dbz, hn::Mul(daz, dby));
  const V ny = hn::MulSub(daz, dbx, hn::Mul(dax, dbz));
  const V nz = hn::MulSub(dax, dby, hn::Mul(day, dbx));
  const V nn = hn::MulAdd(nx, nx, hn::MulAdd(ny, ny, hn::Mul(nz, nz)));
  const V wx = hn::MulSub(ry, dbz, hn::Mul(rz, dby));
  const V wy = hn::MulSub(rz, dbx, hn::Mul(rx, dbz));
  const V wz = hn::MulSub(rx, dby, hn::Mul(ry, dbx));
  const V wn = hn::MulAdd(wx, nx, hn::MulAdd(wy, ny, hn::Mul(wz, nz)));
  const V zero = hn::Zero(d);
  const V one = hn::Set(d, 1.0);
  // Parallel or degenerate lanes (nn == 0) take s_line = 0; their 0/0 is computed and discarded.
  const V s_line = hn::IfThenElseZero(nn > zero, hn::Div(wn, nn));
  const V s1 = hn::Min(hn::Max(zero, s_line), one);

  const V ab = hn::MulAdd(dax, dbx, hn::MulAdd(day, dby, hn::Mul(daz, dbz)));
  const V ra = hn::MulAdd(rx, dax, hn::MulAdd(ry, day, hn::Mul(rz, daz)));
  const V rb = hn::MulAdd(rx, dbx, hn::MulAdd(ry, dby, hn::Mul(rz, dbz)));
  // Clamp and reproject: t = clamp(T(s1)), s = clamp(S(t)).
  const V t = hn::Min(hn::Max(zero, hn::Mul(hn::MulSub(ab, s1, rb), inv_bb)), one);
  const V s = hn::Min(hn::Max(zero, hn::Mul(hn::MulAdd(ab, t, ra), inv_aa)), one);

  // a(s) - b(t) = s da - (t db + r).
  return {s, t, hn::MulSub(s, dax, hn::MulAdd(t, dbx, rx)),
          hn::MulSub(s, day, hn::MulAdd(t, dby, ry)), hn::MulSub(s, daz, hn::MulAdd(t, dbz, rz))};
}

/// |e|, the axis distance of a Closest.
template <class D>
HWY_INLINE hn::Vec<D> AxisDistance(const Closest<D>& c) {
  return hn::Sqrt(hn::MulAdd(c.ex, c.ex, hn::MulAdd(c.ey, c.ey, hn::Mul(c.ez, c.ez))));
}

// NOLINTNEXTLINE(google-readability-namespace-comments)
}  // namespace HWY_NAMESPACE
}  // namespace simd_segment
}  // namespace capwatch
HWY_AFTER_NAMESPACE();

#endif  // include guard toggle
