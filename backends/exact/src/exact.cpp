// Method. The squared distance |a(s) - b(t)|^2 is convex on the unit square, so its minimum is either
// an interior stationary point or lies on the square's boundary, where it is one of the four
// endpoint-to-segment distances (point-segment projection is well conditioned). When the directions
// are well separated, the line-line parameters decide which of these candidates can hold the
// minimum (the interior point, or the at most two edges whose bounds the line-line point violates);
// near parallel, all four edges are evaluated and the interior point is added when it is inside.
// Every candidate is a real pair of points on the two segments, so each is an upper bound on the true
// distance and an inaccurate interior guess can never make the answer too small; the interior guess
// is polished by alternating projections, each of which can only lower it.
//
// Tolerances. The only decision with a threshold is "numerically parallel": |da x db| <= eps |da||db|,
// i.e. sin(angle) below the double epsilon — a dimensionless test. Below it the boundary candidates
// are exact up to |d| * sin(angle) ~ 1e-16 |d|. A segment is a point only when its length is exactly
// zero; a tiny non-zero segment is projected onto like any other (its parameter is clamped to [0, 1],
// so the result stays on the segment whatever the rounding). The problem is first translated to a
// local origin so that coordinates far from the world origin lose no precision in the differences.
#include "capwatch/backends/exact.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>

namespace capwatch {
namespace {

using Eigen::Vector3d;

// Point on the segment p0 + t d, returning the endpoints bit-exactly at t = 0 and t = 1.
Vector3d at(const Vector3d& p0, const Vector3d& p1, const Vector3d& d, double t) {
  if (t <= 0.0) return p0;
  if (t >= 1.0) return p1;
  return p0 + t * d;
}

// Parameter in [0, 1] of the point of segment p0 + t d nearest to x; dd = d.d.
double project(const Vector3d& x, const Vector3d& p0, const Vector3d& d, double dd) {
  if (dd == 0.0) return 0.0;
  const double t = (x - p0).dot(d) / dd;
  return std::clamp(t, 0.0, 1.0);  // a NaN from an underflowed dd compares false and is caught below
}

struct Candidate {
  double s = 0.0, t = 0.0, d2 = std::numeric_limits<double>::infinity();
};

}  // namespace

SegmentClosestPoints segment_closest_points(const Vector3d& a0_in, const Vector3d& a1_in,
                                            const Vector3d& b0_in, const Vector3d& b1_in) {
  const Vector3d origin = a0_in;
  const Vector3d a0 = Vector3d::Zero();
  const Vector3d a1 = a1_in - origin;
  const Vector3d b0 = b0_in - origin;
  const Vector3d b1 = b1_in - origin;
  const Vector3d da = a1 - a0;
  const Vector3d db = b1 - b0;
  const double aa = da.squaredNorm();
  const double bb = db.squaredNorm();

  Candidate best;
  auto consider = [&](double s, double t) {
    if (!(s >= 0.0 && s <= 1.0)) s = 0.0;  // NaN guard: fall back to an endpoint, still on the segment
    if (!(t >= 0.0 && t <= 1.0)) t = 0.0;
    const double d2 = (at(a0, a1, da, s) - at(b0, b1, db, t)).squaredNorm();
    if (d2 < best.d2) best = {s, t, d2};
  };
  // The four edges of the parameter square: an endpoint of one segment against the other segment.
  auto edge_s0 = [&] { consider(0.0, project(a0, b0, db, bb)); };
  auto edge_s1 = [&] { consider(1.0, project(a1, b0, db, bb)); };
  auto edge_t0 = [&] { consider(project(b0, a0, da, aa), 0.0); };
  auto edge_t1 = [&] { consider(project(b1, a0, da, aa), 1.0); };

  const Vector3d n = da.cross(db);
  const double nn = n.squaredNorm();
  // sin^2(angle) above 1e-6: the line-line parameters below carry a relative error of at most
  // ~eps / sin(angle) ~ 2e-13, accurate enough to decide which edges can hold the minimum.
  const bool well_separated_directions = aa > 0.0 && bb > 0.0 && nn > 1e-6 * aa * bb;
  if (!well_separated_directions) {
    // Parallel, nearly parallel or degenerate: all four edges. On parallel segments the minimum is
    // attained on an edge; near parallel, an interior minimum (if any) is polished in below.
    edge_s0();
    edge_s1();
    edge_t0();
    edge_t1();
  }
  const double eps = std::numeric_limits<double>::epsilon();
  if (aa > 0.0 && bb > 0.0 && nn > eps * eps * aa * bb) {
    // Line-line closest parameters from the cross-product form, which loses only eps / sin(angle)
    // relative accuracy (the normal equations lose eps / sin^2).
    const Vector3d r = b0 - a0;
    const double s = r.cross(db).dot(n) / nn;
    const double t = r.cross(da).dot(n) / nn;
    const bool s_inside = s >= 0.0 && s <= 1.0;
    const bool t_inside = t >= 0.0 && t <= 1.0;
    if (s_inside && t_inside) {
      // Interior stationary point: the global minimum of the convex distance. Polish by alternating
      // exact one-dimensional minimisations, which never increase the distance and put the pair on
      // the floor of the distance function's valley.
      const double ti = project(at(a0, a1, da, s), b0, db, bb);
      const double si = project(at(b0, b1, db, ti), a0, da, aa);
      consider(s, t);
      consider(si, project(at(a0, a1, da, si), b0, db, bb));
    } else if (well_separated_directions) {
      // The unconstrained minimum lies outside the square. Along the segment from the constrained
      // minimum to it the convex distance strictly decreases, so that segment leaves the square
      // through an edge whose bound the unconstrained minimum violates: only those edges can hold
      // the constrained minimum (at most two).
      if (s < 0.0) edge_s0();
      if (s > 1.0) edge_s1();
      if (t < 0.0) edge_t0();
      if (t > 1.0) edge_t1();
    }
  }

  SegmentClosestPoints out;
  out.s = best.s;
  out.t = best.t;
  out.distance = std::sqrt(best.d2);
  out.point_a = at(a0, a1, da, best.s) + origin;
  out.point_b = at(b0, b1, db, best.t) + origin;
  if (best.s <= 0.0) out.point_a = a0_in;  // exact endpoints, no round trip through the origin
  if (best.s >= 1.0) out.point_a = a1_in;
  if (best.t <= 0.0) out.point_b = b0_in;
  if (best.t >= 1.0) out.point_b = b1_in;
  return out;
}

DistanceResult ExactBackend::do_distance(const Capsule& a, const Capsule& b) {
  const SegmentClosestPoints c = segment_closest_points(a.p0_W, a.p1_W, b.p0_W, b.p1_W);
  DistanceResult r;
  r.point_a_W = c.point_a;
  r.point_b_W = c.point_b;
  r.axis_distance_m = c.distance;  // from the local frame: more accurate than |point_a - point_b|
  r.distance_m = c.distance - a.radius_m - b.radius_m;
  r.status = Status::ok;
  return r;
}

std::unique_ptr<DistanceBackend> ExactBackend::clone() const {
  return std::make_unique<ExactBackend>(*this);
}

void register_exact(Registry& registry) {
  registry.add({"exact", "capwatch", "0.1.0",
                "robust segment closest points in double (boundary candidates + polished interior)",
                /*crash_safe=*/true},
               [](const BackendOptions&) { return std::make_unique<ExactBackend>(); });
}

}  // namespace capwatch
