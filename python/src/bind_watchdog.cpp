// The watchdog from Python: replay of a trajectory (CSV path or numpy array) and the cell watchdog
// for online use, configured by the flags of `capwatch replay`.
#include "arrays.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/watchdog/cell_watchdog.hpp"
#include "capwatch/watchdog/replay.hpp"
#include "capwatch/watchdog/trajectory.hpp"
#include "cell.hpp"
#include "common.hpp"
#include "replay_support.hpp"

#include <pybind11/stl.h>

#include <memory>
#include <mutex>
#include <sstream>

namespace capwatch::python {
namespace {

/// The keyword arguments of replay() and CellWatchdog, as the flags of `capwatch replay`.
struct WatchdogArgs {
  std::optional<std::string> backend, criterion, skip_policy, bound_speeds, guard;
  std::optional<Real> response_time, safety, kappa_max, guard_timeout;
  std::optional<Integer> substeps;

  ReplayOptions options() const {
    cli::po::options_description desc;
    cli::add_watchdog_flags(desc, true, true);
    cli::add_guard_flags(desc, "time box of one guarded cycle's distances in seconds");
    cli::add_substeps_flag(desc);
    Flags flags;
    flags.add("--backend", backend)
        .add("--criterion", criterion)
        .add("--skip-policy", skip_policy)
        .add("--response-time", response_time)
        .add("--safety", safety)
        .add("--kappa-max", kappa_max)
        .add("--bound-speeds", bound_speeds)
        .add("--guard", guard)
        .add("--guard-timeout", guard_timeout)
        .add("--substeps", substeps);
    const auto vm = parse_flags(desc, flags);
    ReplayOptions o = cli::replay_options(vm);
    cli::check_backend(registry(), o.backend, "--backend");
    const std::vector<Criterion> criteria{o.watchdog.criterion};
    warn_unused(cli::unused_flag_note(vm, {o.backend}, &criteria));
    return o;
  }
};

#define CAPWATCH_WATCHDOG_ARGS                                                               \
  py::kw_only(), py::arg("backend") = py::none(), py::arg("criterion") = py::none(),         \
                 py::arg("skip_policy") = py::none(), py::arg("response_time") = py::none(), \
                 py::arg("safety") = py::none(), py::arg("kappa_max") = py::none(),          \
                 py::arg("bound_speeds") = py::none(), py::arg("guard") = py::none(),        \
                 py::arg("guard_timeout") = py::none()

/// A trajectory from a CSV path, or from a float64 (T, 1 + num_joints) array (column 0 the time),
/// which goes through the CSV reader's checks (times finite and increasing, at least two rows).
Trajectory trajectory_of(const kinematics::Cell& cell, const py::handle& obj, std::string& label) {
  if (is_path_argument(obj)) {
    label = path_argument(obj, "trajectory");
    return read_trajectory_csv(label, cell.robot_names(), cell.joints_per_robot());
  }
  const auto cols = static_cast<long>(cell.num_joints() + 1);
  const auto a = float64_array(obj, "trajectory", {-1, cols});
  label = "<array>";
  Trajectory t;
  t.robot_names = cell.robot_names();
  t.joints_per_robot = cell.joints_per_robot();
  const double* p = a.data();
  const auto n = static_cast<std::size_t>(a.shape(0));
  for (std::size_t i = 0; i < n; ++i) {
    t.t_s.push_back(p[i * static_cast<std::size_t>(cols)]);
    t.q_rad.emplace_back(p + i * static_cast<std::size_t>(cols) + 1,
                         p + (i + 1) * static_cast<std::size_t>(cols));
  }
  std::stringstream csv;
  write_trajectory_csv(t, csv);
  try {
    return read_trajectory_csv(csv, "trajectory", t.robot_names, t.joints_per_robot);
  } catch (const InputError& e) {
    // The reader's line is that of the CSV written from the array, which the caller never saw:
    // the field names the array's row and column already.
    throw InputError("trajectory", 0, e.field(), e.message());
  }
}

std::string pair_label(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs, int i) {
  return i >= 0 ? cell.pair_name(pairs[static_cast<std::size_t>(i)]) : std::string();
}

py::dict replay_py(const PyCell& pc, const py::handle& trajectory, const WatchdogArgs& args) {
  const ReplayOptions o = args.options();
  const kinematics::Cell& cell = *pc.watched.cell;
  std::string label;
  const Trajectory traj = trajectory_of(cell, trajectory, label);
  ReplayResult r;
  {
    py::gil_scoped_release release;
    r = replay(cell, pc.watched.pairs, traj, o, registry());
  }
  const std::size_t n = r.cycles.size();
  py::array_t<double> t(static_cast<py::ssize_t>(n)), margin(static_cast<py::ssize_t>(n)),
      distance(static_cast<py::ssize_t>(n)), condition(static_cast<py::ssize_t>(n));
  py::array_t<bool> stop(static_cast<py::ssize_t>(n));
  py::array_t<std::int32_t> pair_index(static_cast<py::ssize_t>(n));
  py::array_t<std::uint32_t> skipped(static_cast<py::ssize_t>(n)),
      escalated(static_cast<py::ssize_t>(n));
  std::vector<std::string> reason, pair, detail;
  for (std::size_t i = 0; i < n; ++i) {
    const CycleRecord& c = r.cycles[i];
    const WatchdogVerdict& v = c.verdict;
    t.mutable_data()[i] = c.t_s;
    stop.mutable_data()[i] = v.stop;
    margin.mutable_data()[i] = v.margin_m;
    distance.mutable_data()[i] = v.distance_m;
    condition.mutable_data()[i] = v.condition_max;
    pair_index.mutable_data()[i] = v.deciding_pair;
    skipped.mutable_data()[i] = v.skipped;
    escalated.mutable_data()[i] = v.escalated;
    reason.emplace_back(to_string(v.reason));
    pair.push_back(pair_label(cell, pc.watched.pairs, v.deciding_pair));
    detail.push_back(c.detail);
  }
  py::dict cycles;
  cycles["t"] = t;
  cycles["stop"] = stop;
  cycles["margin"] = margin;
  cycles["distance"] = distance;
  cycles["pair"] = pair;
  cycles["pair_index"] = pair_index;
  cycles["skipped"] = skipped;
  cycles["escalated"] = escalated;
  cycles["condition_max"] = condition;
  cycles["reason"] = reason;
  cycles["detail"] = detail;
  // The summary exactly as `capwatch replay` prints it (the same function, the same keys).
  const std::string extra =
      "\"backend\":" + json_string(o.backend) +
      ",\"criterion\":" + json_string(std::string(to_string(o.watchdog.criterion))) +
      ",\"skip_policy\":" + json_string(std::string(to_string(o.watchdog.skip_policy))) +
      ",\"trajectory\":" + json_string(label) +
      ",\"pairs\":" + std::to_string(pc.watched.pairs.size()) + ",";
  py::dict out;
  out["cycles"] = cycles;
  out["summary_json"] =
      summary_json(r.summary, o.watchdog.response_time_s, o.watchdog.safety_m, extra);
  return out;
}

/// The options of a CellWatchdog: those of replay(), and, as the service, no backend that could
/// take the interpreter down (a library that is not crash-safe runs guarded; guard="off" with one
/// is refused).
ReplayOptions online_options(const WatchdogArgs& args) {
  ReplayOptions o = args.options();
  cli::refuse_unguarded(registry(), o.backend, o.backend_options.guard, "the Python interpreter");
  warn_unused(cli::runtime_backend_note(registry(), o.backend));
  return o;
}

/// The runtime's CellWatchdog for online use; keeps its cell alive.
class PyCellWatchdog {
 public:
  PyCellWatchdog(const PyCell& pc, const WatchdogArgs& args)
      : cell_(pc.watched.cell),
        pairs_(pc.watched.pairs),
        watchdog_(*cell_, pairs_, online_options(args), registry()) {
    // Cell.load prunes at the reach margin 0; with a safety reserve the pairs that can come within
    // S and are not watched get no S (the CLI prunes its default candidates at S instead).
    const double safety_m = watchdog_.options().watchdog.safety_m;
    if (safety_m > 0.0) {
      warn_unused(kinematics::unwatched_pairs_note(*cell_, pc.watched.candidates,
                                                   "the cell's candidate pairs", safety_m));
    }
  }

  py::dict step(Real t, const py::handle& q_obj) {
    const double t_s = t.value;  // a number, not a one-element array or a bool
    const auto joints = static_cast<long>(cell_->num_joints());
    py::array_t<double> q;
    if (py::isinstance<py::array>(q_obj) && py::reinterpret_borrow<py::array>(q_obj).ndim() == 2) {
      // (robots, joints) only where every robot has as many joints, as Cell.fk reads it: rows of
      // unequal robots would be re-cut silently.
      const auto robots = static_cast<long>(cell_->robots().size());
      if (!uniform_joints(*cell_, joints / robots)) {
        value_error("q", "the robots have different numbers of joints: give one sample as (" +
                             std::to_string(joints) + ",), not as (robots, joints)");
      }
      q = float64_array(q_obj, "q", {robots, joints / robots});
    } else {
      q = float64_array(q_obj, "q", {joints});
    }
    const double* qd = q.data();
    // One step at a time, and the verdict copied out before the lock is let go: the runtime's
    // verdict lives in the watchdog, which a step on another thread rewrites. Shared without the
    // lock, a thread's NaN sample was answered GO with another thread's verdict, and the detail
    // text was read while it was freed (a crash).
    CellVerdict verdict;
    {
      py::gil_scoped_release release;
      const std::lock_guard<std::mutex> lock(mutex_);
      verdict = watchdog_.step(t_s, std::span<const double>(qd, static_cast<std::size_t>(joints)));
    }
    const CellVerdict* v = &verdict;
    py::dict d;
    d["t"] = t_s;
    d["stop"] = v->verdict.stop;
    d["verdict"] = v->verdict.stop ? "stop" : "go";
    d["reason"] = std::string(to_string(v->verdict.reason));
    d["pair"] = pair_label(*cell_, pairs_, v->verdict.deciding_pair);
    d["pair_index"] = v->verdict.deciding_pair;
    d["margin"] = v->verdict.margin_m;
    d["distance"] = v->verdict.distance_m;
    d["skipped"] = v->verdict.skipped;
    d["escalated"] = v->verdict.escalated;
    d["condition_max"] = v->verdict.condition_max;
    d["primed"] = v->primed;
    d["detail"] = v->detail;
    return d;
  }

  void reset() {
    py::gil_scoped_release release;
    const std::lock_guard<std::mutex> lock(mutex_);
    watchdog_.reset();
  }
  void invalidate() {
    py::gil_scoped_release release;
    const std::lock_guard<std::mutex> lock(mutex_);
    watchdog_.invalidate();
  }
  std::string backend() const { return watchdog_.options().backend; }

 private:
  std::shared_ptr<const kinematics::Cell> cell_;
  std::vector<PairIndex> pairs_;
  CellWatchdog watchdog_;
  std::mutex mutex_;  // step, reset and invalidate of one watchdog from several threads, in turn
};

WatchdogArgs make_args(std::optional<std::string> backend, std::optional<std::string> criterion,
                       std::optional<std::string> skip_policy, std::optional<Real> response_time,
                       std::optional<Real> safety, std::optional<Real> kappa_max,
                       std::optional<std::string> bound_speeds, std::optional<std::string> guard,
                       std::optional<Real> guard_timeout) {
  WatchdogArgs a;
  a.backend = std::move(backend);
  a.criterion = std::move(criterion);
  a.skip_policy = std::move(skip_policy);
  a.response_time = response_time;
  a.safety = safety;
  a.kappa_max = kappa_max;
  a.bound_speeds = std::move(bound_speeds);
  a.guard = std::move(guard);
  a.guard_timeout = guard_timeout;
  return a;
}

}  // namespace

void bind_watchdog(py::module_& m) {
  m.def(
      "_replay",
      [](const PyCell& cell, const py::handle& trajectory, std::optional<std::string> backend,
         std::optional<std::string> criterion, std::optional<std::string> skip_policy,
         std::optional<Real> response_time, std::optional<Real> safety,
         std::optional<Real> kappa_max, std::optional<std::string> bound_speeds,
         std::optional<std::string> guard, std::optional<Real> guard_timeout,
         std::optional<Integer> substeps) {
        WatchdogArgs a = make_args(backend, criterion, skip_policy, response_time, safety,
                                   kappa_max, bound_speeds, guard, guard_timeout);
        a.substeps = substeps;
        return replay_py(cell, trajectory, a);
      },
      py::arg("cell"), py::arg("trajectory"), CAPWATCH_WATCHDOG_ARGS,
      py::arg("substeps") = py::none(),
      "The replay of `capwatch replay`: columns of every cycle and the summary JSON text "
      "(capwatch.replay wraps this).");

  py::class_<PyCellWatchdog>(m, "CellWatchdog",
                             "The runtime's cell watchdog (the one the service and replay run): "
                             "step(t, q) with a sample of every robot's joints gives the verdict. "
                             "Keyword arguments as capwatch.replay. Calls from several threads run one at a "
                             "time, in the order they take the lock: each a cycle of the one "
                             "watchdog.")
      .def(py::init([](const PyCell& cell, std::optional<std::string> backend,
                       std::optional<std::string> criterion, std::optional<std::string> skip_policy,
                       std::optional<Real> response_time, std::optional<Real> safety,
                       std::optional<Real> kappa_max, std::optional<std::string> bound_speeds,
                       std::optional<std::string> guard, std::optional<Real> guard_timeout) {
             return std::make_unique<PyCellWatchdog>(
                 cell, make_args(backend, criterion, skip_policy, response_time, safety, kappa_max,
                                 bound_speeds, guard, guard_timeout));
           }),
           py::arg("cell"), CAPWATCH_WATCHDOG_ARGS)
      .def("step", &PyCellWatchdog::step, py::arg("t"), py::arg("q"),
           "One sample at sensor time t (s) of the cell joint vector q, (num_joints,) or (robots, "
           "joints): a dict with t, stop, verdict ('go'/'stop'), reason, pair, pair_index, margin, "
           "distance, skipped, escalated, condition_max, primed, detail. The first sample primes "
           "(STOP no_history); a sample with bad values (NaN, beyond a limit, time not after the last) "
           "is STOP invalid_input; a q of the wrong type, dtype or shape (a masked array, rows of "
           "robots with different joint counts) raises TypeError or ValueError.")
      .def("reset", &PyCellWatchdog::reset, "Forgets every sample: the next one primes.")
      .def("invalidate", &PyCellWatchdog::invalidate,
           "The next sample must not be differenced against the last one.")
      .def_property_readonly("backend", &PyCellWatchdog::backend, "the backend's name");
}

}  // namespace capwatch::python
