// libccd capsule conversion and support function: the centre and HALF axis of the segment, and
// support points that are the farthest points of the capsule in a direction (checked against the
// definition by brute force over sampled directions).
#include "capwatch/backends/libccd.hpp"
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

// Proves: centre at the midpoint, half axis = half the segment, the radius as given.
TEST(LibccdConversion, CapsuleAlongXAtAnOffset) {
  const LibccdCapsule c = to_libccd_capsule(make({1.0, 2.0, 3.0}, {3.0, 2.0, 3.0}, 0.25), 0.4);
  EXPECT_EQ(c.centre_W, Eigen::Vector3d(2.0, 2.0, 3.0));
  EXPECT_EQ(c.half_axis_W, Eigen::Vector3d(1.0, 0.0, 0.0));
  EXPECT_EQ(c.radius_m, 0.4);
}

// Proves: known support points: the cap of the endpoint facing the direction, for any direction
// length, and the segment endpoint itself for a zero direction.
TEST(LibccdConversion, SupportPointsOfACapsuleAlongX) {
  const LibccdCapsule c = to_libccd_capsule(make({1.0, 2.0, 3.0}, {3.0, 2.0, 3.0}, 0.25), 0.25);
  EXPECT_TRUE(support_W(c, {5.0, 0.0, 0.0}).isApprox(Eigen::Vector3d(3.25, 2.0, 3.0), 1e-15));
  EXPECT_TRUE(support_W(c, {-1.0, 0.0, 0.0}).isApprox(Eigen::Vector3d(0.75, 2.0, 3.0), 1e-15));
  EXPECT_TRUE(support_W(c, {0.1, 0.1, 0.0})
                  .isApprox(Eigen::Vector3d(3.0 + 0.25 / std::sqrt(2.0), 2.0 + 0.25 / std::sqrt(2.0), 3.0),
                            1e-15));
  EXPECT_EQ(support_W(c, Eigen::Vector3d::Zero()), Eigen::Vector3d(3.0, 2.0, 3.0));
}

// Proves: a zero-length segment is a sphere: support = point + r * unit direction.
TEST(LibccdConversion, ZeroLengthIsASphere) {
  const LibccdCapsule c = to_libccd_capsule(make({4.0, -5.0, 6.0}, {4.0, -5.0, 6.0}, 0.3), 0.3);
  EXPECT_EQ(c.half_axis_W, Eigen::Vector3d::Zero());
  EXPECT_TRUE(support_W(c, {0.0, 0.0, -2.0}).isApprox(Eigen::Vector3d(4.0, -5.0, 5.7), 1e-15));
}

// Proves: the support point maximises dir . x over the capsule: no sampled point of the capsule
// (segment point plus radius in a sampled direction) goes farther.
TEST(LibccdConversion, SupportIsTheFarthestPoint) {
  Rng rng(6);
  for (int i = 0; i < 200; ++i) {
    const Capsule cap = make(rng.in_cube(1.0), rng.in_cube(1.0), rng.uniform(0.0, 0.3));
    const LibccdCapsule c = to_libccd_capsule(cap, cap.radius_m);
    const Eigen::Vector3d dir = rng.unit_vector() * rng.uniform(0.1, 10.0);
    const double best = dir.dot(support_W(c, dir));
    for (int k = 0; k < 200; ++k) {
      const Eigen::Vector3d x =
          cap.p0_W + rng.uniform() * (cap.p1_W - cap.p0_W) + cap.radius_m * rng.unit_vector();
      EXPECT_LE(dir.dot(x), best + 1e-12);
    }
  }
}

}  // namespace
}  // namespace capwatch
