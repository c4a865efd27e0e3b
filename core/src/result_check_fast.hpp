#pragma once
// The fast test of the result check (check_result in backend.hpp): the same comparisons with half
// the tolerance, computed from the radii alone, on plain doubles. Shared by check_result and the
// portable batch check, and mirrored operation for operation by the SIMD batch check
// (check_batch.cpp).
//
// Why a pass here is a pass of check_result. check_result allows
//   tol = check_tolerance * max(1 m, side, r_a, r_b) + 1e-12 * largest |coordinate|,
// where side is the largest side of the four endpoints' bounding box. This test allows
//   half_tol = 0.5 * check_tolerance * max(1 m, r_a, r_b) <= tol / 2,
// so it needs neither the bounding box nor the largest coordinate, and every comparison it passes
// has at least tol - half_tol >= 0.5 * check_tolerance * max(1 m, side) + 1e-12 * |coordinate|
// to spare. Its quantities differ from check_result's only by rounding: the endpoints b1 - a0 are
// formed as (b0 - a0) + d_b instead of from the stored p1, the centres' distance as
// (b0 - a0) + (d_b - d_a) / 2, and distances are compared squared; each differs by a few ulp of
// the pair's coordinates and size, below 1e-14 of them, far inside what is to spare as long as
// check_tolerance >= kMinFastCheckTolerance. A pair that fails this test (a wrong answer, or one
// close to a bound) is decided by check_result itself, so the outcome is always check_result's.

#include "capwatch/core/capsule.hpp"

#include <algorithm>
#include <cmath>

namespace capwatch::check_detail {

/// Below this check_tolerance the fast test is not used (every answer goes through check_result).
inline constexpr double kMinFastCheckTolerance = 1e-8;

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

/// SegmentBounds of segments a (start a0, direction da, radius ra) and b, with tolerance h.
inline SegmentBounds segment_bounds(const double* a0, const double* da, double ra, const double* b0,
                                    const double* db, double rb, double h) {
  double e00 = 0.0, e01 = 0.0, e10 = 0.0, e11 = 0.0, uu = 0.0, aa = 0.0, bb = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double r = b0[k] - a0[k];
    const double r01 = r + db[k];
    const double r10 = r - da[k];
    const double r11 = r01 - da[k];
    const double u = r + 0.5 * (db[k] - da[k]);  // centre of b - centre of a
    e00 += r * r;
    e01 += r01 * r01;
    e10 += r10 * r10;
    e11 += r11 * r11;
    uu += u * u;
    aa += da[k] * da[k];
    bb += db[k] * db[k];
  }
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
inline bool passes_segment_test(const double* a0, const double* da, double ra, const double* b0,
                                const double* db, double rb, double d, double axis, double h) {
  return passes_segment_bounds(segment_bounds(a0, da, ra, b0, db, rb, h), d, axis);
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
