#include "capwatch/experiments/cell_evaluator.hpp"

#include <algorithm>
#include <cmath>

#include "capwatch/backends/exact.hpp"

namespace capwatch::service {

CellEvaluator::CellEvaluator(kinematics::Cell cell, std::vector<PairIndex> pairs,
                             const ReplayOptions& options, const Registry& registry)
    : cell_(std::move(cell)),
      pairs_(std::move(pairs)),
      watchdog_(options.watchdog, registry.create(options.backend, options.backend_options),
                std::make_unique<ExactBackend>(), pairs_, cell_.num_components()),
      bound_(options.watchdog.criterion == Criterion::bound),
      bound_from_limits_(options.bound_from_limits),
      capsules_(cell_.make_capsule_buffer()),
      q_prev_rad_(cell_.num_joints(), 0.0),
      qdot_radps_(cell_.num_joints(), 0.0),
      speed_bounds_mps_(cell_.num_components(), 0.0) {
  for (const kinematics::CellRobot& r : cell_.robots()) {
    RobotLimits limits;
    limits.name = r.name;
    for (const kinematics::Joint& j : r.model.chain().joints()) {
      limits.lower_rad.push_back(j.lower);
      limits.upper_rad.push_back(j.upper);
    }
    robots_.push_back(std::move(limits));
  }
  // cell_speed_bounds rejects what the bound criterion cannot cover: find out now, not mid-stream.
  if (bound_) cell_speed_bounds(cell_, capsules_, qdot_radps_, speed_bounds_mps_);
}

void CellEvaluator::reset() {
  watchdog_.reset();
  have_previous_ = false;
}

WatchdogVerdict CellEvaluator::evaluate(std::span<const double> q_rad, double t_s) {
  cell_.capsules_W(q_rad, capsules_);
  if (!have_previous_) {
    watchdog_.prime(capsules_);
    std::copy(q_rad.begin(), q_rad.end(), q_prev_rad_.begin());
    t_prev_s_ = t_s;
    have_previous_ = true;
    WatchdogVerdict v;
    v.reason = StopReason::no_history;
    return v;
  }
  const double dt_s = t_s - t_prev_s_;
  if (bound_) {
    const std::vector<double>& limits = cell_.velocity_limits();
    for (std::size_t j = 0; j < q_rad.size(); ++j) {
      qdot_radps_[j] = bound_from_limits_ ? limits[j] : std::abs(q_rad[j] - q_prev_rad_[j]) / dt_s;
    }
    cell_speed_bounds(cell_, capsules_, qdot_radps_, speed_bounds_mps_);
  }
  const WatchdogVerdict v = watchdog_.step(capsules_, dt_s, speed_bounds_mps_);
  std::copy(q_rad.begin(), q_rad.end(), q_prev_rad_.begin());
  t_prev_s_ = t_s;
  return v;
}

std::string CellEvaluator::pair_name(int pair) const {
  const PairIndex& p = pairs_.at(static_cast<std::size_t>(pair));
  const auto& names = cell_.component_names();
  return names[p.a] + "-" + names[p.b];
}

}  // namespace capwatch::service
