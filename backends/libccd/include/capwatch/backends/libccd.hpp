#pragma once
// The `libccd` backend: libccd 2.1's GJK intersection test and GJK+EPA penetration depth on capsules
// described by our own support function. libccd has no separation distance, so distance() answers
// Status::unsupported for separated capsules; intersects() is its real query.

#include "capwatch/core/capsule.hpp"
#include "capwatch/core/registry.hpp"

#include <Eigen/Core>

namespace capwatch {

/// A capsule as our libccd support function sees it: the points within radius_m of the segment
/// centre_W - half_axis_W -> centre_W + half_axis_W. half_axis_W is HALF the segment (p1_W - centre_W).
struct LibccdCapsule {
  Eigen::Vector3d centre_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_axis_W = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
};

/// Our capsule's segment with radius radius_m (which intersects() sets to the inflated radius).
/// Zero length needs no special case: half_axis_W is zero and the support is the sphere's.
LibccdCapsule to_libccd_capsule(const Capsule& c, double radius_m);

/// The support point of the capsule in direction dir_W (need not be unit length): the point of the
/// capsule farthest along dir_W. For dir_W = 0 it is an endpoint of the segment.
Eigen::Vector3d support_W(const LibccdCapsule& c, const Eigen::Vector3d& dir_W);

/// Registers `libccd`.
void register_libccd(Registry& registry);

}  // namespace capwatch
