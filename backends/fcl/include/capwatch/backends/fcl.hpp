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

/// Whether `fcl-gjk` declines the pair (Status::failed without calling FCL): an endpoint of one
/// segment lies within 1e-2 of the summed radii of the other segment (identical, coincident,
/// coaxial or concentric capsules, a sphere on the other's axis, segments sharing an end, a T
/// junction).
/// There FCL's EPA, which has no iteration limit, does unbounded work. Such a pair overlaps by at
/// least 0.99 of the summed radii (or touches, both radii zero): failed is contact to the watchdog.
/// Also a pair whose radii sum to less than 1e-4 m (bare segments): there FCL's GJK can stop at a
/// tie of a segment's support function and over-estimate with status ok (fcl.cpp).
bool fcl_gjk_declines(const Capsule& a, const Capsule& b);

/// Registers `fcl` and `fcl-gjk`.
void register_fcl(Registry& registry);

}  // namespace capwatch
