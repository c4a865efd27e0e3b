// Method. With r = b0 - a0, the squared distance q(s, t) = |a(s) - b(t)|^2 = |s da - t db - r|^2 is
// a convex quadratic on the unit square of the segment parameters. Its constrained minimum is found
// by clamp and reproject:
//   s1 = clamp(s_line),   t = clamp(T(s1)),   s = clamp(S(t)),
// where s_line is the parameter on a of the line-line closest points, clamp is to [0, 1], and the
// projections onto the lines are T(s) = (s da.db - r.db) / |db|^2 (the parameter of the foot of
// a(s) on line b) and S(t) = (t da.db + r.da) / |da|^2 (that of b(t) on line a).
//
// Why it is the exact minimum. Let g(s) = min over real t of q(s, t) = q(s, T(s)), the squared
// distance of a(s) from line b: a convex quadratic, minimised at s_line (by every s when the
// segments are parallel). So s1 minimises g on [0, 1], and P = (s1, T(s1)) minimises q on the strip
// [0, 1] x R, which contains the square.
//  (a) T(s1) in [0, 1]: P lies in the square, so it is the minimum; then t = T(s1), and
//      s = clamp(S(t)), the minimiser of q(., t) on [0, 1], is s1 again (or, for parallel segments,
//      an s at the same distance).
//  (b) T(s1) > 1: let M be a minimiser on the square. As q(P) <= q(M) and q is convex, q does not
//      increase from M towards P; if M had t < 1, the segment M -> P, which stays in the strip,
//      would cross the edge t = 1 at a point of the square no worse than M. So the edge t = 1
//      holds a minimiser, and the minimum on that edge is s = clamp(S(1)): exactly the method.
//  (c) T(s1) < 0: the same with the edge t = 0.
// Zero-length segments need no special case: 1/|d|^2 = 0 (CapsuleBuffer::inverse_length_sq) makes
// a projection onto a point return its start, and n = 0 gives s_line = 0. There is no tolerance at
// all, and s, t stay in [0, 1] whatever the rounding, so the answer is always a real pair of points
// on the two segments, an upper bound on the true distance.
//
// Accuracy. The argument of (a)-(c) holds for any s1 in [0, 1] with the bound
// min <= answer <= max(min, g(s1)) (in (b), q <= max(q(M), q(P)) along M -> P), so an error in
// s_line costs only what it costs on g, whose curvature is |da|^2 sin^2(angle): near parallel,
// where s_line is inaccurate, g is flat and s1 hardly matters; at large angles s_line is accurate.
// Computing s_line in the cross-product form (r x db).(da x db) / |da x db|^2, whose error is
// ~eps/sin(angle), keeps the product at the rounding level of the inputs (the normal equations,
// eps/sin^2, would not). The projections T and S are well conditioned. The problem is posed in the
// frame at a0 (r, da, db are differences of world coordinates), so coordinates far from the world
// origin lose nothing. The batch kernel (exact_batch-inl.h) is the same arithmetic, one lane per
// pair (segment_kernel.hpp).
#include "capwatch/backends/exact.hpp"

#include "capwatch/backends/exact_simd.hpp"

#include "exact_batch.hpp"
#include "segment_kernel.hpp"

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace capwatch {

namespace {

static_assert(sizeof(Eigen::Vector3d) == 3 * sizeof(double),
              "the kernel writes points as x, y, z triples into arrays of Eigen::Vector3d");

double* xyz(std::span<Eigen::Vector3d> points) {
  return points.empty() ? nullptr : points.data()->data();
}

}  // namespace

namespace {

// The exact method for one pair, written straight into its outputs: the axis distance, the
// parameters and the closest points (pa on segment a, pb on segment b). Inlined into do_distance,
// the per-call path: no call, and the points stored component by component into the result (a
// point built on the stack and copied as a Vector3d costs a stalled store-to-load forwarding). No
// branch on the data either: the clamps and the endpoint choices are selects between values
// computed in every case, as in the batch kernel.
[[gnu::always_inline]] inline void closest_points(const Eigen::Vector3d& a0,
                                                  const Eigen::Vector3d& a1,
                                                  const Eigen::Vector3d& b0,
                                                  const Eigen::Vector3d& b1, double& axis_m,
                                                  double& s, double& t, double* pa, double* pb) {
  const double dax = a1.x() - a0.x(), day = a1.y() - a0.y(), daz = a1.z() - a0.z();
  const double dbx = b1.x() - b0.x(), dby = b1.y() - b0.y(), dbz = b1.z() - b0.z();
  const double rx = b0.x() - a0.x(), ry = b0.y() - a0.y(), rz = b0.z() - a0.z();
  // The same 1/|d|^2 as a CapsuleBuffer stores, so that the batch kernel agrees bit for bit.
  const double inv_aa = CapsuleBuffer::inverse_length_sq(dax * dax + day * day + daz * daz);
  const double inv_bb = CapsuleBuffer::inverse_length_sq(dbx * dbx + dby * dby + dbz * dbz);
  const exact_detail::ClosestParameters c =
      exact_detail::closest_parameters(rx, ry, rz, dax, day, daz, inv_aa, dbx, dby, dbz, inv_bb);
  axis_m = std::sqrt(c.distance_sq_m2);
  s = c.s;
  t = c.t;
  // Endpoints bit-exactly (at s = 0, p0 + 0 * d is p0 already), interior points from the start.
  using exact_detail::end_or;
  pa[0] = end_or(c.s, a1.x(), a0.x() + c.s * dax);
  pa[1] = end_or(c.s, a1.y(), a0.y() + c.s * day);
  pa[2] = end_or(c.s, a1.z(), a0.z() + c.s * daz);
  pb[0] = end_or(c.t, b1.x(), b0.x() + c.t * dbx);
  pb[1] = end_or(c.t, b1.y(), b0.y() + c.t * dby);
  pb[2] = end_or(c.t, b1.z(), b0.z() + c.t * dbz);
}

}  // namespace

SegmentClosestPoints segment_closest_points(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                            const Eigen::Vector3d& b0, const Eigen::Vector3d& b1) {
  SegmentClosestPoints out;
  closest_points(a0, a1, b0, b1, out.distance, out.s, out.t, out.point_a.data(),
                 out.point_b.data());
  return out;
}

ExactBackend::ExactBackend() { exact_simd_target(); }

DistanceResult ExactBackend::do_distance(const Capsule& a, const Capsule& b) {
  // The returned object is built in place (the diagnostics keep their defaults); the kernel's
  // stores replace the defaults of the distance and the points.
  DistanceResult r;
  double s = 0.0, t = 0.0;
  closest_points(a.p0_W, a.p1_W, b.p0_W, b.p1_W, r.axis_distance_m, s, t, r.point_a_W.data(),
                 r.point_b_W.data());
  // The axis distance from the local frame: more accurate than |pa - pb|.
  r.distance_m = r.axis_distance_m - a.radius_m - b.radius_m;
  r.status = Status::ok;
  return r;
}

void ExactBackend::do_distance_batch(std::span<const Capsule> capsules,
                                     std::span<const PairIndex> pairs,
                                     std::span<DistanceResult> out) {
  buffer_.assign(capsules);
  const std::size_t n = pairs.size();
  // resize() keeps the capacity: after the first call of a given size nothing is allocated.
  distance_m_.resize(n);
  axis_distance_m_.resize(n);
  point_a_W_.resize(n);
  point_b_W_.resize(n);
  if (n == 0) return;
  exact_batch::run(exact_batch::arrays_of(buffer_), pairs.data(), n,
                   {distance_m_.data(), axis_distance_m_.data(), xyz(point_a_W_), xyz(point_b_W_)});
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = DistanceResult{.distance_m = distance_m_[i],
                            .axis_distance_m = axis_distance_m_[i],
                            .point_a_W = point_a_W_[i],
                            .point_b_W = point_b_W_[i],
                            .status = Status::ok};
  }
}

void ExactBackend::do_signed_distance_batch(const CapsuleBuffer& capsules,
                                            std::span<const PairIndex> pairs,
                                            std::span<double> distance_m) {
  if (pairs.empty()) return;
  exact_batch::run(exact_batch::arrays_of(capsules), pairs.data(), pairs.size(),
                   {distance_m.data(), nullptr, nullptr, nullptr});
}

bool ExactBackend::do_signed_distance_batch_fused(const CapsuleBuffer& capsules,
                                                  std::span<const PairIndex> pairs,
                                                  std::span<double> distance_m,
                                                  const FusedCheck& check) {
  return exact_batch::run_fused(exact_batch::arrays_of(capsules), pairs.data(), pairs.size(),
                                distance_m.data(), check);
}

void ExactBackend::do_closest_points_batch(const CapsuleBuffer& capsules,
                                           std::span<const PairIndex> pairs,
                                           std::span<double> distance_m,
                                           std::span<Eigen::Vector3d> point_a_W,
                                           std::span<Eigen::Vector3d> point_b_W) {
  if (pairs.empty()) return;
  exact_batch::run(exact_batch::arrays_of(capsules), pairs.data(), pairs.size(),
                   {distance_m.data(), nullptr, xyz(point_a_W), xyz(point_b_W)});
}

std::unique_ptr<DistanceBackend> ExactBackend::clone() const {
  return std::make_unique<ExactBackend>(*this);
}

void register_exact(Registry& registry) {
  registry.add({"exact", "capwatch", "0.1.0",
                "robust segment closest points in double (clamp and reproject; SIMD batch kernel)",
                /*crash_safe=*/true, /*aborts_on_pair_sets=*/"", /*watchdog_caveat=*/""},
               [](const BackendOptions&) { return std::make_unique<ExactBackend>(); });
}

}  // namespace capwatch
