#pragma once
// The watchdog service's cycle on a real cell: the service's CycleEvaluator interface on the one
// cell watchdog runtime (CellWatchdog), with the same settings as `capwatch replay`.

#include "capwatch/service/protocol.hpp"
#include "capwatch/watchdog/cell_watchdog.hpp"

#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>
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
  bool left_running() const override { return left_running_; }

  struct Shared;  // the state the service's thread and the worker share (cell_evaluator.cpp)

 private:
  std::optional<WatchdogVerdict> submit(std::span<const double> q_rad, double t_s,
                                        std::optional<Clock::duration> limit);
  std::shared_ptr<CycleEvaluator> inner_;
  std::vector<RobotLimits> robots_;
  std::shared_ptr<Shared> shared_;
  std::thread worker_;
  bool left_running_ = false;  // the last submit() without a verdict left its evaluation running
};

/// Runs another evaluator's evaluate() on the calling thread (the service's: no hand-off to a
/// worker and back) and applies the limit afterwards: a verdict that took longer than the limit
/// given to evaluate_within() is discarded (nullopt: the service answers STOP latched stale and
/// discards the input that queued meanwhile, DecisionSink::discard_queued_input) and the inner
/// evaluator invalidated, so that the next cycle does not measure speeds across the gap. What it
/// cannot do is answer while evaluate() still runs: the thread that would answer is the one inside
/// the call (docs/service.md, "Where the evaluation runs"). An exception from evaluate() is a STOP
/// (invalid_input), as on the worker.
class InlineEvaluator : public CycleEvaluator {
 public:
  explicit InlineEvaluator(std::shared_ptr<CycleEvaluator> inner);

  const std::vector<RobotLimits>& robots() const override { return inner_->robots(); }
  void reset() override { inner_->reset(); }
  void invalidate() override { inner_->invalidate(); }
  WatchdogVerdict evaluate(std::span<const double> q_rad, double t_s) override;
  std::optional<WatchdogVerdict> evaluate_within(std::span<const double> q_rad, double t_s,
                                                 Clock::duration limit) override;
  std::string pair_name(int pair) const override { return inner_->pair_name(pair); }

 private:
  std::shared_ptr<CycleEvaluator> inner_;
};

/// Where `capwatch watchdog` evaluates a cycle (--evaluation).
enum class EvaluationThread : std::uint8_t {
  worker,  ///< WorkerEvaluator: a thread of its own; the deadline holds while a call hangs
  inline_  ///< InlineEvaluator: the service's thread, no hand-off; the deadline applied after
};
std::string_view to_string(EvaluationThread e);
std::optional<EvaluationThread> evaluation_thread_from_string(std::string_view s);

/// The evaluator `capwatch watchdog` serves: a CellEvaluator on its own WorkerEvaluator thread or,
/// with EvaluationThread::inline_, behind an InlineEvaluator. Throws like CellEvaluator.
std::shared_ptr<CycleEvaluator> make_service_evaluator(
    std::shared_ptr<const kinematics::Cell> cell, std::vector<PairIndex> pairs,
    const CellWatchdogOptions& options, const Registry& registry,
    EvaluationThread where = EvaluationThread::worker);

}  // namespace capwatch::service
