// FCL capsule conversion: our segment + radius becomes FCL's centred capsule (full length lz along
// local z) at a pose whose z axis runs from p0 to p1. Known answers, plus the round trip back to the
// endpoints for random and degenerate segments.
#include "capwatch/backends/fcl.hpp"
#include "capwatch/core/registry.hpp"
#include "capwatch/core/rng.hpp"

#include <gtest/gtest.h>

namespace capwatch {
namespace {

Capsule make(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r) {
  Capsule c;
  c.p0_W = p0;
  c.p1_W = p1;
  c.radius_m = r;
  return c;
}

// The endpoints FCL's capsule stands for: X_WC * (0, 0, -+lz/2).
Eigen::Vector3d end_W(const FclCapsuleFrame& f, double sign) {
  return f.X_WC * Eigen::Vector3d(0.0, 0.0, sign * 0.5 * f.length_m);
}

// Proves: centre, full length (not half), radius and the rotation taking local z to +x.
TEST(FclConversion, CapsuleAlongXAtAnOffset) {
  const FclCapsuleFrame f = to_fcl_capsule(make({1.0, 2.0, 3.0}, {3.0, 2.0, 3.0}, 0.25));
  EXPECT_TRUE(f.X_WC.translation().isApprox(Eigen::Vector3d(2.0, 2.0, 3.0), 1e-15));
  EXPECT_DOUBLE_EQ(f.length_m, 2.0);
  EXPECT_DOUBLE_EQ(f.radius_m, 0.25);
  EXPECT_TRUE((f.X_WC.linear() * Eigen::Vector3d::UnitZ()).isApprox(Eigen::Vector3d::UnitX(), 1e-15));
  EXPECT_NEAR(f.X_WC.linear().determinant(), 1.0, 1e-15);
  EXPECT_TRUE(end_W(f, -1.0).isApprox(Eigen::Vector3d(1.0, 2.0, 3.0), 1e-15));
  EXPECT_TRUE(end_W(f, +1.0).isApprox(Eigen::Vector3d(3.0, 2.0, 3.0), 1e-15));
}

// Proves: a segment along -z (where "rotate z onto d" is a half turn, the degenerate case of the
// shortest-arc construction, avoided here) still maps p1 to +lz/2.
TEST(FclConversion, SegmentAlongMinusZ) {
  const FclCapsuleFrame f = to_fcl_capsule(make({0.0, 0.0, 1.0}, {0.0, 0.0, -1.0}, 0.1));
  EXPECT_NEAR(f.X_WC.linear().determinant(), 1.0, 1e-15);
  EXPECT_TRUE(end_W(f, +1.0).isApprox(Eigen::Vector3d(0.0, 0.0, -1.0), 1e-15));
  EXPECT_TRUE(end_W(f, -1.0).isApprox(Eigen::Vector3d(0.0, 0.0, 1.0), 1e-15));
}

// Proves: a zero-length segment (a sphere) converts to lz = 0 at the point, with a proper rotation.
TEST(FclConversion, ZeroLengthIsASphereAtThePoint) {
  const FclCapsuleFrame f = to_fcl_capsule(make({4.0, -5.0, 6.0}, {4.0, -5.0, 6.0}, 0.3));
  EXPECT_EQ(f.length_m, 0.0);
  EXPECT_EQ(f.X_WC.translation(), Eigen::Vector3d(4.0, -5.0, 6.0));
  EXPECT_TRUE(f.X_WC.linear().isUnitary(1e-15));
  EXPECT_NEAR(f.X_WC.linear().determinant(), 1.0, 1e-15);
}

// Proves: for random segments (including ones 1e3 m from the origin) the pose reproduces both
// endpoints to rounding.
TEST(FclConversion, RoundTripsRandomSegments) {
  Rng rng(3);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d offset = i % 2 ? Eigen::Vector3d(rng.in_cube(1e3)) : Eigen::Vector3d::Zero();
    const Capsule c = make(offset + rng.in_cube(1.0), offset + rng.in_cube(1.0), 0.1);
    const FclCapsuleFrame f = to_fcl_capsule(c);
    const double tol = 1e-14 * (1.0 + offset.norm());
    EXPECT_LT((end_W(f, -1.0) - c.p0_W).norm(), tol);
    EXPECT_LT((end_W(f, +1.0) - c.p1_W).norm(), tol);
    EXPECT_NEAR(f.X_WC.linear().determinant(), 1.0, 1e-14);
  }
}

}  // namespace
}  // namespace capwatch

namespace capwatch {
namespace {

// Proves: fcl_gjk_declines is true exactly where an endpoint of one axis lies within 1e-2 of the
// summed radii of the other axis (identical, reversed, contained, concentric, sphere on the axis,
// shared end, T junction), false for axes crossing inside both segments, for separated pairs and
// just outside the bound; and the same at 1e4 times the scale.
TEST(FclGjkDeclines, EndpointMeetingAxesOnly) {
  for (const double k : {1.0, 1e4}) {
    SCOPED_TRACE(k);
    const auto cap = [k](double x0, double y0, double z0, double x1, double y1, double z1,
                         double r) { return make(k * Eigen::Vector3d(x0, y0, z0),
                                                 k * Eigen::Vector3d(x1, y1, z1), k * r); };
    const Capsule a = cap(0, 0, 0, 1, 0, 0, 0.1);  // summed radii 0.2 with a partner of 0.1
    EXPECT_TRUE(fcl_gjk_declines(a, a));
    EXPECT_TRUE(fcl_gjk_declines(a, cap(1, 0, 0, 0, 0, 0, 0.1)));
    EXPECT_TRUE(fcl_gjk_declines(a, cap(0.2, 0, 0, 0.8, 0, 0, 0.3)));
    EXPECT_TRUE(fcl_gjk_declines(cap(0, 0, 0, 0, 0, 0, 1), cap(0, 0, 0, 0, 0, 0, 2)));
    EXPECT_TRUE(fcl_gjk_declines(a, cap(0.5, 0, 0, 0.5, 0, 0, 0.1)));
    EXPECT_TRUE(fcl_gjk_declines(a, cap(0, 0, 0, 1, 1, 0, 0.1)));         // shared end, 45 deg
    EXPECT_TRUE(fcl_gjk_declines(a, cap(0.5, 0, 1.9e-3, 0.5, 1, 0, 0.1)));  // T, within 2e-3
    EXPECT_TRUE(fcl_gjk_declines(make({0, 0, 0}, {0, 0, 0}, 0), make({0, 0, 0}, {0, 0, 0}, 0)));
    EXPECT_FALSE(fcl_gjk_declines(a, cap(0.5, -0.5, 0, 0.5, 0.5, 0, 0.1)));  // crossing
    EXPECT_FALSE(fcl_gjk_declines(a, cap(0.5, 0, 2.1e-3, 0.5, 1, 2.1e-3, 0.1)));  // just outside
    EXPECT_FALSE(fcl_gjk_declines(a, cap(0, 0, 1, 1, 0, 1, 0.1)));           // parallel, apart
    EXPECT_FALSE(fcl_gjk_declines(a, cap(2, 0, 0, 3, 0, 0, 0.5)));           // collinear, apart
  }
}

// Proves: fcl_gjk_declines is true for bare segments, radii summing to less than 1e-4 m, where
// FCL's GJK returned an endpoint distance (1.118 m for a point 1 m over the midpoint of a bare 1 m
// segment) with status ok, and false from 1e-4 m on; and fcl-gjk answers such a pair failed
// (contact to the watchdog), never the over-estimate.
TEST(FclGjkDeclines, BareSegmentsAreDeclined) {
  const Capsule a = make({0, 0, 0}, {1, 0, 0}, 0.0);
  const Capsule point = make({0.5, 1, 0}, {0.5, 1, 0}, 0.0);
  EXPECT_TRUE(fcl_gjk_declines(a, point));
  EXPECT_TRUE(fcl_gjk_declines(make({0, 0, 0}, {1, 0, 0}, 4e-5),
                               make({0.5, 1, 0}, {0.5, 1.5, 0}, 5e-5)));
  EXPECT_FALSE(fcl_gjk_declines(make({0, 0, 0}, {1, 0, 0}, 5e-5),
                                make({0.5, 1, 0}, {0.5, 1, 0}, 5e-5)));
  EXPECT_FALSE(fcl_gjk_declines(a, make({0.5, 1, 0}, {0.5, 1, 0}, 0.05)));
  Registry registry;
  register_fcl(registry);
  const auto gjk = registry.create("fcl-gjk");
  EXPECT_EQ(gjk->distance(a, point).status, Status::failed);
  // From 1e-4 m on it is answered, and right (the same pose, no tie broken).
  const DistanceResult thick =
      gjk->distance(make({0, 0, 0}, {1, 0, 0}, 5e-5), make({0.5, 1, 0}, {0.5, 1, 0}, 5e-5));
  ASSERT_EQ(thick.status, Status::ok);
  EXPECT_NEAR(thick.distance_m, 1.0 - 1e-4, 5e-3);
}

}  // namespace
}  // namespace capwatch
