// reference backend: the oracle itself against constructed known answers, so that the accuracy
// figures measured against it rest on something.
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/pair_sets.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace capwatch {
namespace {

TEST(ReferenceBackend, TouchingPairsHaveZeroSurfaceDistance) {
  // touching_pairs builds the radii to sum to the constructed segment distance.
  ReferenceBackend ref;
  for (const auto& p : touching_pairs(5000, 3)) {
    EXPECT_NEAR(ref.distance(p.a, p.b).distance_m, 0.0, 1e-15);
  }
}

TEST(ReferenceBackend, CrossingPairsHaveZeroAxisDistance) {
  ReferenceBackend ref;
  for (const auto& p : crossing_pairs(5000, 4)) {
    // The crossing point is rounded to double when the endpoints are, hence a few ulps of 1 m.
    EXPECT_LT(ref.distance(p.a, p.b).axis_distance_m, 1e-15);
  }
}

TEST(ReferenceBackend, HandCheckedConfigurations) {
  ReferenceBackend ref;
  auto d = [&](Eigen::Vector3d a0, Eigen::Vector3d a1, Eigen::Vector3d b0, Eigen::Vector3d b1) {
    Capsule a, b;
    a.p0_W = a0, a.p1_W = a1, b.p0_W = b0, b.p1_W = b1;
    return ref.distance(a, b).axis_distance_m;
  };
  EXPECT_EQ(d({0, 0, 0}, {1, 0, 0}, {0.5, -1, 2}, {0.5, 1, 2}), 2.0);        // skew, interior
  EXPECT_EQ(d({0, 0, 0}, {1, 0, 0}, {3, 4, 0}, {3, 4, 0}), std::hypot(2.0, 4.0));  // point beyond
  EXPECT_EQ(d({0, 0, 0}, {2, 0, 0}, {1, 3, 0}, {5, 3, 0}), 3.0);             // parallel overlap
  EXPECT_EQ(d({0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}), 1.0);             // collinear gap
  EXPECT_EQ(d({1, 1, 1}, {1, 1, 1}, {1, 1, 1}, {1, 1, 1}), 0.0);             // coincident points
}

TEST(ReferenceBackend, NearParallelStationaryPointIsPolished) {
  // Two unit segments crossing at their midpoints at 1e-11 rad: the true axis distance is the
  // rounding of the inputs only. The unpolished normal-equation solution misses by ~1e-12 m.
  ReferenceBackend ref;
  Capsule a, b;
  a.p0_W = {-0.5, 0, 0};
  a.p1_W = {0.5, 0, 0};
  b.p0_W = {-0.5, 0, -0.5e-11};
  b.p1_W = {0.5, 0, 0.5e-11};
  EXPECT_LT(ref.distance(a, b).axis_distance_m, 1e-20);
}

}  // namespace
}  // namespace capwatch
