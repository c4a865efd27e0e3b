#pragma once
// The arithmetic of the exact method on plain doubles: shared by the scalar segment_closest_points
// and the portable batch loop, and mirrored operation for operation by the SIMD kernel
// (exact_batch-inl.h), so that all of them round alike. See exact.cpp for the method and why it is
// exact. Every a*b + c here is MulAdd(a, b, c) there; on targets without FMA the two are the same
// two roundings.

#include <algorithm>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace capwatch::exact_detail {

struct ClosestParameters {
  double s = 0.0;               ///< parameter on segment a, in [0, 1]
  double t = 0.0;               ///< parameter on segment b, in [0, 1]
  double distance_sq_m2 = 0.0;  ///< |a(s) - b(t)|^2, from the local frame at a0
};

/// min(max(0, x), 1), in the operand order of the kernel's Min(Max(zero, x), one): std::min(
/// std::max(0.0, x), 1.0) bit for bit. On x86 as MAXSD / MINSD, which do not branch: the compiler
/// turns the std::min / std::max of doubles into branches, which pairs on either side of a bound
/// (random pairs: about half of them) mispredict.
inline double clamp01(double x) {
#if defined(__SSE2__)
  // MAXSD(x, 0) = x > 0 ? x : 0 = std::max(0.0, x); MINSD(1, y) = 1 < y ? 1 : y = std::min(y, 1.0).
  const __m128d y = _mm_max_sd(_mm_set_sd(x), _mm_setzero_pd());
  return _mm_cvtsd_f64(_mm_min_sd(_mm_set_sd(1.0), y));
#else
  return std::min(std::max(0.0, x), 1.0);
#endif
}

/// u >= 1 ? at_end : inside, bit for bit, without a branch on x86 (see clamp01): the choice of a
/// segment's endpoint p1 (parameter u = 1) over the interior point p0 + u d.
inline double end_or(double u, double at_end, double inside) {
#if defined(__SSE2__)
  const __m128d end = _mm_cmpge_sd(_mm_set_sd(u), _mm_set_sd(1.0));  // all ones where u >= 1
  return _mm_cvtsd_f64(
      _mm_or_pd(_mm_and_pd(end, _mm_set_sd(at_end)), _mm_andnot_pd(end, _mm_set_sd(inside))));
#else
  return u >= 1.0 ? at_end : inside;
#endif
}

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
