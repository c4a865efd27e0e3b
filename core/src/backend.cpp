#include "capwatch/core/backend.hpp"

#include "check_batch.hpp"
#include "result_check_fast.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace capwatch {
namespace {

// The check's tolerance for a pair: check_tolerance relative to the pair's size (the largest side
// of the endpoints' bounding box, or a radius; at least 1 m), plus 1e-12 of the largest |coordinate|
// for the rounding of coordinates far from the origin (~4500 ulp).
double pair_tolerance_m(const Capsule& a, const Capsule& b, double check_tolerance) {
  const Eigen::Vector3d lo = a.p0_W.cwiseMin(a.p1_W).cwiseMin(b.p0_W).cwiseMin(b.p1_W);
  const Eigen::Vector3d hi = a.p0_W.cwiseMax(a.p1_W).cwiseMax(b.p0_W).cwiseMax(b.p1_W);
  const double size = std::max({1.0, (hi - lo).maxCoeff(), a.radius_m, b.radius_m});
  const double coords = std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff());
  return check_tolerance * size + 1e-12 * coords;
}

// The axis distance of two segments is at least that of their bounding spheres (centre at the
// midpoint, radius half the length) and at most that of any pair of their endpoints.
double lower_bound_m(const Capsule& a, const Capsule& b) {
  const double centres = (0.5 * (a.p0_W + a.p1_W) - 0.5 * (b.p0_W + b.p1_W)).norm();
  return centres - 0.5 * (length_m(a) + length_m(b));
}

double upper_bound_squared(const Capsule& a, const Capsule& b) {
  return std::min({(a.p0_W - b.p0_W).squaredNorm(), (a.p0_W - b.p1_W).squaredNorm(),
                   (a.p1_W - b.p0_W).squaredNorm(), (a.p1_W - b.p1_W).squaredNorm()});
}

// x - tol > sqrt(bound2), without the square root (x is finite here).
bool above(double x, double tol, double bound2) {
  const double lim = x - tol;
  return lim > 0.0 && lim * lim > bound2;
}

DistanceResult failed_result() { return DistanceResult{}; }  // status failed, numbers NaN

// The pair's part of check_result's fast test (result_check_fast.hpp), known before the answer;
// false when the test does not apply (not a segment distance: the paper solver's answers are not,
// or a check_tolerance below the fast test's range).
[[gnu::always_inline]] inline bool fast_bounds(const Capsule& a, const Capsule& b,
                                               const BackendCapabilities& caps,
                                               check_detail::SegmentBounds& bounds) {
  if (!caps.segment_distance || !(caps.check_tolerance >= check_detail::kMinFastCheckTolerance)) {
    return false;
  }
  const double h = check_detail::half_tolerance_m(caps.check_tolerance, a.radius_m, b.radius_m);
  const Eigen::Vector3d da = a.p1_W - a.p0_W;
  const Eigen::Vector3d db = b.p1_W - b.p0_W;
  bounds = check_detail::segment_bounds(a.p0_W.data(), da.data(), a.radius_m, b.p0_W.data(),
                                        db.data(), b.radius_m, h);
  return true;
}

// check_result's fast test of an ok answer r, given fast_bounds of the pair: true means
// check_result passes r unchanged.
[[gnu::always_inline]] inline bool passes_fast(const check_detail::SegmentBounds& bounds,
                                               const BackendCapabilities& caps,
                                               const DistanceResult& r) {
  const bool have_axis = caps.witness_points || !std::isnan(r.axis_distance_m);
  // Without an axis distance check_result compares none: d + r_a + r_b passes what it is tested for.
  const double axis = have_axis ? r.axis_distance_m : r.distance_m + bounds.radii;
  if (!check_detail::passes_segment_bounds(bounds, r.distance_m, axis)) return false;
  return !caps.witness_points ||
         check_detail::passes_points_test(r.point_a_W.data(), r.point_b_W.data(), axis, bounds.h);
}

bool passes_fast(const Capsule& a, const Capsule& b, const BackendCapabilities& caps,
                 const DistanceResult& r) {
  check_detail::SegmentBounds bounds;
  return fast_bounds(a, b, caps, bounds) && passes_fast(bounds, caps, r);
}

}  // namespace

DistanceResult check_result(const Capsule& a, const Capsule& b, const BackendCapabilities& caps,
                            DistanceResult r) {
  constexpr double kNaN = DistanceResult::kNaN;
  if (!r.ok()) {
    r.distance_m = kNaN;
    r.axis_distance_m = kNaN;
    r.point_a_W.setConstant(kNaN);
    r.point_b_W.setConstant(kNaN);
    return r;
  }
  if (passes_fast(a, b, caps, r)) return r;
  const double tol = pair_tolerance_m(a, b, caps.check_tolerance);
  const double radii_m = a.radius_m + b.radius_m;
  // The distance: finite and inside what the domain allows (NaN fails every comparison).
  if (!(r.distance_m >= -radii_m - tol && r.distance_m <= kMaxAxisDistance_m)) {
    return failed_result();
  }
  const bool have_axis = caps.witness_points || !std::isnan(r.axis_distance_m);
  if (have_axis) {
    if (!(r.axis_distance_m >= -tol && r.axis_distance_m <= kMaxAxisDistance_m)) {
      return failed_result();
    }
    if (!(std::abs(r.distance_m - (r.axis_distance_m - radii_m)) <= tol)) return failed_result();
  }
  if (caps.witness_points) {
    if (!r.point_a_W.allFinite() || !r.point_b_W.allFinite()) return failed_result();
    // Points of the two segments are never closer than the segments: a reported axis distance
    // above the points' own distance is an over-estimate (the unsafe side). Points farther apart
    // than the axis distance only make the points inaccurate, which the library backends' projected
    // surface witnesses are (see docs/backends.md), so that side is not checked.
    if (above(r.axis_distance_m, tol, (r.point_a_W - r.point_b_W).squaredNorm())) {
      return failed_result();
    }
  }
  if (caps.segment_distance) {
    const double axis_m = r.distance_m + radii_m;
    if (above(axis_m, tol, upper_bound_squared(a, b)) || !(axis_m >= lower_bound_m(a, b) - tol)) {
      return failed_result();
    }
  }
  return r;
}

DistanceResult DistanceBackend::checked_distance(const Capsule& a, const Capsule& b) {
  // check_result, through its fast test, and the answer returned as it is when it passes, which is
  // what check_result would do. The pair's part of the fast test does not depend on the answer:
  // computed after the backend's call (so that nothing is kept across it) but independent of its
  // result, it runs while the backend's last operations complete.
  DistanceResult r = do_distance(a, b);
  const BackendCapabilities caps = capabilities();
  check_detail::SegmentBounds bounds;
  const bool fast = fast_bounds(a, b, caps, bounds);
  // One returned object on every path, so that do_distance builds it in the caller's result (no
  // copy of the result; a copy would read it back before its stores have retired).
  if (!(fast && r.ok() && passes_fast(bounds, caps, r))) r = check_result(a, b, caps, r);
  return r;
}

DistanceResult DistanceBackend::distance(const Capsule& a, const Capsule& b) {
  if (!is_valid(a) || !is_valid(b)) return failed_result();
  return checked_distance(a, b);
}

bool DistanceBackend::intersects(const Capsule& a, const Capsule& b, double inflate_m) {
  if (!is_valid(a) || !is_valid(b) || !std::isfinite(inflate_m)) return true;  // unknown: contact
  return do_intersects(a, b, inflate_m);
}

bool DistanceBackend::do_intersects(const Capsule& a, const Capsule& b, double inflate_m) {
  const DistanceResult r = check_result(a, b, capabilities(), do_distance(a, b));
  if (!r.ok()) return true;  // unknown is treated as contact
  return r.distance_m <= inflate_m;
}

void DistanceBackend::distance_batch(std::span<const Capsule> capsules,
                                     std::span<const PairIndex> pairs,
                                     std::span<DistanceResult> out) {
  if (out.size() != pairs.size()) {
    throw std::invalid_argument("distance_batch: out.size() != pairs.size()");
  }
  for (const PairIndex& p : pairs) {
    if (p.a >= capsules.size() || p.b >= capsules.size()) {
      throw std::invalid_argument("distance_batch: pair index out of range");
    }
  }
  const bool all_valid =
      std::all_of(capsules.begin(), capsules.end(), [](const Capsule& c) { return is_valid(c); });
  if (!all_valid) {  // rare: answer pair by pair, so that no invalid capsule reaches the backend
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      out[i] = distance(capsules[pairs[i].a], capsules[pairs[i].b]);
    }
    return;
  }
  do_distance_batch(capsules, pairs, out);
  const BackendCapabilities caps = capabilities();
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    out[i] = check_result(capsules[pairs[i].a], capsules[pairs[i].b], caps, out[i]);
  }
}

void DistanceBackend::do_distance_batch(std::span<const Capsule> capsules,
                                        std::span<const PairIndex> pairs,
                                        std::span<DistanceResult> out) {
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    out[i] = do_distance(capsules[pairs[i].a], capsules[pairs[i].b]);
  }
}

double check_signed_distance(const Capsule& a, const Capsule& b, const BackendCapabilities& caps,
                             double d, const Eigen::Vector3d* point_a_W,
                             const Eigen::Vector3d* point_b_W) {
  DistanceResult r{.distance_m = d,
                   .axis_distance_m = d + a.radius_m + b.radius_m,
                   .status = std::isnan(d) ? Status::failed : Status::ok};
  BackendCapabilities lean = caps;
  lean.witness_points = point_a_W != nullptr && point_b_W != nullptr;
  if (lean.witness_points) {
    r.point_a_W = *point_a_W;
    r.point_b_W = *point_b_W;
  }
  return check_result(a, b, lean, r).distance_m;
}

namespace {

// The shared prologue of the lean batches: sizes and indices (exceptions, as for distance_batch).
void check_lean_batch(const CapsuleBuffer& capsules, std::span<const PairIndex> pairs,
                      std::size_t out_size, const char* what) {
  check_batch_size(out_size, pairs.size(), what);
  // The vector loop finds the largest index; check_pair_indices says which one is out of range.
  if (!pairs.empty() && check_batch::max_pair_index(pairs.data(), pairs.size()) >= capsules.size()) {
    check_pair_indices(capsules, pairs, what);
  }
}

}  // namespace

namespace {

// What check_batch hands a pair it does not pass to: check_result, through check_signed_distance.
struct LeanCheck {
  const CapsuleBuffer& capsules;
  std::span<const PairIndex> pairs;
  const BackendCapabilities& caps;
  std::span<double> distance_m;
  std::span<Eigen::Vector3d> point_a_W, point_b_W;  // empty for signed_distance_batch

  static void decide(void* context, std::size_t i) {
    LeanCheck& c = *static_cast<LeanCheck*>(context);
    const Capsule a = c.capsules.capsule(c.pairs[i].a);
    const Capsule b = c.capsules.capsule(c.pairs[i].b);
    c.distance_m[i] = c.check_points() ? check_signed_distance(a, b, c.caps, c.distance_m[i],
                                                               &c.point_a_W[i], &c.point_b_W[i])
                                         : check_signed_distance(a, b, c.caps, c.distance_m[i]);
    if (std::isnan(c.distance_m[i]) && !c.point_a_W.empty()) {
      c.point_a_W[i].setConstant(DistanceResult::kNaN);
      c.point_b_W[i].setConstant(DistanceResult::kNaN);
    }
  }

  // The points are checked when there are any: closest_points_batch of a backend with witness
  // points (one without, such as libccd, reports NaN points and only its distance is checked).
  bool check_points() const { return !point_a_W.empty() && caps.witness_points; }

  // Whether the fast test decides for this backend: segment distances only, and a tolerance in
  // its range. Otherwise every answer takes the full check.
  bool fast_test_applies() const {
    return caps.segment_distance && caps.check_tolerance >= check_detail::kMinFastCheckTolerance;
  }

  void run() {
    static_assert(sizeof(Eigen::Vector3d) == 3 * sizeof(double), "points as x, y, z triples");
    if (!fast_test_applies()) {
      for (std::size_t i = 0; i < pairs.size(); ++i) decide(this, i);
      return;
    }
    const bool points = check_points();
    check_batch::run(capsules.records(), pairs.data(), pairs.size(), distance_m.data(),
                     points ? point_a_W.data()->data() : nullptr,
                     points ? point_b_W.data()->data() : nullptr, caps.check_tolerance, &decide,
                     this);
  }
};

}  // namespace

void DistanceBackend::signed_distance_batch(const CapsuleBuffer& capsules,
                                            std::span<const PairIndex> pairs,
                                            std::span<double> distance_m) {
  check_lean_batch(capsules, pairs, distance_m.size(), "signed_distance_batch");
  if (!capsules.all_valid()) {  // rare: pair by pair, so that no invalid capsule reaches the backend
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      distance_m[i] = distance(capsules.capsule(pairs[i].a), capsules.capsule(pairs[i].b)).distance_m;
    }
    return;
  }
  if (pairs.empty()) return;
  const BackendCapabilities caps = capabilities();
  LeanCheck check{capsules, pairs, caps, distance_m, {}, {}};
  if (check.fast_test_applies() &&
      do_signed_distance_batch_fused(capsules, pairs, distance_m,
                                     {caps.check_tolerance, &LeanCheck::decide, &check})) {
    return;  // the kernel ran the fast test and handed every pair it did not pass to decide
  }
  do_signed_distance_batch(capsules, pairs, distance_m);
  check.run();
}

void DistanceBackend::closest_points_batch(const CapsuleBuffer& capsules,
                                           std::span<const PairIndex> pairs,
                                           std::span<double> distance_m,
                                           std::span<Eigen::Vector3d> point_a_W,
                                           std::span<Eigen::Vector3d> point_b_W) {
  check_lean_batch(capsules, pairs, distance_m.size(), "closest_points_batch");
  check_batch_size(point_a_W.size(), pairs.size(), "closest_points_batch");
  check_batch_size(point_b_W.size(), pairs.size(), "closest_points_batch");
  if (!capsules.all_valid()) {  // rare: pair by pair, so that no invalid capsule reaches the backend
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      const DistanceResult r = distance(capsules.capsule(pairs[i].a), capsules.capsule(pairs[i].b));
      distance_m[i] = r.distance_m;
      point_a_W[i] = r.point_a_W;
      point_b_W[i] = r.point_b_W;
    }
    return;
  }
  if (pairs.empty()) return;
  do_closest_points_batch(capsules, pairs, distance_m, point_a_W, point_b_W);
  const BackendCapabilities caps = capabilities();
  LeanCheck{capsules, pairs, caps, distance_m, point_a_W, point_b_W}.run();
}

void DistanceBackend::do_signed_distance_batch(const CapsuleBuffer& capsules,
                                               std::span<const PairIndex> pairs,
                                               std::span<double> distance_m) {
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    // A declined pair (status != ok, e.g. a skip) has no answer, even where its result carries a
    // number: NaN, which the check keeps and a watchdog treats as a contact.
    const DistanceResult r = do_distance(capsules.capsule(pairs[i].a), capsules.capsule(pairs[i].b));
    distance_m[i] = r.ok() ? r.distance_m : DistanceResult::kNaN;
  }
}

bool DistanceBackend::do_signed_distance_batch_fused(const CapsuleBuffer&,
                                                     std::span<const PairIndex>,
                                                     std::span<double>, const FusedCheck&) {
  return false;
}

void DistanceBackend::do_closest_points_batch(const CapsuleBuffer& capsules,
                                              std::span<const PairIndex> pairs,
                                              std::span<double> distance_m,
                                              std::span<Eigen::Vector3d> point_a_W,
                                              std::span<Eigen::Vector3d> point_b_W) {
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const DistanceResult r = do_distance(capsules.capsule(pairs[i].a), capsules.capsule(pairs[i].b));
    distance_m[i] = r.ok() ? r.distance_m : DistanceResult::kNaN;
    point_a_W[i] = r.point_a_W;
    point_b_W[i] = r.point_b_W;
  }
}

}  // namespace capwatch
