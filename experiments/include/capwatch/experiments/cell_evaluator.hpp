#pragma once
// The watchdog service's cycle on a real cell: joint vector -> forward kinematics -> capsules ->
// the eq. (3)-(5) watchdog on the candidate pairs, with the same settings as `capwatch replay`.

#include <vector>

#include "capwatch/experiments/replay.hpp"
#include "capwatch/experiments/service.hpp"
#include "capwatch/kinematics/cell.hpp"

namespace capwatch::service {

class CellEvaluator : public CycleEvaluator {
 public:
  /// Uses options.backend, backend_options, watchdog and bound_from_limits (the replay fields that
  /// describe the watchdog); the fallback backend is `exact`, as in replay. Throws InputError for
  /// an unknown backend, or for the bound criterion on a cell with prismatic joints.
  CellEvaluator(kinematics::Cell cell, std::vector<PairIndex> pairs, const ReplayOptions& options,
                const Registry& registry);

  const std::vector<RobotLimits>& robots() const override { return robots_; }
  void reset() override;
  /// The first cycle after construction or reset() primes the watchdog and answers STOP
  /// no_history, like the first sample of a replay (eq. 4 needs two samples).
  WatchdogVerdict evaluate(std::span<const double> q_rad, double t_s) override;
  std::string pair_name(int pair) const override;

  const std::vector<PairIndex>& pairs() const { return pairs_; }

 private:
  kinematics::Cell cell_;
  std::vector<PairIndex> pairs_;
  Watchdog watchdog_;
  bool bound_;
  bool bound_from_limits_;
  std::vector<RobotLimits> robots_;
  std::vector<Capsule> capsules_;
  std::vector<double> q_prev_rad_, qdot_radps_, speed_bounds_mps_;
  double t_prev_s_ = 0.0;
  bool have_previous_ = false;
};

}  // namespace capwatch::service
