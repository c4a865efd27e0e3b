// The conformance suite: every scenario is written once against the DistanceBackend interface and
// instantiated on every backend of the registry (paper, exact, reference and the library backends).
//
//  - Known answers: hand-built pairs whose distance and closest points are known exactly.
//  - Agreement with `reference` on every seeded pair set, within a tolerance named per backend.
//  Both through each way of asking (Path): distance() per pair, distance_batch() and the lean
//  closest_points_batch() over a CapsuleBuffer (exact's SIMD kernel), with the same expectations.
//  - intersects(a, b, inflate) against `reference` for inflations just above and just below the
//    true distance (by a margin well above the backend's tolerance).
//
// Where a backend cannot meet a scenario, kDeviations says so with the reason, and the test then
// asserts that the deviation really occurs (so the table cannot go stale). What a backend cannot do
// by design is read from its capabilities: a backend without separation distance (libccd) must
// answer separated pairs with Status::unsupported; one without witness points is not asked for them.
#include "capwatch/backends/all.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/pair_sets.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <string>

namespace capwatch {
namespace {

using Eigen::Vector3d;

// Absolute tolerance (m) on distances, for pairs within the unit cube and for pairs 1e3 m from the
// origin (the `far` set and the far known answers). Measured with `capwatch accuracy`; the GJK
// tolerances are those of the libraries' own termination criteria, not of the geometry.
struct Tolerance {
  double near_m;
  double far_m;
};
const std::map<std::string, Tolerance> kTolerance{
    {"reference", {1e-15, 1e-12}},  {"exact", {1e-12, 1e-12}},    {"paper", {1e-12, 1e-9}},
    {"fcl", {1e-12, 1e-9}},         {"bullet", {1e-12, 1e-9}},    {"fcl-gjk", {5e-3, 5e-3}},
    {"bullet-gjk", {1e-6, 1e-6}},   {"libccd", {5e-3, 5e-3}},
};

Tolerance tolerance(const std::string& backend) {
  const auto it = kTolerance.find(backend);
  if (it == kTolerance.end()) {
    ADD_FAILURE() << "backend " << backend << " has no tolerance in kTolerance";
    return {0.0, 0.0};
  }
  return it->second;
}

// How a backend departs from a scenario; the test asserts each listed effect occurs and no other.
struct Deviation {
  bool off = false;              ///< some answers are beyond the tolerance (or intersects is wrong)
  std::vector<Status> statuses;  ///< statuses given instead of a number
  bool aborts = false;           ///< the library kills the process (checked by a death test)
  /// For aborts: the pair pair_set(<set>, aborting_set_size, aborting_seed)[aborting_pair] does it.
  std::size_t aborting_set_size = 0;
  std::uint64_t aborting_seed = 0;
  std::size_t aborting_pair = 0;
  std::string reason;
};

Deviation off(std::string reason) { return {true, {}, false, 0, 0, 0, std::move(reason)}; }
Deviation gives(std::vector<Status> statuses, std::string reason, bool also_off = false) {
  return {also_off, std::move(statuses), false, 0, 0, 0, std::move(reason)};
}
Deviation aborts(std::size_t set_size, std::uint64_t seed, std::size_t pair, std::string reason) {
  return {false, {}, true, set_size, seed, pair, std::move(reason)};
}

const char* const kParallel = "no branch for parallel segments: A is singular (DESIGN §1)";
const char* const kZeroLength = "no branch for zero-length segments: A is singular (DESIGN §1)";
const char* const kCaseBC =
    "case B measures to the other's infinite line (under-estimates), case C takes the nearer "
    "endpoints (over-estimates: the unsafe side) (DESIGN §1)";
const char* const kUnknownIsContact =
    "pairs it does not answer (ill-conditioned, parallel, degenerate) are reported as contact, so "
    "intersects is true below the true distance";
const char* const kNormalEquations =
    "closed form from the normal equations: the error grows like eps / sin^2(angle) near parallel";
const char* const kFclEpaAborts =
    "FCL 0.7's EPA asserts (isOutsidePolytopeFace, upstream issue #322) and aborts the process on "
    "overlapping pairs whose segments nearly intersect or whose Minkowski difference is nearly "
    "flat; it is also slow on near-parallel pairs";

const char* const kFclEpaDeclined =
    "declined (failed) without calling FCL where an endpoint of one segment lies within 1e-2 of the "
    "summed radii of the other segment: FCL's EPA has no iteration limit there (fcl_gjk_declines)";
const char* const kFclGjkBareDeclined =
    "declined (failed) without calling FCL where the radii sum to less than 1e-4 m: on bare "
    "segments FCL's GJK stops at a tie of a segment's support function and returns an endpoint's "
    "distance, an over-estimate with status ok (fcl_gjk_declines)";
const char* const kFclEpaDeclinedIsContact =
    "the pairs it declines (an endpoint within 1e-2 of the summed radii of the other segment) are "
    "reported as contact, so intersects is true below the true distance";

const char* const kBulletGjkMissed =
    "for some overlapping pairs btGjkPairDetector returns a large positive distance where "
    "contactPairTest on the same shapes is right (missed collisions); its witness points are closer "
    "than that distance, so check_result turns these answers into failed, which intersects reports "
    "as contact";
const char* const kBulletGjkFlat =
    "GJK/EPA on nearly flat Minkowski differences over-estimates the distance beyond 1e-6 m; its "
    "witness points are closer than that distance, so check_result turns these answers into "
    "failed, which intersects reports as contact";
const char* const kCheckedOut =
    "; check_result fails the answers that break its bounds (depth above the sum of the radii, or "
    "outside the endpoint and bounding-sphere bounds)";
const char* const kLibccdZeroDepth =
    "ccdGJKPenetration (EPA) returns a depth of ~0 instead of the sum of the radii when the "
    "segments (nearly) intersect";

// (backend, scenario) -> the expected deviation. Scenarios are the known-answer names, "set:<name>"
// for agreement on a pair set and "intersects:<name>" for the intersects check on it.
const std::map<std::pair<std::string, std::string>, Deviation> kDeviations{
    {{"paper", "parallel_offset"}, gives({Status::parallel}, kParallel)},
    {{"paper", "collinear_gap"}, gives({Status::parallel}, kParallel)},
    {{"paper", "collinear_overlapping"}, gives({Status::parallel}, kParallel)},
    {{"paper", "zero_length_vs_segment"}, gives({Status::degenerate}, kZeroLength)},
    {{"paper", "zero_length_vs_zero_length"}, gives({Status::degenerate}, kZeroLength)},
    {{"paper", "bare_point_over_midpoint"}, gives({Status::degenerate}, kZeroLength)},
    {{"paper", "thin_point_over_midpoint"}, gives({Status::degenerate}, kZeroLength)},
    {{"fcl-gjk", "bare_point_over_midpoint"}, gives({Status::failed}, kFclGjkBareDeclined)},
    {{"fcl-gjk", "bare_segment_over_midpoint"}, gives({Status::failed}, kFclGjkBareDeclined)},
    {{"fcl-gjk", "endpoint_to_interior_lines_meet_outside"},
     gives({Status::failed}, kFclGjkBareDeclined)},
    {{"fcl-gjk", "endpoint_to_endpoint_foot_off_segment"},
     gives({Status::failed}, kFclGjkBareDeclined)},
    {{"paper", "endpoint_to_interior_lines_meet_outside"},
     off("case C takes the two nearer endpoints, but the nearest point of b is interior: "
         "over-estimate, the unsafe side")},
    {{"paper", "endpoint_to_endpoint_foot_off_segment"},
     off("case B measures to the other's infinite line; the foot lies off the segment: "
         "under-estimate")},
    {{"paper", "set:random"}, off(kCaseBC)},
    {{"paper", "set:near_parallel"},
     gives({Status::ill_conditioned, Status::parallel},
           std::string("kappa_inf above the limit, or exactly parallel: skipped; and ") + kCaseBC,
           true)},
    {{"paper", "set:zero_length"},
     gives({Status::ill_conditioned, Status::degenerate},
           "zero-length segments make A singular; near-zero ones ill-conditioned")},
    {{"paper", "set:far"}, off(kCaseBC)},
    {{"paper", "intersects:random"}, off(kCaseBC)},
    {{"paper", "intersects:near_parallel"}, off(kUnknownIsContact)},
    {{"paper", "intersects:zero_length"}, off(kUnknownIsContact)},
    {{"paper", "intersects:far"}, off(kCaseBC)},
    {{"fcl", "set:near_parallel"}, off(kNormalEquations)},
    {{"bullet", "set:near_parallel"}, off(kNormalEquations)},
    {{"fcl-gjk", "set:near_parallel"}, gives({Status::failed}, kFclEpaDeclined)},
    {{"fcl-gjk", "intersects:near_parallel"}, off(kFclEpaDeclinedIsContact)},
    {{"fcl-gjk", "collinear_overlapping"}, gives({Status::failed}, kFclEpaDeclined)},
    {{"fcl-gjk", "set:crossing"}, gives({Status::failed}, kFclEpaDeclined)},
    {{"fcl-gjk", "intersects:crossing"}, off(kFclEpaDeclinedIsContact)},
    {{"fcl-gjk", "set:touching"}, aborts(500, 20261214, 125, kFclEpaAborts)},
    {{"fcl-gjk", "intersects:touching"}, aborts(500, 20261214, 125, kFclEpaAborts)},
    {{"fcl", "intersects:near_parallel"}, off(kNormalEquations)},
    {{"bullet", "intersects:near_parallel"}, off(kNormalEquations)},
    {{"bullet-gjk", "intersects:near_parallel"}, off(kBulletGjkFlat)},
    {{"bullet-gjk", "intersects:touching"}, off(kBulletGjkMissed)},
    {{"bullet-gjk", "intersects:overlapping"}, off(kBulletGjkMissed)},
    {{"libccd", "set:random"}, off(kLibccdZeroDepth)},
    {{"libccd", "set:near_parallel"},
     gives({Status::failed}, std::string(kLibccdZeroDepth) + kCheckedOut, true)},
    {{"libccd", "set:crossing"}, off(kLibccdZeroDepth)},
    {{"libccd", "set:zero_length"}, off(kLibccdZeroDepth)},
    {{"libccd", "set:overlapping"}, off(kLibccdZeroDepth)},
    {{"bullet-gjk", "collinear_overlapping"},
     gives({Status::failed},
           "EPA on the flat Minkowski difference of collinear segments stops short of the depth; "
           "its witness points are closer than the distance it reports, so check_result fails it")},
    {{"bullet-gjk", "set:near_parallel"}, gives({Status::failed}, kBulletGjkFlat)},
    {{"bullet-gjk", "set:touching"}, gives({Status::failed}, kBulletGjkMissed)},
    {{"bullet-gjk", "set:overlapping"}, gives({Status::failed}, kBulletGjkMissed)},
};

const Deviation* deviation(const std::string& backend, const std::string& scenario) {
  const auto it = kDeviations.find({backend, scenario});
  return it == kDeviations.end() ? nullptr : &it->second;
}

void report(const std::string& backend, const std::string& scenario, const Deviation& d,
            const std::string& observed) {
  std::printf("[deviation] %-10s %-30s %s (observed: %s)\n", backend.c_str(), scenario.c_str(),
              d.reason.c_str(), observed.c_str());
}

Capsule make(const Vector3d& p0, const Vector3d& p1, double r) {
  Capsule c;
  c.p0_W = p0;
  c.p1_W = p1;
  c.radius_m = r;
  return c;
}

double distance_to_segment(const Vector3d& x, const Capsule& c) {
  const Vector3d d = c.p1_W - c.p0_W;
  const double dd = d.squaredNorm();
  const double t = dd == 0.0 ? 0.0 : std::clamp((x - c.p0_W).dot(d) / dd, 0.0, 1.0);
  return (c.p0_W + t * d - x).norm();
}

// The ways a caller asks a backend, each checked against the same expectations: distance() per
// pair, distance_batch() over a capsule list, and the lean closest_points_batch() over a
// CapsuleBuffer (whose answer has no status: NaN is shown as failed, and its axis distance is
// distance + r_a + r_b).
enum class Path { distance, distance_batch, lean_batch };
const Path kPaths[] = {Path::distance, Path::distance_batch, Path::lean_batch};

std::string path_name(Path p) {
  switch (p) {
    case Path::distance: return "distance";
    case Path::distance_batch: return "distance_batch";
    case Path::lean_batch: return "closest_points_batch";
  }
  return "?";
}

std::vector<DistanceResult> answers(DistanceBackend& backend, const std::vector<CapsulePair>& set,
                                    Path path) {
  std::vector<DistanceResult> out(set.size());
  if (path == Path::distance) {
    for (std::size_t i = 0; i < set.size(); ++i) out[i] = backend.distance(set[i].a, set[i].b);
    return out;
  }
  std::vector<Capsule> capsules;
  std::vector<PairIndex> pairs;
  for (const CapsulePair& p : set) {
    pairs.push_back({static_cast<std::uint32_t>(capsules.size()),
                     static_cast<std::uint32_t>(capsules.size() + 1)});
    capsules.push_back(p.a);
    capsules.push_back(p.b);
  }
  if (path == Path::distance_batch) {
    backend.distance_batch(capsules, pairs, out);
    return out;
  }
  const CapsuleBuffer buffer(capsules);
  std::vector<double> d(set.size());
  std::vector<Vector3d> pa(set.size()), pb(set.size());
  backend.closest_points_batch(buffer, pairs, d, pa, pb);
  for (std::size_t i = 0; i < set.size(); ++i) {
    if (std::isnan(d[i])) continue;  // failed, numbers NaN
    out[i].status = Status::ok;
    out[i].distance_m = d[i];
    out[i].axis_distance_m = d[i] + set[i].a.radius_m + set[i].b.radius_m;
    out[i].point_a_W = pa[i];
    out[i].point_b_W = pb[i];
  }
  return out;
}

struct KnownAnswer {
  std::string name;
  Capsule a, b;
  double distance_m;      ///< signed surface distance
  bool far;               ///< 1e3 m from the origin: the far tolerance applies
  std::optional<Vector3d> point_a_W, point_b_W;  ///< when the closest points are unique
};

const Vector3d kFar_W(1000.0, -1000.0, 1000.0);

std::vector<KnownAnswer> known_answers() {
  std::vector<KnownAnswer> k;
  // Perpendicular segments crossing at interior points, 0.5 apart.
  k.push_back({"crossing", make({-1, 0, 0}, {1, 0, 0}, 0.1), make({0, -1, 0.5}, {0, 1, 0.5}, 0.2),
               0.2, false, Vector3d(0, 0, 0), Vector3d(0, 0, 0.5)});
  // Parallel, offset by 1, overlapping along x: every point of the overlap is a closest point.
  k.push_back({"parallel_offset", make({0, 0, 0}, {2, 0, 0}, 0.1),
               make({0.5, 1, 0}, {1.5, 1, 0}, 0.1), 0.8, false, std::nullopt, std::nullopt});
  k.push_back({"collinear_gap", make({0, 0, 0}, {1, 0, 0}, 0.1), make({1.5, 0, 0}, {3, 0, 0}, 0.1),
               0.3, false, Vector3d(1, 0, 0), Vector3d(1.5, 0, 0)});
  k.push_back({"collinear_overlapping", make({0, 0, 0}, {2, 0, 0}, 0.1),
               make({1, 0, 0}, {3, 0, 0}, 0.1), -0.2, false, std::nullopt, std::nullopt});
  // a's end (1,0,0) and b's start (2,1,0): b runs away from a, a away from b; the lines meet at
  // (1.5,0,0), beyond both segments (paper case C, where its endpoint rule is right).
  k.push_back({"endpoint_to_endpoint", make({0, 0, 0}, {1, 0, 0}, 0.2),
               make({2, 1, 0}, {3, 3, 0}, 0.3), std::sqrt(2.0) - 0.5, false, Vector3d(1, 0, 0),
               Vector3d(2, 1, 0)});
  // Coplanar lines that meet beyond both segments (both paper parameters out of range: case C),
  // yet the point of b nearest to a's end is interior to b.
  k.push_back({"endpoint_to_interior_lines_meet_outside", make({0, 0, 0}, {1, 0, 0}, 0.0),
               make({2, 1, 0}, {-2, 3, 0}, 0.0), std::sqrt(1.8), false, Vector3d(1, 0, 0),
               Vector3d(1.6, 1.2, 0)});
  k.push_back({"endpoint_to_interior", make({0, 0, 0}, {1, 0, 0}, 0.1),
               make({1.5, -1, 0.3}, {1.5, 1, 0.3}, 0.1), std::sqrt(0.34) - 0.2, false,
               Vector3d(1, 0, 0), Vector3d(1.5, 0, 0.3)});
  // The line-line closest point is interior to a but before the start of b (paper case B), and
  // the foot of the perpendicular from b's start onto a's line lies beyond a's end: the answer is
  // endpoint to endpoint, sqrt(0.25 + 1 + 1) = 1.5.
  k.push_back({"endpoint_to_endpoint_foot_off_segment", make({0, 0, 0}, {1, 0, 0}, 0.0),
               make({1.5, 1, 1}, {2.5, 2, 1}, 0.0), 1.5, false, Vector3d(1, 0, 0),
               Vector3d(1.5, 1, 1)});
  k.push_back({"zero_length_vs_segment", make({0.5, 1, 0}, {0.5, 1, 0}, 0.1),
               make({0, 0, 0}, {1, 0, 0}, 0.2), 0.7, false, Vector3d(0.5, 1, 0),
               Vector3d(0.5, 0, 0)});
  k.push_back({"zero_length_vs_zero_length", make({0, 0, 0}, {0, 0, 0}, 0.1),
               make({1, 2, 2}, {1, 2, 2}, 0.2), 2.7, false, Vector3d(0, 0, 0), Vector3d(1, 2, 2)});
  // Bare segments (radius 0) with the nearest point over a's midpoint, where a segment's support
  // function ties between its ends: a point, and a segment perpendicular to a.
  k.push_back({"bare_point_over_midpoint", make({0, 0, 0}, {1, 0, 0}, 0.0),
               make({0.5, 1, 0}, {0.5, 1, 0}, 0.0), 1.0, false, Vector3d(0.5, 0, 0),
               Vector3d(0.5, 1, 0)});
  // The same tie just above fcl-gjk's bound for bare segments: answered, within its tolerance.
  k.push_back({"thin_point_over_midpoint", make({0, 0, 0}, {1, 0, 0}, 5e-4),
               make({0.5, 1, 0}, {0.5, 1, 0}, 5e-4), 1.0 - 1e-3, false, Vector3d(0.5, 0, 0),
               Vector3d(0.5, 1, 0)});
  k.push_back({"bare_segment_over_midpoint", make({0, 0, 0}, {1, 0, 0}, 0.0),
               make({0.5, 1, 0}, {0.5, 1.5, 0}, 0.0), 1.0, false, Vector3d(0.5, 0, 0),
               Vector3d(0.5, 1, 0)});
  k.push_back({"touching", make({0, 0, 0}, {1, 0, 0}, 0.25), make({0.5, 0.5, -1}, {0.5, 0.5, 1}, 0.25),
               0.0, false, Vector3d(0.5, 0, 0), Vector3d(0.5, 0.5, 0)});
  k.push_back({"overlapping_known_depth", make({0, 0, 0}, {1, 0, 0}, 0.3),
               make({0.5, 0.4, -1}, {0.5, 0.4, 1}, 0.2), -0.1, false, Vector3d(0.5, 0, 0),
               Vector3d(0.5, 0.4, 0)});
  k.push_back({"far_crossing", make(kFar_W + Vector3d(-1, 0, 0), kFar_W + Vector3d(1, 0, 0), 0.1),
               make(kFar_W + Vector3d(0, -1, 0.5), kFar_W + Vector3d(0, 1, 0.5), 0.2), 0.2, true,
               kFar_W, kFar_W + Vector3d(0, 0, 0.5)});
  k.push_back({"far_endpoint_to_interior",
               make(kFar_W, kFar_W + Vector3d(1, 0, 0), 0.1),
               make(kFar_W + Vector3d(1.5, -1, 0.3), kFar_W + Vector3d(1.5, 1, 0.3), 0.1),
               std::sqrt(0.34) - 0.2, true, kFar_W + Vector3d(1, 0, 0),
               kFar_W + Vector3d(1.5, 0, 0.3)});
  return k;
}

std::string name_of(const ::testing::TestParamInfo<std::string>& p) {
  std::string n = p.param;
  for (char& c : n) {
    if (c == '-') c = '_';
  }
  return n;
}

class Conformance : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    registry_ = make_registry();
    backend_ = registry_.create(GetParam());
    reference_ = registry_.create("reference");
  }
  Registry registry_;
  std::unique_ptr<DistanceBackend> backend_;
  std::unique_ptr<DistanceBackend> reference_;
};

// Proves: each known answer (distance, and the closest points where they are unique) is met within
// the backend's tolerance, or the listed deviation occurs exactly as described.
TEST_P(Conformance, KnownAnswers) {
  const std::string& name = GetParam();
  const BackendCapabilities caps = backend_->capabilities();
  const std::vector<KnownAnswer> known = known_answers();
  std::vector<CapsulePair> set;
  for (const KnownAnswer& k : known) set.push_back({k.a, k.b});
  for (const Path path : kPaths) {
  SCOPED_TRACE(path_name(path));
  const std::vector<DistanceResult> results = answers(*backend_, set, path);
  for (std::size_t i = 0; i < known.size(); ++i) {
    const KnownAnswer& k = known[i];
    SCOPED_TRACE(k.name);
    const double tol = k.far ? tolerance(name).far_m : tolerance(name).near_m;
    const DistanceResult& r = results[i];
    const Deviation* dev = deviation(name, k.name);
    if (dev != nullptr) {
      if (!dev->statuses.empty()) {
        // The lean batch has no status, only NaN.
        EXPECT_EQ(r.status, path == Path::lean_batch ? Status::failed : dev->statuses.front())
            << "listed deviation no longer occurs";
        if (path == Path::distance) report(name, k.name, *dev, std::string(to_string(r.status)));
      } else {
        ASSERT_TRUE(r.ok()) << to_string(r.status);
        EXPECT_GT(std::abs(r.distance_m - k.distance_m), tol) << "listed deviation no longer occurs";
        if (path == Path::distance) report(name, k.name, *dev, "distance " + std::to_string(r.distance_m) + " m, true " +
                                       std::to_string(k.distance_m) + " m");
      }
      continue;
    }
    if (!caps.separation_distance && k.distance_m > tol) {
      EXPECT_EQ(r.status, path == Path::lean_batch ? Status::failed : Status::unsupported)
          << "no separation distance: must say unsupported";
      EXPECT_TRUE(std::isnan(r.distance_m));
      continue;
    }
    if (!caps.separation_distance && std::abs(k.distance_m) <= tol && !r.ok()) {
      // An exact touch is a tie for a boolean test: either answer is right.
      EXPECT_EQ(r.status, path == Path::lean_batch ? Status::failed : Status::unsupported);
      continue;
    }
    ASSERT_TRUE(r.ok()) << to_string(r.status);
    EXPECT_NEAR(r.distance_m, k.distance_m, tol);
    EXPECT_NEAR(r.distance_m, r.axis_distance_m - k.a.radius_m - k.b.radius_m, 1e-15 + tol * 1e-3);
    if (!caps.witness_points) continue;
    // Points on their segments and axis_distance apart; equal to the unique answer where there is one.
    EXPECT_LT(distance_to_segment(r.point_a_W, k.a), std::max(tol, 1e-12));
    EXPECT_LT(distance_to_segment(r.point_b_W, k.b), std::max(tol, 1e-12));
    EXPECT_NEAR((r.point_a_W - r.point_b_W).norm(), r.axis_distance_m, std::max(tol, 1e-12));
    if (k.point_a_W) {
      // A distance error tol moves the minimiser by up to ~sqrt(tol * length) on a flat minimum.
      const double point_tol = std::max(1e-9, std::sqrt(tol));
      EXPECT_LT((r.point_a_W - *k.point_a_W).norm(), point_tol);
      EXPECT_LT((r.point_b_W - *k.point_b_W).norm(), point_tol);
    }
  }
  }
}

constexpr std::uint64_t kSetSeed = 20261214;

std::size_t pairs_in(const std::string& set) { return set == "random" ? 2000 : 500; }

// For a deviation that aborts: proves with a death test that the recorded pair (found by
// `capwatch accuracy`, which runs backends in child processes and counts such pairs) still aborts,
// and reports it. The set is not run in this process: any of its pairs might end it.
void check_aborts(DistanceBackend& backend, const std::string& name, const std::string& set,
                  const std::string& scenario, const Deviation& dev) {
  const CapsulePair p =
      pair_set(set, dev.aborting_set_size, dev.aborting_seed).at(dev.aborting_pair);
  EXPECT_DEATH(backend.distance(p.a, p.b), "") << "listed abort no longer occurs";
  report(name, scenario, dev, "pair " + std::to_string(dev.aborting_pair) + " aborts the process");
}

class ConformanceSets : public Conformance {};

// Proves: on every seeded pair set the backend agrees with `reference` within its tolerance on every
// pair it answers, and answers every pair its capabilities say it can; or exactly the listed
// deviation occurs (some answers off, some pairs given the listed statuses, or an abort).
TEST_P(ConformanceSets, AgreeWithReference) {
  const std::string& name = GetParam();
  const BackendCapabilities caps = backend_->capabilities();
  for (const std::string& set : pair_set_names()) {
    SCOPED_TRACE(set);
    const std::string scenario = "set:" + set;
    const Deviation* dev = deviation(name, scenario);
    if (dev != nullptr && dev->aborts) {
      check_aborts(*backend_, name, set, scenario, *dev);
      continue;
    }
    const double tol = set == "far" ? tolerance(name).far_m : tolerance(name).near_m;
    const std::vector<CapsulePair> set_pairs = pair_set(set, pairs_in(set), kSetSeed);
    const std::vector<DistanceResult> refs = answers(*reference_, set_pairs, Path::distance);
    const std::vector<DistanceResult> per_pair = answers(*backend_, set_pairs, Path::distance);
    for (const Path path : kPaths) {
    SCOPED_TRACE(path_name(path));
    const std::vector<DistanceResult> results =
        path == Path::distance ? per_pair : answers(*backend_, set_pairs, path);
    std::size_t pairs = 0, off_count = 0;
    double worst_m = 0.0;
    std::map<Status, std::size_t> statuses;
    for (std::size_t i = 0; i < set_pairs.size(); ++i) {
      ++pairs;
      const DistanceResult& ref = refs[i];
      // The lean batch has no status: a pair it does not answer has the per-pair call's status.
      const DistanceResult& r = path == Path::lean_batch && !results[i].ok() ? per_pair[i]
                                                                             : results[i];
      if (path == Path::lean_batch) {
        EXPECT_EQ(results[i].ok(), per_pair[i].ok()) << "pair " << i << ": the same pairs answered";
      }
      if (!caps.separation_distance && ref.distance_m > -tol && r.status == Status::unsupported) {
        continue;  // by capability: separated (or touching within tolerance) pairs are unsupported
      }
      if (!r.ok()) {
        ++statuses[r.status];
        continue;
      }
      const double err = std::abs(r.distance_m - ref.distance_m);
      worst_m = std::max(worst_m, err);
      if (err > tol) ++off_count;
    }
    char buf[96];
    std::snprintf(buf, sizeof buf, "%zu of %zu beyond %.0e m (worst %.2e m)", off_count, pairs, tol,
                  worst_m);
    std::string observed = buf;
    for (const auto& [st, n] : statuses) {
      observed += ", " + std::string(to_string(st)) + " " + std::to_string(n);
    }
    if (dev == nullptr) {
      EXPECT_EQ(off_count, 0u) << observed;
      EXPECT_TRUE(statuses.empty()) << observed;
      continue;
    }
    if (path == Path::distance) report(name, scenario, *dev, observed);
    if (dev->off) {
      EXPECT_GT(off_count, 0u) << "listed deviation no longer occurs: " << observed;
    } else {
      EXPECT_EQ(off_count, 0u) << observed;
    }
    for (Status st : dev->statuses) {
      EXPECT_GT(statuses[st], 0u) << "listed status no longer occurs: " << to_string(st);
    }
    for (const auto& [st, n] : statuses) {
      EXPECT_NE(std::find(dev->statuses.begin(), dev->statuses.end(), st), dev->statuses.end())
          << "unlisted status " << to_string(st) << " occurs " << n << " times";
    }
    }
  }
}

// Proves: intersects(a, b, inflate) is true for an inflation a margin above the true distance and
// false a margin below it, on every pair set (margin: ten times the backend's tolerance, at least
// 1e-9 m); or the listed deviation occurs.
TEST_P(ConformanceSets, IntersectsAroundTheTrueDistance) {
  const std::string& name = GetParam();
  for (const std::string& set : pair_set_names()) {
    SCOPED_TRACE(set);
    const std::string scenario = "intersects:" + set;
    const Deviation* dev = deviation(name, scenario);
    if (dev != nullptr && dev->aborts) {
      check_aborts(*backend_, name, set, scenario, *dev);
      continue;
    }
    const double tol = set == "far" ? tolerance(name).far_m : tolerance(name).near_m;
    const double margin_m = std::max(10.0 * tol, 1e-9);
    std::size_t wrong = 0, pairs = 0;
    for (const CapsulePair& p : pair_set(set, pairs_in(set), kSetSeed)) {
      const double d = reference_->distance(p.a, p.b).distance_m;
      ++pairs;
      if (!backend_->intersects(p.a, p.b, d + margin_m)) ++wrong;
      if (backend_->intersects(p.a, p.b, d - margin_m)) ++wrong;
    }
    const std::string observed = std::to_string(wrong) + " wrong of " + std::to_string(2 * pairs);
    if (dev == nullptr) {
      EXPECT_EQ(wrong, 0u) << observed;
      continue;
    }
    report(name, scenario, *dev, observed);
    EXPECT_GT(wrong, 0u) << "listed deviation no longer occurs";
  }
}

// The classes of a hostile-input probe, each row one pair. In the domain: coordinates at +-1e6 m,
// tiny (1e-300 m) coordinates and radii, zero-length segments, identical points, concentric spheres,
// identical and collinear segments touching end to end, parallel overlapping segments, radii 0 and
// 1e6 m. Outside it: coordinates of 1e308 m and 1e100 m, a radius of 1e7 m, a coordinate of 2e6 m.
struct ProbeRow {
  std::string name;
  Capsule a, b;
};

Capsule cap(double x0, double y0, double z0, double x1, double y1, double z1, double r) {
  Capsule c;
  c.p0_W = {x0, y0, z0};
  c.p1_W = {x1, y1, z1};
  c.radius_m = r;
  return c;
}

std::vector<ProbeRow> in_domain_probe() {
  const double m = kMaxCoordinate_m;
  return {
      {"cross_at_edge", cap(-m, m, m, m, -m, -m, 0), cap(-m, -m, m, m, m, -m, 0)},
      {"cross_at_offset", cap(m - 2, m - 1, m - 1, m, m - 1, m - 1, 0.1),
       cap(m - 1, m - 2, m - 1, m - 1, m, m - 1, 0.1)},
      {"skew_at_edge", cap(-m, 0, 0, m, 0, 0, 0.5), cap(0, -m, 1, 0, m, 1, 0.5)},
      {"near_parallel_at_edge", cap(-m, 0, 0, m, 0, 0, 0), cap(-m, 1e-3, 1, m, -1e-3, 1, 0)},
      {"near_parallel_at_offset", cap(m - 1, m, m, m, m, m, 0),
       cap(m - 1, m, m - 1, m, m - 1e-9, m - 1, 0)},
      {"tiny_skew", cap(-1e-150, 0, 0, 1e-150, 0, 0, 0), cap(0, -1e-150, 1e-150, 0, 1e-150, 1e-150, 0)},
      {"tiny_cross", cap(-1e-300, 0, 0, 1e-300, 0, 0, 0), cap(0, -1e-300, 0, 0, 1e-300, 0, 0)},
      {"tiny_coordinates_and_radii", cap(1e-300, 0, 0, 2e-300, 0, 0, 1e-300),
       cap(0, 1e-300, 0, 0, 2e-300, 0, 1e-300)},
      {"zero_length_vs_segment", cap(0.5, 1, 0, 0.5, 1, 0, 0.2), cap(0, 0, 0, 1, 0, 0, 0.3)},
      {"identical_points", cap(1, 2, 3, 1, 2, 3, 0), cap(1, 2, 3, 1, 2, 3, 0)},
      {"identical_points_with_radii", cap(1, 2, 3, 1, 2, 3, 0.5), cap(1, 2, 3, 1, 2, 3, 0.25)},
      {"concentric_spheres", cap(0, 0, 0, 0, 0, 0, 1), cap(0, 0, 0, 0, 0, 0, 2)},
      {"concentric_spheres_at_edge", cap(m, m, m, m, m, m, 1), cap(m, m, m, m, m, m, 2)},
      {"identical_segments", cap(0, 0, 0, 1, 0, 0, 0.1), cap(0, 0, 0, 1, 0, 0, 0.1)},
      {"identical_segments_reversed", cap(0, 0, 0, 1, 1, 1, 0.1), cap(1, 1, 1, 0, 0, 0, 0.1)},
      {"collinear_caps_touching", cap(0, 0, 0, 1, 0, 0, 0.5), cap(2, 0, 0, 3, 0, 0, 0.5)},
      {"collinear_shared_end", cap(0, 0, 0, 1, 0, 0, 0.1), cap(1, 0, 0, 2, 0, 0, 0.1)},
      {"collinear_shared_end_z", cap(0, 0, 0, 0, 0, 1, 0.1), cap(0, 0, 1, 0, 0, 2, 0.1)},
      {"parallel_overlapping", cap(0, 0, 0, 2, 0, 0, 0.1), cap(1, 0, 0, 3, 0, 0, 0.1)},
      {"parallel_overlapping_z", cap(0, 0, 0, 0, 0, 2, 0.1), cap(0, 0, 1, 0, 0, 3, 0.1)},
      {"parallel_contained", cap(0, 0, 0, 3, 0, 0, 0.1), cap(1, 0, 0, 2, 0, 0, 0.1)},
      {"parallel_offset", cap(0, 0, 0, 2, 0, 0, 0.1), cap(1, 0.5, 0, 3, 0.5, 0, 0.1)},
      {"radius_zero_cross", cap(-1, 0, 0, 1, 0, 0, 0), cap(0, -1, 0, 0, 1, 0, 0)},
      {"radius_zero_skew", cap(-1, 0, 0, 1, 0, 0, 0), cap(0, -1, 1, 0, 1, 1, 0)},
      {"radius_max_separated", cap(0, 0, -m, 1, 0, -m, m), cap(0, 0, m, 1, 0, m, 0.5 * m)},
      {"radius_max_overlapping", cap(0, 0, 0, 1, 0, 0, m), cap(0, 0, 1, 1, 0, 1, m)},
      {"radius_max_vs_tiny", cap(0, 0, -m, 1, 0, -m, m), cap(0, 0, m, 0, 0, m, 1e-9)},
      {"radius_tiny", cap(0, 0, 0, 1, 0, 0, 1e-300), cap(0, 1, 0, 1, 1, 0, 1e-300)},
      {"long_segment_vs_point", cap(-m, 0, 0, m, 0, 0, 0), cap(0.3, 1e-6, 0, 0.3, 1e-6, 0, 0)},
      {"long_parallel_overlapping_at_edge", cap(-m, m, 0, m, m, 0, 1),
       cap(-m / 2, m, 0, m / 2, m, 0, 1)},
  };
}

// Rows on which a library kills or hangs the process when called in-process (found by running
// `capwatch pair` in a child process per row); they are not fed to it here.
const std::set<std::pair<std::string, std::string>> kNotInProcess{
    {"fcl-gjk", "tiny_cross"},                     // aborts (EPA assertion)
    {"fcl-gjk", "tiny_coordinates_and_radii"},     // aborts
    {"fcl-gjk", "collinear_caps_touching"},        // aborts
    {"libccd", "concentric_spheres_at_edge"},      // does not return
};

// A row's size: the largest side of its endpoints' bounding box, or a radius, at least 1 m.
double probe_scale_m(const Capsule& a, const Capsule& b) {
  const Vector3d lo = a.p0_W.cwiseMin(a.p1_W).cwiseMin(b.p0_W).cwiseMin(b.p1_W);
  const Vector3d hi = a.p0_W.cwiseMax(a.p1_W).cwiseMax(b.p0_W).cwiseMax(b.p1_W);
  return std::max({1.0, (hi - lo).maxCoeff(), a.radius_m, b.radius_m});
}

// Proves: on every in-domain probe row the backend either agrees with `reference` within its (far)
// tolerance scaled by the row's size (plus the rounding of 1e6 m coordinates), or does not answer
// (a non-ok status) -- never a wrong ok.
TEST_P(Conformance, ExtremeInputsInTheDomainAreRightOrNotAnswered) {
  const std::string& name = GetParam();
  ReferenceBackend reference;
  for (const ProbeRow& row : in_domain_probe()) {
    SCOPED_TRACE(row.name);
    ASSERT_TRUE(is_valid(row.a) && is_valid(row.b));
    if (kNotInProcess.count({name, row.name}) != 0) continue;
    const DistanceResult r = backend_->distance(row.a, row.b);
    const DistanceResult ref = reference.distance(row.a, row.b);
    ASSERT_TRUE(ref.ok());
    if (!r.ok()) continue;
    const double tol = tolerance(name).far_m * probe_scale_m(row.a, row.b) + 1e-12 * kMaxCoordinate_m;
    EXPECT_NEAR(r.distance_m, ref.distance_m, tol) << "a wrong answer reported as ok";
  }
}

// Proves: input outside the domain never reaches the backend: distance() is failed with NaN
// numbers, intersects() is contact, on every backend (libccd once crashed and FCL answered
// 1.797e308 with ok on such rows).
TEST_P(Conformance, InputOutsideTheDomainIsFailed) {
  const std::vector<ProbeRow> rows{
      {"cross_at_1e308", cap(-1e308, 0, 0, 1e308, 0, 0, 0), cap(0, -1e308, 0, 0, 1e308, 0, 0)},
      {"cross_at_1e100", cap(-1e100, 0, 0, 1e100, 0, 0, 0), cap(0, -1e100, 0, 0, 1e100, 0, 0)},
      {"skew_at_1e100", cap(-1e100, 1, 0, 1e100, 2, 0, 0), cap(0, -1e100, 1e99, 3, 1e100, 1e99, 0)},
      {"radius_1e7", cap(0, 0, 0, 1, 0, 0, 1e7), cap(0, 0, 3e7, 1, 0, 3e7, 1e7)},
      {"coordinate_2e6", cap(2e6, 0, 0, 2e6, 1, 0, 0.1), cap(0, 0, 0, 1, 0, 0, 0.1)},
  };
  for (const ProbeRow& row : rows) {
    SCOPED_TRACE(row.name);
    EXPECT_FALSE(is_valid(row.a) && is_valid(row.b));
    const DistanceResult r = backend_->distance(row.a, row.b);
    EXPECT_EQ(r.status, Status::failed);
    EXPECT_TRUE(std::isnan(r.distance_m));
    EXPECT_TRUE(backend_->intersects(row.a, row.b, 0.0));
  }
}

// Proves a backend that calls capsules that overlap clear (its distance at or above zero, or
// intersects(a, b, 0) false, where the reference's distance is below -1e-9 m) says so before a
// watchdog runs on it (BackendInfo::watchdog_caveat, noted by the service and Python's
// CellWatchdog), and that a caveat names an effect that occurs: on a recorded pair (two links whose
// ends meet, overlapping by 0.82 mm: libccd's GJK answers "no intersection" and fcl-gjk 5e-13 m;
// a short capsule beside one 9.6e5 m long, overlapping by 0.099 m: bullet-gjk answers +0.635 m)
// and on the random and overlapping sets.
TEST_P(Conformance, ABackendThatCallsAnOverlapClearHasAWatchdogCaveat) {
  const std::string& name = GetParam();
  std::vector<CapsulePair> pairs{
      {make({-0.7310073824657377, -0.6462850557569875, -0.28377656918518057},
            {-0.7045252462965232, -2.329758332289555, 0.7207157823119876}, 0.06797610825035005),
       make({-0.7012350455727131, -2.430617777210884, 0.7113097493602436},
            {-0.6747538461703143, -4.114092018478107, 1.7158005087102977}, 0.03419593156451646)},
      {make({-958244.6802877076, 249681.71871603373, 385731.75718344655},
            {-785195.6582727284, -697055.6830081856, 444481.9045849631}, 0.05),
       make({-897616.7404631379, -82008.91283039725, 406314.9441817573},
            {-897615.7881705832, -82010.15172373847, 406313.99437219795}, 0.05)}};
  for (const char* set : {"random", "overlapping"}) {
    for (const CapsulePair& p : pair_set(set, pairs_in(set), kSetSeed)) pairs.push_back(p);
  }
  std::size_t missed = 0;
  for (const CapsulePair& p : pairs) {
    if (!(reference_->distance(p.a, p.b).distance_m < -1e-9)) continue;
    const DistanceResult r = backend_->distance(p.a, p.b);
    if ((r.ok() && r.distance_m >= 0.0) || !backend_->intersects(p.a, p.b, 0.0)) ++missed;
  }
  const std::string& caveat = registry_.info(name).watchdog_caveat;
  EXPECT_EQ(missed > 0, !caveat.empty()) << missed << " overlaps called clear; caveat: " << caveat;
}

INSTANTIATE_TEST_SUITE_P(AllBackends, Conformance, ::testing::ValuesIn(make_registry().names()),
                         name_of);
INSTANTIATE_TEST_SUITE_P(AllBackends, ConformanceSets, ::testing::ValuesIn(make_registry().names()),
                         name_of);

}  // namespace
}  // namespace capwatch
