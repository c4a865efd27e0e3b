#pragma once
// Robust closest points of two segments in double precision.

#include "capwatch/core/backend.hpp"
#include "capwatch/core/registry.hpp"

#include <Eigen/Core>

#include <vector>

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

/// The exact method per pair (distance) and, for the batch entry points, its SIMD kernel (see
/// exact_simd.hpp for the choice of instruction set). The batch answers are the same pairs of
/// points as distance() up to rounding.
class ExactBackend final : public DistanceBackend {
 public:
  /// Applies CAPWATCH_SIMD (exact_simd.hpp): throws InputError if it names no available target.
  ExactBackend();

  std::string_view name() const override { return "exact"; }
  BackendCapabilities capabilities() const override { return {}; }
  std::unique_ptr<DistanceBackend> clone() const override;

 protected:
  DistanceResult do_distance(const Capsule& a, const Capsule& b) override;
  /// Through the SIMD kernel; the capsules are copied into a buffer kept between calls, so a
  /// steady batch size allocates nothing after the first call.
  void do_distance_batch(std::span<const Capsule> capsules, std::span<const PairIndex> pairs,
                         std::span<DistanceResult> out) override;
  void do_signed_distance_batch(const CapsuleBuffer& capsules, std::span<const PairIndex> pairs,
                                std::span<double> distance_m) override;
  /// The SIMD kernel with the result check's fast test in the same loop (false without SIMD).
  bool do_signed_distance_batch_fused(const CapsuleBuffer& capsules,
                                      std::span<const PairIndex> pairs,
                                      std::span<double> distance_m,
                                      const FusedCheck& check) override;
  void do_closest_points_batch(const CapsuleBuffer& capsules, std::span<const PairIndex> pairs,
                               std::span<double> distance_m, std::span<Eigen::Vector3d> point_a_W,
                               std::span<Eigen::Vector3d> point_b_W) override;

 private:
  // Scratch of do_distance_batch.
  CapsuleBuffer buffer_;
  std::vector<double> distance_m_, axis_distance_m_;
  std::vector<Eigen::Vector3d> point_a_W_, point_b_W_;
};

void register_exact(Registry& registry);

}  // namespace capwatch
