#include "capwatch/service/cell_evaluator.hpp"

namespace capwatch::service {

CellEvaluator::CellEvaluator(std::shared_ptr<const kinematics::Cell> cell,
                             std::vector<PairIndex> pairs, const CellWatchdogOptions& options,
                             const Registry& registry)
    : cell_(std::move(cell)), watchdog_(*cell_, std::move(pairs), options, registry) {
  for (const kinematics::CellRobot& r : cell_->robots()) {
    RobotLimits limits;
    limits.name = r.name;
    for (const kinematics::Joint& j : r.model.chain().joints()) {
      limits.lower_rad.push_back(j.lower);
      limits.upper_rad.push_back(j.upper);
    }
    robots_.push_back(std::move(limits));
  }
}

WatchdogVerdict CellEvaluator::evaluate(std::span<const double> q_rad, double t_s) {
  return watchdog_.step(t_s, q_rad).verdict;
}

}  // namespace capwatch::service
