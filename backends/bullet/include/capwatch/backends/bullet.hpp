#pragma once
// Bullet backends (double precision only): `bullet` (btCollisionWorld::contactPairTest, which reaches
// Bullet's closed-form capsule-capsule case) and `bullet-gjk` (btGjkPairDetector with
// btVoronoiSimplexSolver and btGjkEpaPenetrationDepthSolver). Bullet types stay out of this header;
// the conversion to Bullet's shape is in bullet_capsule.hpp.

#include "capwatch/core/registry.hpp"

namespace capwatch {

/// Registers `bullet` and `bullet-gjk`.
void register_bullet(Registry& registry);

}  // namespace capwatch
