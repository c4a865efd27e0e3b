#include "capwatch/kinematics/config_batch.hpp"

#include "capwatch/core/lean_batch.hpp"

#include "config_lanes.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace capwatch::kinematics {

namespace lanes = config_lanes;

ConfigurationBatch::ConfigurationBatch(const Cell& cell, std::vector<PairIndex> pairs,
                                       std::size_t max_configurations)
    : cell_(&cell),
      pairs_(std::move(pairs)),
      max_configurations_(max_configurations),
      num_components_(cell.num_components()),
      state_(cell.make_state()),
      q_(max_configurations * cell.num_joints(), 0.0),
      have_capsules_(max_configurations, 0),
      capsules_(max_configurations * cell.num_components()),
      plan_(make_plan(cell)) {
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
  if (plan_) {
    const std::size_t blocks = (max_configurations_ + lanes::kLaneBlock - 1) / lanes::kLaneBlock;
    lane_q_.assign(blocks * cell.num_joints() * lanes::kLaneBlock, 0.0);
    lane_capsules_.assign(blocks * num_components_ * lanes::kLaneFields * lanes::kLaneBlock, 0.0);
  }
}

std::shared_ptr<const lanes::Plan> ConfigurationBatch::make_plan(const Cell& cell) {
  if (!lanes::available()) return nullptr;
  auto plan = std::make_shared<lanes::Plan>();
  plan->num_joints = cell.num_joints();
  plan->num_components = cell.num_components();
  plan->radius_m.assign(cell.num_components(), 0.0);
  plan->check_points = false;
  for (std::size_t r = 0; r < cell.robots_.size(); ++r) {
    const Cell::FastChain& f = cell.fast_[r];
    lanes::Chain c;
    if (!cell.lane_chain(r, c)) return nullptr;  // a general axis: the scalar path only
    const std::vector<double> radii = f.radii();
    std::copy(radii.begin(), radii.end(),
              plan->radius_m.begin() + static_cast<std::ptrdiff_t>(c.first_component));
    // The cell's reach bound of the robot (Cell::reach_m_, which also bounds a prismatic joint's
    // travel); as before, only a chain of revolute joints is spared the per-point check.
    bool revolute = true;
    for (const Cell::FastJoint& j : f.joints) revolute = revolute && !j.prismatic;
    // Half the domain: room for any rounding; a static base outside the domain is checked too.
    if (!revolute || !(cell.reach_m_[r] <= 0.5 * kMaxCoordinate_m) ||
        (f.base && !is_valid(f.base_W))) {
      plan->check_points = true;
    }
    plan->chains.push_back(std::move(c));
  }
  return plan;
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
  std::copy(q.begin(), q.end(), q_.begin());
  std::fill(have_capsules_.begin(), have_capsules_.end(), 0);
  if (!plan_) return;
  // The joints in lanes (config_lanes.hpp); the lanes of the last block past count() repeat the
  // last configuration.
  const std::size_t block = lanes::kLaneBlock;
  const std::size_t padded = (count_ + block - 1) / block * block;
  for (std::size_t c = 0; c < padded; ++c) {
    const double* from = q.data() + std::min(c, count_ - 1) * n;
    double* to = lane_q_.data() + (c / block) * n * block + c % block;
    for (std::size_t j = 0; j < n; ++j) to[j * block] = from[j];
  }
}

std::span<const Capsule> ConfigurationBatch::capsules(std::size_t c) {
  if (c >= count_) throw std::out_of_range("ConfigurationBatch::capsules: no such configuration");
  const std::span<Capsule> out = std::span<Capsule>(capsules_).subspan(c * num_components_,
                                                                       num_components_);
  if (!have_capsules_[c]) {
    const std::size_t n = cell_->num_joints();
    cell_->capsules_W(std::span<const double>(q_).subspan(c * n, n), state_, out);
    have_capsules_[c] = 1;
  }
  return out;
}

Capsule ConfigurationBatch::lane_capsule(std::size_t c, std::size_t i) const {
  if (!ran_in_lanes_ || c >= count_ || i >= num_components_) {
    throw std::logic_error("ConfigurationBatch::lane_capsule: no such capsule in lanes");
  }
  const std::size_t block = lanes::kLaneBlock;
  const double* f =
      lane_capsules_.data() + ((c / block) * num_components_ + i) * lanes::kLaneFields * block +
      c % block;
  auto field = [&](std::size_t k) { return f[k * block]; };
  Capsule out;
  out.p0_W = {field(lanes::kP0x), field(lanes::kP0y), field(lanes::kP0z)};
  out.p1_W = out.p0_W + Eigen::Vector3d(field(lanes::kDx), field(lanes::kDy), field(lanes::kDz));
  out.radius_m = plan_->radius_m[i];
  return out;
}

void ConfigurationBatch::scalar_capsules() {
  buffer_.resize(count_ * num_components_);
  for (std::size_t c = 0; c < count_; ++c) {
    const std::span<const Capsule> caps = capsules(c);
    for (std::size_t i = 0; i < num_components_; ++i) buffer_.set(c * num_components_ + i, caps[i]);
  }
}

bool ConfigurationBatch::run_lanes(std::span<double> distance_m) {
  const std::size_t blocks = (count_ + lanes::kLaneBlock - 1) / lanes::kLaneBlock;
  if (!lanes::forward(*plan_, lane_q_.data(), blocks, lane_capsules_.data())) return false;
  lanes::signed_distances(*plan_, pairs_.data(), pairs_.size(), lane_capsules_.data(), count_,
                          distance_m.data());
  return true;
}

void ConfigurationBatch::signed_distances(DistanceBackend& backend, std::span<double> distance_m) {
  const auto pairs = std::span<const PairIndex>(batch_pairs_).first(count_ * pairs_.size());
  check_batch_size(distance_m.size(), pairs.size(), "ConfigurationBatch::signed_distances");
  // The lanes are the exact method's arithmetic: only `exact` (a final class without options)
  // may be answered by them.
  ran_in_lanes_ = plan_ != nullptr && count_ > 0 && backend.name() == "exact" &&
                  run_lanes(distance_m);
  if (ran_in_lanes_) return;
  scalar_capsules();
  if (lean_batch_suffices(backend.capabilities())) {
    backend.signed_distance_batch(buffer_, pairs, distance_m);
    return;
  }
  // The paper solver declines pairs with a skip status (and libccd has no separation distance):
  // the full results' statuses decide, and anything but ok is no answer (NaN).
  results_.resize(pairs.size());
  backend.distance_batch(std::span<const Capsule>(capsules_).first(count_ * num_components_),
                         pairs, results_);
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    distance_m[i] = results_[i].ok() ? results_[i].distance_m : DistanceResult::kNaN;
  }
}

}  // namespace capwatch::kinematics
