// exact backend: within 1e-12 m of the quad-precision reference on 1e5 seeded random pairs and on
// every adversarial set (near-parallel to 1e-12 rad, zero and near-zero lengths, crossing, touching,
// 1e3 m from the origin), plus hand-checked configurations.
#include "capwatch/testing/capsules.hpp"
#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/pair_sets.hpp"
#include "capwatch/core/rng.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>

namespace capwatch {
namespace {

constexpr double kTolerance_m = 1e-12;

using testing::seg;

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


// The domain's edges: configurations of size 1e-6 m to 2e6 m placed so that coordinates reach
// +-kMaxCoordinate_m, radii from 0 and 1e-300 m to kMaxRadius_m, generic, near-parallel (1e-6 to
// 1e-12 rad) and crossing segments. The error bound is 1e-12 relative to the pair's scale,
// max(1 m, largest endpoint distance, r_a + r_b): double inputs near 1e6 m are 1.2e-10 m apart, so
// no absolute bound below that scale is meaningful.
struct EdgePair {
  Capsule a, b;
  bool crossing = false;  // the segments were built through one common point
};

std::vector<EdgePair> domain_edge_pairs(std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  const double m = kMaxCoordinate_m;
  const double sizes[] = {1e-6, 1.0, 1e3, 1e5, 1e6};
  const double radii[] = {0.0, 1e-300, 1e-9, 0.1, 1e3, kMaxRadius_m};
  std::vector<EdgePair> out;
  for (std::size_t i = 0; i < n; ++i) {
    const double size = sizes[rng.below(5)];
    // A centre at the edge of the cube (each coordinate at +-(m - size)), or the origin for the
    // largest configurations, so that every endpoint stays inside.
    Eigen::Vector3d centre;
    for (int k = 0; k < 3; ++k) centre[k] = (rng.below(2) ? 1.0 : -1.0) * (m - size);
    auto clamp = [&](Eigen::Vector3d p) { return p.cwiseMax(-m).cwiseMin(m).eval(); };
    EdgePair e;
    const int kind = static_cast<int>(rng.below(3));
    const Eigen::Vector3d u = rng.unit_vector();
    if (kind == 0) {  // generic
      e.a.p0_W = clamp(centre + rng.in_cube(size));
      e.a.p1_W = clamp(centre + rng.in_cube(size));
      e.b.p0_W = clamp(centre + rng.in_cube(size));
      e.b.p1_W = clamp(centre + rng.in_cube(size));
    } else if (kind == 1) {  // near parallel: b is a turned by 1e-6 .. 1e-12 rad and offset
      const double angle = std::pow(10.0, -rng.uniform(6.0, 12.0));
      Eigen::Vector3d w = u.unitOrthogonal();
      const Eigen::Vector3d v = (u + angle * w).normalized();
      const Eigen::Vector3d offset = rng.in_cube(0.1 * size);
      e.a.p0_W = clamp(centre - 0.5 * size * u);
      e.a.p1_W = clamp(centre + 0.5 * size * u);
      e.b.p0_W = clamp(centre + offset - 0.4 * size * v);
      e.b.p1_W = clamp(centre + offset + 0.6 * size * v);
    } else {  // crossing at one point X, both segments through it
      const Eigen::Vector3d x = centre + rng.in_cube(0.1 * size);
      const Eigen::Vector3d v = rng.unit_vector();
      e.a.p0_W = clamp(x - rng.uniform(0.1, 0.5) * size * u);
      e.a.p1_W = clamp(x + rng.uniform(0.1, 0.5) * size * u);
      e.b.p0_W = clamp(x - rng.uniform(0.1, 0.5) * size * v);
      e.b.p1_W = clamp(x + rng.uniform(0.1, 0.5) * size * v);
      e.crossing = true;
    }
    e.a.radius_m = radii[rng.below(6)];
    e.b.radius_m = radii[rng.below(6)];
    out.push_back(e);
  }
  return out;
}

double pair_scale_m(const Capsule& a, const Capsule& b) {
  double extent = 0.0;
  for (const Eigen::Vector3d& p : {a.p0_W, a.p1_W, b.p0_W, b.p1_W}) {
    for (const Eigen::Vector3d& q : {a.p0_W, a.p1_W, b.p0_W, b.p1_W}) {
      extent = std::max(extent, (p - q).norm());
    }
  }
  return std::max({1.0, extent, a.radius_m + b.radius_m});
}

TEST(ExactBackend, WithinOneInATrillionOfReferenceAtTheDomainEdges) {
  // exact keeps 1e-12 relative accuracy (and its ok status) up to the domain's edges, and reports
  // crossing capsules with a radius as overlapping.
  ExactBackend exact;
  ReferenceBackend reference;
  double worst = 0.0;
  std::size_t crossing_with_radius = 0;
  for (const EdgePair& p : domain_edge_pairs(20000, 7)) {
    ASSERT_TRUE(is_valid(p.a) && is_valid(p.b));
    const DistanceResult e = exact.distance(p.a, p.b);
    const DistanceResult r = reference.distance(p.a, p.b);
    ASSERT_EQ(e.status, Status::ok);
    ASSERT_EQ(r.status, Status::ok);
    const double rel = std::abs(e.distance_m - r.distance_m) / pair_scale_m(p.a, p.b);
    worst = std::max(worst, rel);
    EXPECT_LE(rel, kTolerance_m) << p.a.p0_W.transpose() << " / " << p.b.p0_W.transpose();
    if (p.crossing && p.a.radius_m + p.b.radius_m >= 1e-9) {
      ++crossing_with_radius;
      EXPECT_TRUE(exact.intersects(p.a, p.b, 0.0));
      EXPECT_LT(e.distance_m, 0.0);
    }
  }
  std::printf("domain edges: worst |exact - reference| / scale = %.3g\n", worst);
  EXPECT_GT(crossing_with_radius, 1000u);
}

TEST(ExactBackend, OutsideTheDomainIsFailedNotOk) {
  // The probe's rows: crossing segments at 1e308 m (exact once gave +inf, ok) and at 1e100 m (17 %
  // off, ok), and a radius above the limit, are invalid input and answered failed / contact.
  ExactBackend exact;
  const Capsule a308 = seg({-1e308, 0, 0}, {1e308, 0, 0});
  const Capsule b308 = seg({0, -1e308, 0}, {0, 1e308, 0});
  const Capsule a100 = seg({-1e100, 0, 0}, {1e100, 0, 0});
  const Capsule b100 = seg({0, -1e100, 0}, {0, 1e100, 0});
  for (const auto& [a, b] : {std::pair{a308, b308}, std::pair{a100, b100},
                             std::pair{seg({0, 0, 0}, {1, 0, 0}, 1e7), seg({0, 0, 0}, {1, 0, 0})}}) {
    const DistanceResult r = exact.distance(a, b);
    EXPECT_EQ(r.status, Status::failed);
    EXPECT_TRUE(std::isnan(r.distance_m));
    EXPECT_TRUE(exact.intersects(a, b, 0.0));
  }
}

}  // namespace
}  // namespace capwatch
