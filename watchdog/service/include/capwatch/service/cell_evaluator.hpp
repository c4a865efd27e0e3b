#pragma once
// The watchdog service's cycle on a real cell: the service's CycleEvaluator interface on the one
// cell watchdog runtime (CellWatchdog), with the same settings as `capwatch replay`.

#include "capwatch/service/protocol.hpp"
#include "capwatch/watchdog/cell_watchdog.hpp"

#include <memory>
#include <thread>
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

/// Runs another evaluator's evaluate() on a worker thread of its own, so that the service's thread
/// (the one that reads the sockets and runs the staleness timer) never waits for a backend longer
/// than the limit it gives evaluate_within(). An evaluation still running after its limit is left
/// to finish on the worker; until it has, every evaluate_within() answers nullopt at once, and its
/// verdict, when it comes, is discarded. reset() and invalidate() are applied on the worker before
/// its next evaluation, never during one. The destructor joins an idle worker and detaches a stuck
/// one (which owns the inner evaluator through its shared_ptr, so nothing it uses is freed).
class WorkerEvaluator : public CycleEvaluator {
 public:
  explicit WorkerEvaluator(std::shared_ptr<CycleEvaluator> inner);
  ~WorkerEvaluator() override;
  WorkerEvaluator(const WorkerEvaluator&) = delete;
  WorkerEvaluator& operator=(const WorkerEvaluator&) = delete;

  const std::vector<RobotLimits>& robots() const override { return robots_; }
  void reset() override;
  void invalidate() override;
  /// Waits for the verdict however long it takes.
  WatchdogVerdict evaluate(std::span<const double> q_rad, double t_s) override;
  std::optional<WatchdogVerdict> evaluate_within(std::span<const double> q_rad, double t_s,
                                                 Clock::duration limit) override;
  /// The inner evaluator's names (immutable data, safe beside a running evaluation).
  std::string pair_name(int pair) const override { return inner_->pair_name(pair); }

  struct Shared;  // the state the service's thread and the worker share (cell_evaluator.cpp)

 private:
  std::optional<WatchdogVerdict> submit(std::span<const double> q_rad, double t_s,
                                        std::optional<Clock::duration> limit);
  std::shared_ptr<CycleEvaluator> inner_;
  std::vector<RobotLimits> robots_;
  std::shared_ptr<Shared> shared_;
  std::thread worker_;
};

/// The evaluator `capwatch watchdog` serves: a CellEvaluator on its own WorkerEvaluator thread.
/// Throws like CellEvaluator.
std::shared_ptr<CycleEvaluator> make_service_evaluator(
    std::shared_ptr<const kinematics::Cell> cell, std::vector<PairIndex> pairs,
    const CellWatchdogOptions& options, const Registry& registry);

}  // namespace capwatch::service
