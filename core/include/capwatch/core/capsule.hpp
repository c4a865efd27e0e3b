#pragma once
// Capsules and pair indices: the geometry every backend sees, and the domain it must lie in.

#include <Eigen/Core>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <cmath>
#include <cstdint>
#include <string>

namespace capwatch {

/// The valid input domain of every distance query. Every coordinate lies in
/// [-kMaxCoordinate_m, kMaxCoordinate_m] and every radius in [0, kMaxRadius_m]; a segment's length
/// is then at most the cube's diagonal, 2·√3·1e6 m. Why 1e6 m: a robot cell spans metres, so six
/// orders of magnitude of margin cover any workspace or world frame offset, while a double still
/// resolves 1.2e-10 m at 1e6 m, and every intermediate of the backends stays far from overflow
/// (the largest, |da × db|² ≤ (2√3·1e6)⁴ ≈ 1.4e26, against 1.8e308) and from the underflow that
/// squared products of tiny lengths reach only below ~1e-77 m (a tiny segment then acts as a point,
/// an error below its length). Far outside it the same intermediates overflow (|da × db|² passes
/// 1.8e308 once lengths pass ~1e77 m) and a backend's answer can be arbitrarily wrong, so the domain
/// is an input check, not a guideline. Zero and tiny lengths and radii are inside.
inline constexpr double kMaxCoordinate_m = 1e6;
inline constexpr double kMaxRadius_m = 1e6;
/// The largest distance between two points of the domain (2·√3·1e6 = 3.46e6 m), rounded up: no
/// axis distance and no positive surface distance of a valid pair can exceed it.
inline constexpr double kMaxAxisDistance_m = 3.5e6;

/// True when x is a coordinate of the domain (finite, |x| <= kMaxCoordinate_m). NaN is outside.
constexpr bool coordinate_in_domain(double x) {
  return x >= -kMaxCoordinate_m && x <= kMaxCoordinate_m;
}
/// True when r is a radius of the domain (0 <= r <= kMaxRadius_m). NaN is outside.
constexpr bool radius_in_domain(double r) { return r >= 0.0 && r <= kMaxRadius_m; }

/// Why a value is outside the domain, with the limit, for an InputError message (for example
/// "coordinate 2000000 is outside [-1000000, 1000000] m"); empty when it is inside.
std::string coordinate_domain_error(double x);
std::string radius_domain_error(double r);

/// A capsule: the set of points within radius_m of the segment p0_W -> p1_W.
/// Both points are in the world frame W, in metres. A zero-length segment (p0_W == p1_W) is a sphere
/// and is valid. Valid input lies in the domain above (is_valid); every backend query checks it.
struct Capsule {
  Eigen::Vector3d p0_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1_W = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
};

/// is_valid of the capsule from p0 to p1 with radius r, on plain values: for a loop over arrays of
/// capsules (CapsuleBuffer's refill), which it lets vectorise.
inline bool is_valid_capsule(double p0x, double p0y, double p0z, double p1x, double p1y, double p1z,
                             double r) {
  // |x| <= limit is false for NaN, so this one test also rejects every non-finite value. No
  // branches: the comparisons as 0/1 combined with & (rather than &&).
  const auto in = [](bool holds) { return static_cast<unsigned>(holds); };
  return (in(r >= 0.0) & in(r <= kMaxRadius_m) & in(std::abs(p0x) <= kMaxCoordinate_m) &
          in(std::abs(p0y) <= kMaxCoordinate_m) & in(std::abs(p0z) <= kMaxCoordinate_m) &
          in(std::abs(p1x) <= kMaxCoordinate_m) & in(std::abs(p1y) <= kMaxCoordinate_m) &
          in(std::abs(p1z) <= kMaxCoordinate_m)) != 0;
}

/// True when every coordinate and the radius lie in the domain (coordinate_in_domain,
/// radius_in_domain): finite, |coordinate| <= kMaxCoordinate_m, 0 <= radius <= kMaxRadius_m.
/// Inline and without branches: every backend query asks it of both capsules. On x86 the six
/// coordinates are compared two at a time (three packed |x| <= limit, and the radius against both
/// of its bounds in one more): the same comparisons, each false for NaN, in a quarter of the
/// instructions of one at a time, which in a distance() call compete for the window that lets
/// successive calls overlap (docs/results/ablation.md).
inline bool is_valid(const Capsule& c) {
#if defined(__SSE2__)
  const double* p0 = c.p0_W.data();
  const double* p1 = c.p1_W.data();
  const __m128d abs_mask = _mm_castsi128_pd(_mm_set1_epi64x(0x7fffffffffffffff));
  const __m128d limit = _mm_set1_pd(kMaxCoordinate_m);
  const auto in_limit = [&](__m128d v) { return _mm_cmple_pd(_mm_and_pd(v, abs_mask), limit); };
  __m128d ok = in_limit(_mm_loadu_pd(p0));                              // p0 x, y
  ok = _mm_and_pd(ok, in_limit(_mm_loadh_pd(_mm_load_sd(p0 + 2), p1)));  // p0 z, p1 x
  ok = _mm_and_pd(ok, in_limit(_mm_loadu_pd(p1 + 1)));                  // p1 y, z
  // (r, r) against (0, kMaxRadius_m): r >= 0 in the low lane, r <= kMaxRadius_m in the high one.
  const __m128d r = _mm_set1_pd(c.radius_m);
  const __m128d r_ok = _mm_or_pd(
      _mm_and_pd(_mm_cmpge_pd(r, _mm_setzero_pd()), _mm_castsi128_pd(_mm_set_epi64x(0, -1))),
      _mm_and_pd(_mm_cmple_pd(r, _mm_set1_pd(kMaxRadius_m)),
                 _mm_castsi128_pd(_mm_set_epi64x(-1, 0))));
  return _mm_movemask_pd(_mm_and_pd(ok, r_ok)) == 3;
#else
  return is_valid_capsule(c.p0_W.x(), c.p0_W.y(), c.p0_W.z(), c.p1_W.x(), c.p1_W.y(), c.p1_W.z(),
                          c.radius_m);
#endif
}

/// Segment length in metres.
inline double length_m(const Capsule& c) { return (c.p1_W - c.p0_W).norm(); }

/// The point of c's segment nearest to x_W, with the endpoints returned bit-exactly. The library
/// backends report witness points on the capsule surfaces; a surface witness lies along the outward
/// normal (or in the end cap) from the segment's closest point, so this recovers that point.
Eigen::Vector3d closest_point_on_segment(const Eigen::Vector3d& x_W, const Capsule& c);

/// Indices of two capsules in one array of capsules (a batch query, a watchdog cycle).
struct PairIndex {
  std::uint32_t a = 0;
  std::uint32_t b = 0;
  friend bool operator==(const PairIndex&, const PairIndex&) = default;
};

}  // namespace capwatch
