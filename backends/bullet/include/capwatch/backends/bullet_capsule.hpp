#pragma once
// Our capsule as Bullet's btCapsuleShapeZ. Needs Bullet's headers compiled with
// BT_USE_DOUBLE_PRECISION (the target capwatch_bullet_float64 carries both).

#include "capwatch/core/capsule.hpp"

#include <btBulletCollisionCommon.h>

namespace capwatch {

static_assert(sizeof(btScalar) == sizeof(double), "capwatch uses Bullet in double precision only");

/// btCapsuleShapeZ(radius, height): the segment runs along the local z axis from -height/2 to
/// +height/2, so `height` is the FULL segment length (not the total length including the caps), and
/// Bullet's collision margin is the radius.
struct BulletCapsule {
  btTransform X_WC = btTransform::getIdentity();  ///< pose of the capsule frame C in W
  btScalar height_m = 0.0;                        ///< full segment length (btCapsuleShape's height)
  btScalar radius_m = 0.0;
};

/// C's origin at the segment midpoint and C's +z along p0_W -> p1_W, so p1_W = X_WC * (0, 0, +h/2).
/// A zero-length segment (a sphere) gets the identity rotation: any rotation describes it; so does
/// the choice of C's x and y axes, which is any right-handed completion of the z axis.
BulletCapsule to_bullet_capsule(const Capsule& c);

}  // namespace capwatch
