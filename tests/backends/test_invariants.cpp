// Invariants every registered backend must satisfy, instantiated once per backend in the registry:
// symmetry (swap a and b), reversal of a segment, rigid motions, the sign convention
// distance == axis_distance - ra - rb, and closest points that lie on their segments and are
// axis_distance apart. A backend that cannot meet an invariant is listed in kDeviations with the
// reason; the test then checks that the deviation really occurs, so the list cannot go stale.
#include "capwatch/backends/all.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/pair_sets.hpp"
#include "capwatch/core/rng.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

namespace capwatch {
namespace {

// Absolute tolerance (m) on a distance for each backend, on pairs within the unit cube.
double tolerance_for(const std::string& name) {
  // The GJK-based backends stop at their libraries' termination tolerances (see
  // test_conformance.cpp's kTolerance, measured with `capwatch accuracy`).
  static const std::map<std::string, double> t{
      {"paper", 1e-12},   {"exact", 1e-12},      {"reference", 1e-15}, {"fcl", 1e-12},
      {"bullet", 1e-12},  {"fcl-gjk", 5e-3},     {"bullet-gjk", 1e-6}, {"libccd", 5e-3}};
  const auto it = t.find(name);
  return it == t.end() ? 1e-6 : it->second;
}

// Known, measured deviations: (backend, invariant) -> reason.
const std::map<std::pair<std::string, std::string>, std::string> kDeviations{
    {{"paper", "points_on_segments"},
     "case B reports the foot of the perpendicular on the other's infinite line, which may lie "
     "off the segment (DESIGN §1)"},
};

bool deviates(const std::string& backend, const std::string& invariant) {
  return kDeviations.count({backend, invariant}) > 0;
}

double distance_to_segment(const Eigen::Vector3d& x, const Capsule& c) {
  const Eigen::Vector3d d = c.p1_W - c.p0_W;
  const double dd = d.squaredNorm();
  const double t = dd == 0.0 ? 0.0 : std::clamp((x - c.p0_W).dot(d) / dd, 0.0, 1.0);
  return (c.p0_W + t * d - x).norm();
}

class Invariants : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override { backend_ = make_registry().create(GetParam(), {}); }
  std::unique_ptr<DistanceBackend> backend_;
  std::vector<CapsulePair> pairs_ = random_pairs(2000, 11);
};

TEST_P(Invariants, SymmetricInTheTwoCapsules) {
  const double tol = tolerance_for(GetParam());
  for (const auto& p : pairs_) {
    const DistanceResult ab = backend_->distance(p.a, p.b);
    const DistanceResult ba = backend_->distance(p.b, p.a);
    ASSERT_EQ(ab.status, ba.status);
    if (!ab.ok()) continue;
    EXPECT_NEAR(ab.distance_m, ba.distance_m, tol);
    if (!backend_->capabilities().witness_points) continue;  // libccd: no points to compare
    EXPECT_LT((ab.point_a_W - ba.point_b_W).norm(), 1e3 * tol + 1e-9);
  }
}

TEST_P(Invariants, ReversingASegmentChangesNothing) {
  const double tol = tolerance_for(GetParam());
  for (const auto& p : pairs_) {
    Capsule rev = p.a;
    std::swap(rev.p0_W, rev.p1_W);
    const DistanceResult r0 = backend_->distance(p.a, p.b);
    const DistanceResult r1 = backend_->distance(rev, p.b);
    ASSERT_EQ(r0.status, r1.status);
    if (r0.ok()) {
      EXPECT_NEAR(r0.distance_m, r1.distance_m, tol);
    }
  }
}

TEST_P(Invariants, RigidMotionChangesNothing) {
  const double tol = 10 * tolerance_for(GetParam());
  Rng rng(5);
  for (const auto& p : pairs_) {
    const Eigen::Isometry3d X = Eigen::Translation3d(rng.in_cube(3.0)) *
                                Eigen::AngleAxisd(rng.uniform(0.0, M_PI), rng.unit_vector());
    CapsulePair q = p;
    for (Capsule* c : {&q.a, &q.b}) {
      c->p0_W = X * c->p0_W;
      c->p1_W = X * c->p1_W;
    }
    const DistanceResult r0 = backend_->distance(p.a, p.b);
    const DistanceResult r1 = backend_->distance(q.a, q.b);
    // kappa_inf is not rotation invariant (infinity norm), so the paper backend's status may flip
    // near its limit; distances are compared where both answered.
    if (r0.ok() && r1.ok()) {
      EXPECT_NEAR(r0.distance_m, r1.distance_m, tol);
    }
  }
}

TEST_P(Invariants, SignConventionAndWitnessPoints) {
  const double tol = tolerance_for(GetParam());
  const bool on_segments_deviates = deviates(GetParam(), "points_on_segments");
  int off_segment = 0;
  for (const auto& p : pairs_) {
    const DistanceResult r = backend_->distance(p.a, p.b);
    if (!r.ok()) {
      EXPECT_TRUE(std::isnan(r.distance_m)) << "a non-ok status must not carry a number";
      continue;
    }
    EXPECT_NEAR(r.distance_m, r.axis_distance_m - p.a.radius_m - p.b.radius_m, 1e-15);
    if (!backend_->capabilities().witness_points) continue;
    EXPECT_NEAR((r.point_a_W - r.point_b_W).norm(), r.axis_distance_m, tol);
    const double off =
        std::max(distance_to_segment(r.point_a_W, p.a), distance_to_segment(r.point_b_W, p.b));
    if (off > 1e-9) ++off_segment;
    if (!on_segments_deviates) {
      EXPECT_LT(off, 1e-9);
    }
  }
  if (on_segments_deviates) {
    std::printf("%s: %d of %zu witness pairs off their segments (expected deviation: %s)\n",
                GetParam().c_str(), off_segment, pairs_.size(),
                kDeviations.at({GetParam(), "points_on_segments"}).c_str());
    EXPECT_GT(off_segment, 0) << "listed deviation no longer occurs: remove it from kDeviations";
  }
}

TEST_P(Invariants, CloneIsIndependentAndEqual) {
  auto other = backend_->clone();
  EXPECT_EQ(other->name(), backend_->name());
  for (std::size_t i = 0; i < 50; ++i) {
    const DistanceResult r0 = backend_->distance(pairs_[i].a, pairs_[i].b);
    const DistanceResult r1 = other->distance(pairs_[i].a, pairs_[i].b);
    EXPECT_EQ(r0.status, r1.status);
    if (r0.ok()) {
      EXPECT_EQ(r0.distance_m, r1.distance_m);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllBackends, Invariants, ::testing::ValuesIn(make_registry().names()),
                         [](const auto& p) {
                           std::string n = p.param;
                           for (char& c : n) if (c == '-') c = '_';
                           return n;
                         });

}  // namespace
}  // namespace capwatch
