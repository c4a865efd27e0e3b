#pragma once
// Configuration batches: the forward kinematics of several cell configurations at once, and every
// candidate pair's signed distance in each of them.
//
// The offline work (ground truth, candidate sampling, replay's screening) asks "how far apart are
// the pairs" for many configurations. With the `exact` backend in a SIMD build a batch runs in
// lanes: the FK of 8 configurations side by side, one configuration per SIMD lane (Cell's fast
// path with a vectorised sine and cosine), and each pair's exact signed distance across the lanes
// (kinematics/src/config_lanes-inl.h). The lane answers agree with Cell::capsules_W and the scalar
// `exact` to 1e-12 m (tested), not bit for bit: they serve screening and sampling, and whoever
// decides a contact asks capsules(c), which are capsules_W's bit for bit (docs/kinematics.md). With
// any other backend (or without SIMD) the capsules of every configuration go into one
// CapsuleBuffer and all pairs of all of them into one lean batch query.
#include "capwatch/core/backend.hpp"
#include "capwatch/core/capsule_buffer.hpp"
#include "capwatch/kinematics/cell.hpp"

#include <memory>
#include <span>
#include <vector>

namespace capwatch::kinematics {

namespace config_lanes {
struct Plan;
}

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

  /// Stores count = q.size() / num_joints() configurations (configuration-major: configuration
  /// c's joints at q[c * num_joints() ...]), 1 <= count <= max_configurations(). No checks of the
  /// joint values (validate them first); throws std::invalid_argument for a size that is not a
  /// whole number of configurations or too many of them. The FK runs when it is asked for.
  void set_configurations(std::span<const double> q);
  /// Configurations stored by the last set_configurations.
  std::size_t count() const { return count_; }
  /// The capsules of configuration c < count() (num_components()), Cell::capsules_W's bit for
  /// bit: computed by it at the first request after set_configurations.
  std::span<const Capsule> capsules(std::size_t c);
  /// Capsule i of configuration c, as capsules_W gives it.
  const Capsule& capsule(std::size_t c, std::size_t i) { return capsules(c)[i]; }

  /// Signed distance of every pair in every stored configuration: distance_m[c * pairs().size()
  /// + k] for pair k in configuration c (NaN where the backend has no answer, which a caller must
  /// treat as unknown, never as clear). distance_m.size() must be count() * pairs().size().
  ///  - `exact` in a SIMD build: the lanes (FK and distances, to 1e-12 m of capsules_W and the
  ///    scalar exact), unless a joint angle or a capsule point of the batch is outside their
  ///    domain (then the lean batch below, which answers such pairs as it documents);
  ///  - any other backend: the lean batch over capsules_W's capsules; a backend for which the lean
  ///    batch does not suffice (lean_batch_suffices: the paper solver's skip statuses) is asked
  ///    through distance_batch, and any status but ok is no answer.
  void signed_distances(DistanceBackend& backend, std::span<double> distance_m);
  /// Whether the last signed_distances ran in lanes.
  bool ran_in_lanes() const { return ran_in_lanes_; }
  /// Capsule i of configuration c as the lanes of the last signed_distances computed it (p1 as
  /// their p0 + d), to compare the lane FK with capsules_W. Throws std::logic_error unless the
  /// last signed_distances ran in lanes.
  Capsule lane_capsule(std::size_t c, std::size_t i) const;

 private:
  static std::shared_ptr<const config_lanes::Plan> make_plan(const Cell& cell);
  bool run_lanes(std::span<double> distance_m);
  void scalar_capsules();

  const Cell* cell_;
  std::vector<PairIndex> pairs_;
  std::size_t max_configurations_;
  std::size_t num_components_;
  std::size_t count_ = 0;
  CellState state_;
  std::vector<double> q_;                    // the stored configurations, configuration-major
  std::vector<unsigned char> have_capsules_; // capsules_W done for configuration c
  std::vector<Capsule> capsules_;            // max_configurations * num_components
  CapsuleBuffer buffer_;                     // the stored configurations' capsules
  std::vector<PairIndex> batch_pairs_;       // pairs_ repeated per configuration
  std::vector<DistanceResult> results_;      // the paper solver's full results
  // The lane path (config_lanes.hpp): the cell's plan, and the joints and capsules in lanes.
  std::shared_ptr<const config_lanes::Plan> plan_;  // null: no lane path for this cell or build
  bool ran_in_lanes_ = false;
  std::vector<double> lane_q_, lane_capsules_;
};

}  // namespace capwatch::kinematics
