#pragma once
// The arithmetic of the exact method on plain doubles: shared by the scalar segment_closest_points
// and the portable batch loop, and mirrored operation for operation by the SIMD kernel
// (exact_batch-inl.h), so that all of them round alike. See exact.cpp for the method and why it is
// exact. Every a*b + c here is MulAdd(a, b, c) there; on targets without FMA the two are the same
// two roundings.

#include <algorithm>

namespace capwatch::exact_detail {

struct ClosestParameters {
  double s = 0.0;               ///< parameter on segment a, in [0, 1]
  double t = 0.0;               ///< parameter on segment b, in [0, 1]
  double distance_sq_m2 = 0.0;  ///< |a(s) - b(t)|^2, from the local frame at a0
};

/// min(max(0, x), 1), in the operand order of the kernel's Min(Max(zero, x), one).
inline double clamp01(double x) { return std::min(std::max(0.0, x), 1.0); }

/// Closest parameters of a(s) = a0 + s da and b(t) = b0 + t db, given r = b0 - a0 and the inverse
/// squared lengths (0 for a point, see CapsuleBuffer::inverse_length_sq).
inline ClosestParameters closest_parameters(double rx, double ry, double rz, double dax, double day,
                                            double daz, double inv_aa, double dbx, double dby,
                                            double dbz, double inv_bb) {
  // n = da x db and w = r x db: the line-line parameter s_line = (w . n) / |n|^2 in the
  // cross-product form, which loses eps / sin(angle) where the normal equations lose
  // eps / sin^2(angle).
  const double nx = day * dbz - daz * dby;
  const double ny = daz * dbx - dax * dbz;
  const double nz = dax * dby - day * dbx;
  const double nn = nx * nx + (ny * ny + nz * nz);
  const double wx = ry * dbz - rz * dby;
  const double wy = rz * dbx - rx * dbz;
  const double wz = rx * dby - ry * dbx;
  const double wn = wx * nx + (wy * ny + wz * nz);
  // Parallel or degenerate (n = 0): every s is a minimiser of the distance to line b; take 0.
  const double s_line = nn > 0.0 ? wn / nn : 0.0;
  const double s1 = clamp01(s_line);  // an infinite quotient (tiny nn) clamps to an endpoint

  const double ab = dax * dbx + (day * dby + daz * dbz);
  const double ra = rx * dax + (ry * day + rz * daz);
  const double rb = rx * dbx + (ry * dby + rz * dbz);
  // t = clamp(T(s1)), s = clamp(S(t)): the projections of a(s1) onto b and of b(t) back onto a.
  const double t = clamp01((ab * s1 - rb) * inv_bb);
  const double s = clamp01((ab * t + ra) * inv_aa);

  // a(s) - b(t) = s da - (t db + r), in the frame at a0.
  const double ex = s * dax - (t * dbx + rx);
  const double ey = s * day - (t * dby + ry);
  const double ez = s * daz - (t * dbz + rz);
  return {s, t, ex * ex + (ey * ey + ez * ez)};
}

}  // namespace capwatch::exact_detail
