#pragma once
// The fast test of the result check (check_result in backend.hpp): the same comparisons with half
// the tolerance, computed from the radii alone, and its bounds from six dot products of the
// pair, on plain doubles. Shared by check_result and the portable batch check, and mirrored
// operation for operation by the SIMD batch check (capwatch/core/simd/result_check_lanes-inl.h),
// which the exact kernel fuses into its own loop.
//
// The bounds. With r = b0 - a0 and the directions da, db, the four squared endpoint-to-endpoint
// distances and the squared distance of the midpoints are
//   e00 = r.r,  e01 = |r + db|^2 = e00 + 2 r.db + db.db,  e10 = |r - da|^2 = e00 - 2 r.da + da.da,
//   e11 = |r + db - da|^2 = e01 + e10 - e00 - 2 da.db,  uu = e00 + r.db - r.da + (|db - da|^2) / 4,
// six dot products (r.r, da.da, db.db, r.da, r.db, da.db) and a few sums, where forming each
// difference vector and its square takes five times the operations. The last three dot products
// are the exact kernel's own (segment_kernel.hpp's ab, ra, rb, in the same order), so the fused
// kernel computes them once.
//
// Why a pass here is a pass of check_result. check_result allows
//   tol = check_tolerance * max(1 m, side, r_a, r_b) + 1e-12 * largest |coordinate|,
// where side is the largest side of the four endpoints' bounding box. This test allows
//   h = half_tol = 0.5 * check_tolerance * max(1 m, r_a, r_b) <= tol / 2,
// so it needs neither the bounding box nor the largest coordinate, and every comparison it passes
// has g = tol - h >= 0.5 * check_tolerance * max(1 m, side) to spare. Its quantities differ from
// check_result's only by rounding (u = 2^-53 below). The distances compared plainly (d, the axis
// distance) differ by a few u of them, far inside g. The squared ones are bounded with T, the
// largest endpoint-to-endpoint distance (T <= sqrt(3) side): r, da, db and every difference the
// bounds stand for are endpoint differences, so each dot product is within about 3 u T^2 of its
// value, and the largest error, e11's, is within about 43 u T^2; the rounding of r, da and db
// (formed from the stored endpoints) adds about 6 u T^2, check_result's own squared norms about
// 5 u T^2 and the square lim^2 about 2 u T^2: delta <= 56 u T^2 <= 1.9e-14 side^2 in all (the
// midpoints' bound, uu, about half that; a search of 1e8 boundary answers found at most 58 u side^2).
// A comparison of squares passed with h, x^2 <= e + delta, implies the comparison with tol,
// (x - g)^2 <= e, whenever delta <= g^2 (as x >= g when the latter is in question); g^2 >=
// 0.25 check_tolerance^2 side^2, at least seven times delta for check_tolerance >= 1e-6:
// kMinFastCheckTolerance. (The midpoints' coordinates' own rounding, which grows with the
// distance from the origin rather than the pair's size, is inside the 1 m floor and the
// coordinate term of tol.) A pair that fails this test (a wrong answer, or one close to a bound)
// is decided by check_result itself, so the outcome is always check_result's.

#include "capwatch/core/capsule.hpp"

#include <algorithm>
#include <cmath>

namespace capwatch::check_detail {

/// Below this check_tolerance the fast test is not used (every answer goes through check_result).
inline constexpr double kMinFastCheckTolerance = 1e-6;

/// The fast test's tolerance: 0.5 * check_tolerance * max(1 m, r_a, r_b).
inline double half_tolerance_m(double check_tolerance, double ra, double rb) {
  return (0.5 * check_tolerance) * std::max(1.0, std::max(ra, rb));
}

/// What the segment test needs of the pair alone, before any answer is known: the smallest squared
/// endpoint-to-endpoint distance, the squared distance of the segments' midpoints and half the sum
/// of their lengths. Computing it ahead of the backend lets it overlap the backend's own latency.
struct SegmentBounds {
  double radii = 0.0;    ///< r_a + r_b
  double h = 0.0;        ///< the test's tolerance (half_tolerance_m)
  double ub2 = 0.0;      ///< min of the four squared endpoint-to-endpoint distances
  double uu = 0.0;       ///< |centre of b - centre of a|^2
  double half_sum = 0.0; ///< (|da| + |db|) / 2
};

/// a * b + c: fused (one rounding) where kFused, as the SIMD check's MulAdd on a target with FMA;
/// two roundings otherwise, as MulAdd on one without (and this file's plain arithmetic).
template <bool kFused>
inline double mul_add(double a, double b, double c) {
  if constexpr (kFused) {
    return std::fma(a, b, c);
  } else {
    return a * b + c;
  }
}

/// x . y of three components, as the exact kernel forms its dot products:
/// x0 y0 + (x1 y1 + x2 y2), every a * b + c a mul_add.
template <bool kFused>
inline double dot3(const double* x, const double* y) {
  return mul_add<kFused>(x[0], y[0], mul_add<kFused>(x[1], y[1], x[2] * y[2]));
}

/// SegmentBounds of segments a (start a0, direction da, radius ra) and b, with tolerance h, from
/// the six dot products (see the file comment). kFused: as the SIMD check on a target with FMA.
template <bool kFused = false>
inline SegmentBounds segment_bounds(const double* a0, const double* da, double ra, const double* b0,
                                    const double* db, double rb, double h) {
  const double r[3] = {b0[0] - a0[0], b0[1] - a0[1], b0[2] - a0[2]};
  const double ab = dot3<kFused>(da, db);
  const double rda = dot3<kFused>(r, da);
  const double rdb = dot3<kFused>(r, db);
  const double e00 = dot3<kFused>(r, r);
  const double aa = dot3<kFused>(da, da);
  const double bb = dot3<kFused>(db, db);
  const double e01 = mul_add<kFused>(2.0, rdb, e00) + bb;
  const double e10 = mul_add<kFused>(-2.0, rda, e00) + aa;
  const double e11 = mul_add<kFused>(-2.0, ab, (e01 + e10) - e00);
  const double uu = mul_add<kFused>(0.25, mul_add<kFused>(-2.0, ab, aa + bb), e00 + (rdb - rda));
  // Both lengths in one vector square root (the same correctly rounded values as two std::sqrt).
  const Eigen::Array2d lengths = Eigen::Array2d(aa, bb).sqrt();
  return {ra + rb, h, std::min(std::min(e00, e01), std::min(e10, e11)), uu,
          0.5 * (lengths[0] + lengths[1])};
}

/// True when a segment distance answer (distance d, axis distance axis = d + r_a + r_b as
/// check_result forms it for the lean batches, or the backend's) passes the domain, consistency
/// and segment-bound comparisons of check_result with the tolerance bounds.h. NaN anywhere fails.
inline bool passes_segment_bounds(const SegmentBounds& bounds, double d, double axis) {
  const double radii = bounds.radii;
  const double h = bounds.h;
  bool ok = d >= -radii - h && d <= kMaxAxisDistance_m;
  ok &= axis >= -h && axis <= kMaxAxisDistance_m;
  ok &= std::abs(d - (axis - radii)) <= h;
  // Upper bound: the smallest endpoint-to-endpoint distance, compared squared.
  const double axis_m = d + radii;
  const double lim = axis_m - h;
  ok &= !(lim > 0.0 && lim * lim > bounds.ub2);
  // Lower bound: the bounding spheres, |u| <= axis + h + (|da| + |db|) / 2, compared squared.
  const double y = axis_m + h + bounds.half_sum;
  ok &= y >= 0.0 && bounds.uu <= y * y;
  return ok;
}

/// passes_segment_bounds of segment_bounds(a0, da, ra, b0, db, rb, h): the whole segment test.
/// a0, da: start and direction of segment a; likewise b.
template <bool kFused = false>
inline bool passes_segment_test(const double* a0, const double* da, double ra, const double* b0,
                                const double* db, double rb, double d, double axis, double h) {
  return passes_segment_bounds(segment_bounds<kFused>(a0, da, ra, b0, db, rb, h), d, axis);
}

/// True when the witness points are finite and not closer than axis - h.
inline bool passes_points_test(const double* pa, const double* pb, double axis, double h) {
  double pp = 0.0;
  bool finite = true;
  for (int k = 0; k < 3; ++k) {
    finite &= std::isfinite(pa[k]) && std::isfinite(pb[k]);
    const double e = pa[k] - pb[k];
    pp += e * e;
  }
  const double lim = axis - h;
  return finite && !(lim > 0.0 && lim * lim > pp);
}

}  // namespace capwatch::check_detail
