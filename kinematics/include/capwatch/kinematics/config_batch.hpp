#pragma once
// Configuration batches: the forward kinematics of several cell configurations at once, and every
// candidate pair's signed distance in each of them through one lean batch query.
//
// The offline work (ground truth, candidate sampling, replay's screening) asks "how far apart are
// the pairs" for many configurations. One batch puts the capsules of up to max_configurations()
// configurations into one CapsuleBuffer (configuration c's component i at c * num_components() + i)
// and answers all pairs of all of them with one DistanceBackend::signed_distance_batch call, so a
// vectorised backend fills its SIMD registers across configurations and no per-pair virtual call
// or DistanceResult is made.

#include "capwatch/core/backend.hpp"
#include "capwatch/core/capsule_buffer.hpp"
#include "capwatch/kinematics/cell.hpp"

#include <span>
#include <vector>

namespace capwatch::kinematics {

/// Configurations per batch by default: as many doubles as one AVX-512 register holds.
inline constexpr std::size_t kConfigurationsPerBatch = 8;

/// One batch of configurations of a cell and its candidate pairs. Allocates only at construction;
/// not thread safe (one per thread). The cell must outlive it.
class ConfigurationBatch {
 public:
  /// Throws std::invalid_argument for a pair index outside the cell or max_configurations == 0.
  ConfigurationBatch(const Cell& cell, std::vector<PairIndex> pairs,
                     std::size_t max_configurations = kConfigurationsPerBatch);

  std::size_t max_configurations() const { return max_configurations_; }
  std::span<const PairIndex> pairs() const { return pairs_; }

  /// FK of count = q.size() / num_joints() configurations (configuration-major: configuration c's
  /// joints at q[c * num_joints() ...]), 1 <= count <= max_configurations(), into capsules().
  /// No checks of the joint values (validate them first); throws std::invalid_argument for a size
  /// that is not a whole number of configurations or too many of them.
  void set_configurations(std::span<const double> q);
  /// Configurations stored by the last set_configurations.
  std::size_t count() const { return count_; }
  /// Their capsules (count() * num_components()).
  const CapsuleBuffer& capsules() const { return buffer_; }
  /// Capsule i of configuration c, as capsules_W gives it.
  const Capsule& capsule(std::size_t c, std::size_t i) const {
    return capsules_[c * num_components_ + i];
  }

  /// Signed distance of every pair in every stored configuration through backend's lean batch:
  /// distance_m[c * pairs().size() + k] for pair k in configuration c (NaN where the backend has
  /// no answer, which a caller must treat as unknown, never as clear). distance_m.size() must be
  /// count() * pairs().size(). A backend for which the lean batch does not suffice
  /// (lean_batch_suffices: the paper solver's skip statuses) is asked through distance_batch, and
  /// any status but ok is no answer.
  void signed_distances(DistanceBackend& backend, std::span<double> distance_m);

 private:
  const Cell* cell_;
  std::vector<PairIndex> pairs_;
  std::size_t max_configurations_;
  std::size_t num_components_;
  std::size_t count_ = 0;
  CellState state_;
  std::vector<Capsule> capsules_;            // max_configurations * num_components
  CapsuleBuffer buffer_;                     // the stored configurations' capsules
  std::vector<PairIndex> batch_pairs_;       // pairs_ repeated per configuration
  std::vector<DistanceResult> results_;      // the paper solver's full results
};

}  // namespace capwatch::kinematics
