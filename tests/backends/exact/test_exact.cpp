// exact backend: within 1e-12 m of the quad-precision reference on 1e5 seeded random pairs and on
// every adversarial set (near-parallel to 1e-12 rad, zero and near-zero lengths, crossing, touching,
// 1e3 m from the origin), plus hand-checked configurations.
#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/pair_sets.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace capwatch {
namespace {

constexpr double kTolerance_m = 1e-12;

Capsule seg(Eigen::Vector3d p0, Eigen::Vector3d p1, double r = 0.0) {
  Capsule c;
  c.p0_W = p0;
  c.p1_W = p1;
  c.radius_m = r;
  return c;
}

double worst_error(const std::vector<CapsulePair>& pairs) {
  ExactBackend exact;
  ReferenceBackend reference;
  double worst = 0.0;
  for (const auto& p : pairs) {
    const DistanceResult e = exact.distance(p.a, p.b);
    const DistanceResult r = reference.distance(p.a, p.b);
    EXPECT_EQ(e.status, Status::ok);
    worst = std::max(worst, std::abs(e.axis_distance_m - r.axis_distance_m));
  }
  return worst;
}

TEST(ExactBackend, MatchesReferenceOnRandomPairs) {
  const double worst = worst_error(random_pairs(100000, 1));
  std::printf("random: worst |exact - reference| = %.3g m\n", worst);
  EXPECT_LE(worst, kTolerance_m);
}

class ExactAdversarial : public ::testing::TestWithParam<std::string> {};

TEST_P(ExactAdversarial, MatchesReference) {
  const double worst = worst_error(pair_set(GetParam(), 20000, 2));
  std::printf("%s: worst |exact - reference| = %.3g m\n", GetParam().c_str(), worst);
  EXPECT_LE(worst, kTolerance_m);
}

INSTANTIATE_TEST_SUITE_P(Sets, ExactAdversarial,
                         ::testing::Values("near_parallel", "crossing", "touching", "zero_length",
                                           "far", "overlapping"));

TEST(ExactBackend, ParallelAntiParallelAndCollinear) {
  ExactBackend exact;
  // Parallel with an offset of 1, overlapping in x.
  EXPECT_DOUBLE_EQ(exact.distance(seg({0, 0, 0}, {2, 0, 0}), seg({1, 1, 0}, {3, 1, 0})).axis_distance_m,
                   1.0);
  // Anti-parallel, same geometry.
  EXPECT_DOUBLE_EQ(exact.distance(seg({0, 0, 0}, {2, 0, 0}), seg({3, 1, 0}, {1, 1, 0})).axis_distance_m,
                   1.0);
  // Collinear with a gap of 0.5.
  EXPECT_DOUBLE_EQ(exact.distance(seg({0, 0, 0}, {1, 0, 0}), seg({1.5, 0, 0}, {3, 0, 0})).axis_distance_m,
                   0.5);
  // Collinear overlapping.
  EXPECT_EQ(exact.distance(seg({0, 0, 0}, {2, 0, 0}), seg({1, 0, 0}, {3, 0, 0})).axis_distance_m, 0.0);
}

TEST(ExactBackend, CrossingTouchingAndPoints) {
  ExactBackend exact;
  const DistanceResult cross = exact.distance(seg({-1, 0, 0}, {1, 0, 0}), seg({0, -1, 0}, {0, 1, 0}));
  EXPECT_EQ(cross.axis_distance_m, 0.0);
  EXPECT_LT(cross.point_a_W.norm(), 1e-16);
  // Skew, closest points interior: distance 2 along z.
  const DistanceResult skew =
      exact.distance(seg({-1, 0, 0}, {1, 0, 0}, 0.5), seg({0, -1, 2}, {0, 1, 2}, 1.5));
  EXPECT_DOUBLE_EQ(skew.axis_distance_m, 2.0);
  EXPECT_DOUBLE_EQ(skew.distance_m, 0.0);  // touching
  // Zero-length against a segment: the point's distance to the segment (foot beyond an endpoint).
  EXPECT_DOUBLE_EQ(exact.distance(seg({3, 4, 0}, {3, 4, 0}), seg({0, 0, 0}, {0, 1, 0})).axis_distance_m,
                   std::hypot(3.0, 3.0));
  // Zero-length against zero-length: the point distance.
  EXPECT_DOUBLE_EQ(exact.distance(seg({1, 2, 3}, {1, 2, 3}), seg({4, 6, 3}, {4, 6, 3})).axis_distance_m,
                   5.0);
}

TEST(ExactBackend, EndpointsAreReportedBitExactly) {
  ExactBackend exact;
  const Capsule a = seg({1000.1, 2000.2, -3000.3}, {1001.7, 2000.9, -3000.0});
  const Capsule b = seg({1003.0, 2003.0, -2999.0}, {1004.0, 2005.0, -2998.0});
  const DistanceResult r = exact.distance(a, b);
  EXPECT_EQ(r.point_a_W, a.p1_W);
  EXPECT_EQ(r.point_b_W, b.p0_W);
}

}  // namespace
}  // namespace capwatch
