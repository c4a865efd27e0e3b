#include "capwatch/core/backend.hpp"

#include <stdexcept>

namespace capwatch {

bool DistanceBackend::intersects(const Capsule& a, const Capsule& b, double inflate_m) {
  const DistanceResult r = distance(a, b);
  if (!r.ok()) return true;  // unknown is treated as contact
  return r.distance_m <= inflate_m;
}

void DistanceBackend::distance_batch(std::span<const Capsule> capsules,
                                     std::span<const PairIndex> pairs,
                                     std::span<DistanceResult> out) {
  if (out.size() != pairs.size()) {
    throw std::invalid_argument("distance_batch: out.size() != pairs.size()");
  }
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    out[i] = distance(capsules[pairs[i].a], capsules[pairs[i].b]);
  }
}

void DistanceBackend::signed_distance_batch(const CapsuleBuffer& capsules,
                                            std::span<const PairIndex> pairs,
                                            std::span<double> distance_m) {
  check_batch_size(distance_m.size(), pairs.size(), "signed_distance_batch");
  check_pair_indices(capsules, pairs, "signed_distance_batch");
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    // distance_m is NaN whenever status != ok (DistanceResult's contract).
    distance_m[i] = distance(capsules.capsule(pairs[i].a), capsules.capsule(pairs[i].b)).distance_m;
  }
}

void DistanceBackend::closest_points_batch(const CapsuleBuffer& capsules,
                                           std::span<const PairIndex> pairs,
                                           std::span<double> distance_m,
                                           std::span<Eigen::Vector3d> point_a_W,
                                           std::span<Eigen::Vector3d> point_b_W) {
  check_batch_size(distance_m.size(), pairs.size(), "closest_points_batch");
  check_batch_size(point_a_W.size(), pairs.size(), "closest_points_batch");
  check_batch_size(point_b_W.size(), pairs.size(), "closest_points_batch");
  check_pair_indices(capsules, pairs, "closest_points_batch");
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const DistanceResult r = distance(capsules.capsule(pairs[i].a), capsules.capsule(pairs[i].b));
    distance_m[i] = r.distance_m;
    point_a_W[i] = r.point_a_W;
    point_b_W[i] = r.point_b_W;
  }
}

}  // namespace capwatch
