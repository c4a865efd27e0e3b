// Bullet capsule conversion: our segment + radius becomes a btCapsuleShapeZ (height = FULL segment
// length along local z, margin = radius) at a pose whose z axis runs from p0 to p1. Checked against
// Bullet's own shape: its support points in +-z are our endpoints.
#include "capwatch/backends/bullet_capsule.hpp"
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

Eigen::Vector3d eig(const btVector3& v) { return {v.x(), v.y(), v.z()}; }

// The segment endpoint Bullet's shape reaches farthest along the world direction dir_W.
Eigen::Vector3d bullet_end_W(const BulletCapsule& bc, const Eigen::Vector3d& dir_W) {
  const btCapsuleShapeZ shape(bc.radius_m, bc.height_m);
  const btVector3 dir_C = bc.X_WC.getBasis().transpose() * btVector3(dir_W.x(), dir_W.y(), dir_W.z());
  return eig(bc.X_WC(shape.localGetSupportingVertexWithoutMargin(dir_C)));
}

// Proves: centre, full height (not half), radius, the rotation taking local z to +x, and that
// Bullet's shape built from it has its segment ends at p0 and p1 and its margin equal to the radius.
TEST(BulletConversion, CapsuleAlongXAtAnOffset) {
  const Capsule c = make({1.0, 2.0, 3.0}, {3.0, 2.0, 3.0}, 0.25);
  const BulletCapsule bc = to_bullet_capsule(c);
  EXPECT_TRUE(eig(bc.X_WC.getOrigin()).isApprox(Eigen::Vector3d(2.0, 2.0, 3.0), 1e-15));
  EXPECT_DOUBLE_EQ(bc.height_m, 2.0);
  EXPECT_DOUBLE_EQ(bc.radius_m, 0.25);
  EXPECT_TRUE(eig(bc.X_WC.getBasis().getColumn(2)).isApprox(Eigen::Vector3d::UnitX(), 1e-15));
  const btCapsuleShapeZ shape(bc.radius_m, bc.height_m);
  EXPECT_DOUBLE_EQ(shape.getHalfHeight(), 1.0);
  EXPECT_DOUBLE_EQ(shape.getMargin(), 0.25);
  EXPECT_TRUE(bullet_end_W(bc, Eigen::Vector3d::UnitX()).isApprox(c.p1_W, 1e-15));
  EXPECT_TRUE(bullet_end_W(bc, -Eigen::Vector3d::UnitX()).isApprox(c.p0_W, 1e-15));
}

// Proves: a segment along -z (the half-turn case of the shortest-arc rotation) keeps p1 at +h/2.
TEST(BulletConversion, SegmentAlongMinusZ) {
  const Capsule c = make({0.0, 0.0, 1.0}, {0.0, 0.0, -1.0}, 0.1);
  const BulletCapsule bc = to_bullet_capsule(c);
  EXPECT_NEAR(bc.X_WC.getBasis().determinant(), 1.0, 1e-15);
  EXPECT_TRUE(eig(bc.X_WC.getBasis().getColumn(2)).isApprox(-Eigen::Vector3d::UnitZ(), 1e-15));
  EXPECT_TRUE(bullet_end_W(bc, -Eigen::Vector3d::UnitZ()).isApprox(c.p1_W, 1e-15));
}

// Proves: a zero-length segment converts to height 0 at the point with the identity rotation.
TEST(BulletConversion, ZeroLengthIsASphereAtThePoint) {
  const BulletCapsule bc = to_bullet_capsule(make({4.0, -5.0, 6.0}, {4.0, -5.0, 6.0}, 0.3));
  EXPECT_EQ(bc.height_m, 0.0);
  EXPECT_EQ(eig(bc.X_WC.getOrigin()), Eigen::Vector3d(4.0, -5.0, 6.0));
  EXPECT_NEAR(bc.X_WC.getBasis().determinant(), 1.0, 1e-15);
}

// Proves: for random segments (some 1e3 m from the origin) Bullet's shape ends at p0 and p1.
TEST(BulletConversion, RoundTripsRandomSegments) {
  Rng rng(4);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d offset = i % 2 ? Eigen::Vector3d(rng.in_cube(1e3)) : Eigen::Vector3d::Zero();
    const Capsule c = make(offset + rng.in_cube(1.0), offset + rng.in_cube(1.0), 0.1);
    const BulletCapsule bc = to_bullet_capsule(c);
    const Eigen::Vector3d d = c.p1_W - c.p0_W;
    const double tol = 1e-14 * (1.0 + offset.norm());
    EXPECT_LT((bullet_end_W(bc, d) - c.p1_W).norm(), tol);
    EXPECT_LT((bullet_end_W(bc, -d) - c.p0_W).norm(), tol);
  }
}

}  // namespace
}  // namespace capwatch
