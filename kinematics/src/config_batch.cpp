#include "capwatch/kinematics/config_batch.hpp"

#include "capwatch/core/lean_batch.hpp"

#include <stdexcept>
#include <string>

namespace capwatch::kinematics {

ConfigurationBatch::ConfigurationBatch(const Cell& cell, std::vector<PairIndex> pairs,
                                       std::size_t max_configurations)
    : cell_(&cell),
      pairs_(std::move(pairs)),
      max_configurations_(max_configurations),
      num_components_(cell.num_components()),
      state_(cell.make_state()),
      capsules_(max_configurations * cell.num_components()) {
  if (max_configurations_ == 0) {
    throw std::invalid_argument("ConfigurationBatch: max_configurations must be > 0");
  }
  for (const PairIndex& p : pairs_) {
    if (p.a >= num_components_ || p.b >= num_components_) {
      throw std::invalid_argument("ConfigurationBatch: pair index outside the cell");
    }
  }
  batch_pairs_.reserve(max_configurations_ * pairs_.size());
  for (std::size_t c = 0; c < max_configurations_; ++c) {
    const auto offset = static_cast<std::uint32_t>(c * num_components_);
    for (const PairIndex& p : pairs_) batch_pairs_.push_back({p.a + offset, p.b + offset});
  }
  buffer_.resize(capsules_.size());  // the largest batch: later batches never allocate
}

void ConfigurationBatch::set_configurations(std::span<const double> q) {
  const std::size_t n = cell_->num_joints();
  if (q.empty() || q.size() % n != 0 || q.size() / n > max_configurations_) {
    throw std::invalid_argument("ConfigurationBatch::set_configurations: " +
                                std::to_string(q.size()) + " joint values are not 1 to " +
                                std::to_string(max_configurations_) + " configurations of " +
                                std::to_string(n) + " joints");
  }
  count_ = q.size() / n;
  const std::span<Capsule> all(capsules_);
  for (std::size_t c = 0; c < count_; ++c) {
    cell_->capsules_W(q.subspan(c * n, n), state_, all.subspan(c * num_components_, num_components_));
  }
  buffer_.resize(count_ * num_components_);
  for (std::size_t i = 0; i < count_ * num_components_; ++i) buffer_.set(i, capsules_[i]);
}

void ConfigurationBatch::signed_distances(DistanceBackend& backend, std::span<double> distance_m) {
  const auto pairs = std::span<const PairIndex>(batch_pairs_).first(count_ * pairs_.size());
  if (lean_batch_suffices(backend.capabilities())) {
    backend.signed_distance_batch(buffer_, pairs, distance_m);
    return;
  }
  // The paper solver declines pairs with a skip status (and libccd has no separation distance):
  // the full results' statuses decide, and anything but ok is no answer (NaN).
  check_batch_size(distance_m.size(), pairs.size(), "ConfigurationBatch::signed_distances");
  results_.resize(pairs.size());
  backend.distance_batch(std::span<const Capsule>(capsules_).first(count_ * num_components_),
                         pairs, results_);
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    distance_m[i] = results_[i].ok() ? results_[i].distance_m : DistanceResult::kNaN;
  }
}

}  // namespace capwatch::kinematics
