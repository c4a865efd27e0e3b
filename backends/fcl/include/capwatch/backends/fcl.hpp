#pragma once
// FCL backends: `fcl` (fcl::distance with the default request, which reaches FCL's closed-form
// capsule-capsule solver) and `fcl-gjk` (signed distance through FCL's libccd GJK/EPA solver).

#include "capwatch/core/capsule.hpp"
#include "capwatch/core/registry.hpp"

#include <Eigen/Geometry>

namespace capwatch {

/// Our capsule in FCL's terms. FCL's Capsule(radius, lz) is centred on its frame C with its segment
/// along C's z axis from -lz/2 to +lz/2: lz is the FULL segment length. fcl::Transform3d is
/// Eigen::Isometry3d, so X_WC is passed to FCL as it is.
struct FclCapsuleFrame {
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();  ///< pose of the capsule frame C in W
  double length_m = 0.0;                                   ///< full segment length (FCL's lz)
  double radius_m = 0.0;
};

/// C's origin at the segment midpoint and C's +z along p0_W -> p1_W, so p1_W = X_WC * (0, 0, +lz/2).
/// A zero-length segment (a sphere) gets the identity rotation: any rotation describes it; so does
/// the choice of C's x and y axes, which is any right-handed completion of the z axis.
FclCapsuleFrame to_fcl_capsule(const Capsule& c);

/// Registers `fcl` and `fcl-gjk`.
void register_fcl(Registry& registry);

}  // namespace capwatch
