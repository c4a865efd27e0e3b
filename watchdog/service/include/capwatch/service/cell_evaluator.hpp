#pragma once
// The watchdog service's cycle on a real cell: the service's CycleEvaluator interface on the one
// cell watchdog runtime (CellWatchdog), with the same settings as `capwatch replay`.

#include "capwatch/service/protocol.hpp"
#include "capwatch/watchdog/cell_watchdog.hpp"

#include <memory>
#include <vector>

namespace capwatch::service {

class CellEvaluator : public CycleEvaluator {
 public:
  /// Throws InputError for an unknown backend, or for the bound criterion on a cell with prismatic
  /// joints.
  CellEvaluator(std::shared_ptr<const kinematics::Cell> cell, std::vector<PairIndex> pairs,
                const CellWatchdogOptions& options, const Registry& registry);

  const std::vector<RobotLimits>& robots() const override { return robots_; }
  void reset() override { watchdog_.reset(); }
  void invalidate() override { watchdog_.invalidate(); }
  /// The first cycle after construction or reset() primes the watchdog and answers STOP
  /// no_history, like the first sample of a replay (eq. 4 needs two samples).
  WatchdogVerdict evaluate(std::span<const double> q_rad, double t_s) override;
  std::string pair_name(int pair) const override { return watchdog_.pair_name(pair); }

  const std::vector<PairIndex>& pairs() const { return watchdog_.pairs(); }

 private:
  std::shared_ptr<const kinematics::Cell> cell_;
  CellWatchdog watchdog_;
  std::vector<RobotLimits> robots_;
};

}  // namespace capwatch::service
