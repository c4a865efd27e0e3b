#include "capwatch/service/cell_evaluator.hpp"

#include "capwatch/core/enum_names.hpp"

#include <array>
#include <condition_variable>
#include <mutex>
#include <utility>

namespace capwatch::service {

CellEvaluator::CellEvaluator(std::shared_ptr<const kinematics::Cell> cell,
                             std::vector<PairIndex> pairs, const CellWatchdogOptions& options,
                             const Registry& registry)
    : cell_(std::move(cell)), watchdog_(*cell_, std::move(pairs), options, registry) {
  for (const kinematics::CellRobot& r : cell_->robots()) {
    RobotLimits limits;
    limits.name = r.name;
    for (const kinematics::Joint& j : r.model.chain().joints()) {
      const auto [lo, hi] = kinematics::joint_value_range(j);  // the watchdog's own check
      limits.lower_rad.push_back(lo);
      limits.upper_rad.push_back(hi);
    }
    robots_.push_back(std::move(limits));
  }
}

WatchdogVerdict CellEvaluator::evaluate(std::span<const double> q_rad, double t_s) {
  return watchdog_.step(t_s, q_rad).verdict;
}

struct WorkerEvaluator::Shared {
  std::mutex m;
  std::condition_variable cv;
  std::vector<double> q_rad;
  double t_s = 0.0;
  bool job = false;   // a submitted evaluation not yet taken by the worker
  bool busy = false;  // the worker is inside evaluate()
  bool quit = false;
  bool pending_reset = false, pending_invalidate = false;
  std::uint64_t submitted = 0, finished = 0;
  WatchdogVerdict result;
};

namespace {

void run_worker(const std::shared_ptr<CycleEvaluator>& inner,
                const std::shared_ptr<WorkerEvaluator::Shared>& s);

}  // namespace

WorkerEvaluator::WorkerEvaluator(std::shared_ptr<CycleEvaluator> inner)
    : inner_(std::move(inner)), robots_(inner_->robots()), shared_(std::make_shared<Shared>()) {
  // The thread holds its own references: a detached worker outlives this object safely.
  worker_ = std::thread([inner = inner_, s = shared_] { run_worker(inner, s); });
}

WorkerEvaluator::~WorkerEvaluator() {
  bool stuck = false;
  {
    std::lock_guard lock(shared_->m);
    shared_->quit = true;
    stuck = shared_->busy || shared_->job;
  }
  shared_->cv.notify_all();
  if (stuck) {
    worker_.detach();
  } else {
    worker_.join();
  }
}

void WorkerEvaluator::reset() {
  std::lock_guard lock(shared_->m);
  shared_->pending_reset = true;
}

void WorkerEvaluator::invalidate() {
  std::lock_guard lock(shared_->m);
  shared_->pending_invalidate = true;
}

WatchdogVerdict WorkerEvaluator::evaluate(std::span<const double> q_rad, double t_s) {
  std::optional<WatchdogVerdict> v = submit(q_rad, t_s, std::nullopt);
  return v ? *v : WatchdogVerdict{};
}

std::optional<WatchdogVerdict> WorkerEvaluator::evaluate_within(std::span<const double> q_rad,
                                                                double t_s,
                                                                Clock::duration limit) {
  return submit(q_rad, t_s, limit);
}

std::optional<WatchdogVerdict> WorkerEvaluator::submit(std::span<const double> q_rad, double t_s,
                                                       std::optional<Clock::duration> limit) {
  Shared& s = *shared_;
  std::unique_lock lock(s.m);
  left_running_ = false;
  if (limit && (s.busy || s.job)) {  // the previous evaluation still runs
    left_running_ = true;
    return std::nullopt;
  }
  s.cv.wait(lock, [&] { return !s.busy && !s.job; });
  s.q_rad.assign(q_rad.begin(), q_rad.end());
  s.t_s = t_s;
  s.job = true;
  const std::uint64_t id = ++s.submitted;
  s.cv.notify_all();
  const auto done = [&] { return s.finished == id; };
  if (!limit) {
    s.cv.wait(lock, done);
  } else if (!s.cv.wait_for(lock, *limit, done)) {
    // Its verdict will be discarded; the next cycle must not measure speeds across the gap.
    s.pending_invalidate = true;
    left_running_ = true;
    return std::nullopt;
  }
  return s.result;
}

namespace {

void run_worker(const std::shared_ptr<CycleEvaluator>& inner,
                const std::shared_ptr<WorkerEvaluator::Shared>& shared) {
  WorkerEvaluator::Shared& s = *shared;
  std::vector<double> q_rad;
  std::unique_lock lock(s.m);
  while (true) {
    s.cv.wait(lock, [&] { return s.job || s.quit; });
    if (!s.job) return;  // quit
    s.job = false;
    s.busy = true;
    q_rad.swap(s.q_rad);
    const double t_s = s.t_s;
    const bool reset = std::exchange(s.pending_reset, false);
    const bool invalidate = std::exchange(s.pending_invalidate, false);
    const std::uint64_t id = s.submitted;
    lock.unlock();
    if (reset) inner->reset();
    if (invalidate) inner->invalidate();
    WatchdogVerdict verdict;  // STOP invalid_input unless evaluate() answers
    try {
      verdict = inner->evaluate(q_rad, t_s);
    } catch (...) {
      verdict = WatchdogVerdict{};
    }
    lock.lock();
    s.busy = false;
    s.result = verdict;
    s.finished = id;
    s.cv.notify_all();
    if (s.quit) return;
  }
}

}  // namespace

InlineEvaluator::InlineEvaluator(std::shared_ptr<CycleEvaluator> inner) : inner_(std::move(inner)) {}

WatchdogVerdict InlineEvaluator::evaluate(std::span<const double> q_rad, double t_s) {
  try {
    return inner_->evaluate(q_rad, t_s);
  } catch (...) {
    return WatchdogVerdict{};  // STOP invalid_input
  }
}

std::optional<WatchdogVerdict> InlineEvaluator::evaluate_within(std::span<const double> q_rad,
                                                                double t_s,
                                                                Clock::duration limit) {
  const Clock::time_point start = Clock::now();
  const WatchdogVerdict verdict = evaluate(q_rad, t_s);
  if (Clock::now() - start > limit) {
    inner_->invalidate();  // the verdict is discarded: no speeds across the gap next cycle
    return std::nullopt;
  }
  return verdict;
}

namespace {
constexpr std::array<std::pair<EvaluationThread, std::string_view>, 2> kEvaluationThreads{
    {{EvaluationThread::worker, "worker"}, {EvaluationThread::inline_, "inline"}}};
}  // namespace

std::string_view to_string(EvaluationThread e) { return name_of(kEvaluationThreads, e); }

std::optional<EvaluationThread> evaluation_thread_from_string(std::string_view s) {
  return value_of<EvaluationThread>(kEvaluationThreads, s);
}

std::shared_ptr<CycleEvaluator> make_service_evaluator(
    std::shared_ptr<const kinematics::Cell> cell, std::vector<PairIndex> pairs,
    const CellWatchdogOptions& options, const Registry& registry, EvaluationThread where) {
  auto inner =
      std::make_shared<CellEvaluator>(std::move(cell), std::move(pairs), options, registry);
  if (where == EvaluationThread::inline_) return std::make_shared<InlineEvaluator>(inner);
  return std::make_shared<WorkerEvaluator>(inner);
}

}  // namespace capwatch::service
