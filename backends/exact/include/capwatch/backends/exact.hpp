#pragma once
// Robust closest points of two segments in double precision.

#include "capwatch/core/backend.hpp"
#include "capwatch/core/registry.hpp"

#include <Eigen/Core>

namespace capwatch {

/// Closest points between segment a (a0 -> a1) and segment b (b0 -> b1), both in the same frame.
struct SegmentClosestPoints {
  Eigen::Vector3d point_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d point_b = Eigen::Vector3d::Zero();
  double s = 0.0;  ///< parameter of point_a on a, in [0, 1]
  double t = 0.0;  ///< parameter of point_b on b, in [0, 1]
  double distance = 0.0;
};

/// The robust segment-segment solver behind the `exact` backend. Correct for parallel,
/// anti-parallel, collinear, crossing, touching and zero-length segments; see exact.cpp for the
/// method and why it has no absolute tolerance.
SegmentClosestPoints segment_closest_points(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                            const Eigen::Vector3d& b0, const Eigen::Vector3d& b1);

class ExactBackend final : public DistanceBackend {
 public:
  std::string_view name() const override { return "exact"; }
  BackendCapabilities capabilities() const override { return {}; }
  std::unique_ptr<DistanceBackend> clone() const override;

 protected:
  DistanceResult do_distance(const Capsule& a, const Capsule& b) override;
};

void register_exact(Registry& registry);

}  // namespace capwatch
