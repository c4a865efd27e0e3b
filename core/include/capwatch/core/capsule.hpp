#pragma once
// Capsules and pair indices: the geometry every backend sees.

#include <Eigen/Core>

#include <cstdint>

namespace capwatch {

/// A capsule: the set of points within radius_m of the segment p0_W -> p1_W.
/// Both points are in the world frame W, in metres. A zero-length segment (p0_W == p1_W) is a sphere
/// and is valid. A negative radius or any non-finite coordinate is invalid input (see is_valid).
struct Capsule {
  Eigen::Vector3d p0_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1_W = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
};

/// True when every coordinate and the radius are finite and the radius is not negative.
bool is_valid(const Capsule& c);

/// Segment length in metres.
inline double length_m(const Capsule& c) { return (c.p1_W - c.p0_W).norm(); }

/// The point of c's segment nearest to x_W, with the endpoints returned bit-exactly. The library
/// backends report witness points on the capsule surfaces; a surface witness lies along the outward
/// normal (or in the end cap) from the segment's closest point, so this recovers that point.
Eigen::Vector3d closest_point_on_segment(const Eigen::Vector3d& x_W, const Capsule& c);

/// Indices of two capsules in one array of capsules (a batch query, a watchdog cycle).
struct PairIndex {
  std::uint32_t a = 0;
  std::uint32_t b = 0;
  friend bool operator==(const PairIndex&, const PairIndex&) = default;
};

}  // namespace capwatch
