// capwatch trajectory | replay | evaluate: the watchdog on recorded or generated motions of a cell,
// judged against the reference ground truth.
#include "capwatch/backends/all.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/experiments/evaluate.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "watchdog_flags.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <ostream>
#include <sstream>

namespace capwatch::cli {
namespace {

void add_motion_options(po::options_description& d) {
  d.add_options()("acceleration-scale", po::value<double>()->default_value(4.0),
                  "joint acceleration limit = this * velocity limit, 1/s (the data sheet gives none)")(
      "speed-scale", po::value<double>()->default_value(1.0),
      "time scaling: velocity limits x this, acceleration limits x its square")(
      "slowest-factor", po::value<double>()->default_value(2.0),
      "each segment lasts between 1 and this many times its shortest feasible duration")(
      "unchecked", po::bool_switch(),
      "do not reject self-contact along the motions or contact at the start")(
      "shared-bias", po::value<double>()->default_value(0.5),
      "probability that a waypoint must put the flange into the shared workspace (within "
      "--shared-reach of another robot's base), so that the robots meet often")(
      "shared-reach", po::value<double>()->default_value(0.58),
      "m; the IRB 120 reaches 0.58 m");
}

// The generator settings of the motion flags, validated.
CellMotionSettings motion_flags(const po::variables_map& vm) {
  CellMotionSettings m;
  TrajectoryOptions& o = m.options;
  o.duration_s = vm["duration"].as<double>();
  o.slowest_factor = vm["slowest-factor"].as<double>();
  o.speed_scale = vm["speed-scale"].as<double>();
  m.acceleration_per_s = vm["acceleration-scale"].as<double>();
  if (!(o.duration_s > 0.0) || !std::isfinite(o.duration_s)) {
    throw InputError("--duration", "must be a finite number > 0");
  }
  if (!(m.acceleration_per_s > 0.0) || !std::isfinite(m.acceleration_per_s)) {
    throw InputError("--acceleration-scale", "must be > 0");
  }
  if (!(o.speed_scale > 0.0) || !std::isfinite(o.speed_scale)) {
    throw InputError("--speed-scale", "must be > 0");
  }
  if (!(o.slowest_factor >= 1.0) || !std::isfinite(o.slowest_factor)) {
    throw InputError("--slowest-factor", "must be >= 1");
  }
  m.shared_bias = vm["shared-bias"].as<double>();
  m.shared_reach_m = vm["shared-reach"].as<double>();
  if (!(m.shared_bias >= 0.0 && m.shared_bias <= 1.0)) {
    throw InputError("--shared-bias", "must be in [0, 1]");
  }
  if (!(m.shared_reach_m > 0.0) || !std::isfinite(m.shared_reach_m)) {
    throw InputError("--shared-reach", "must be > 0");
  }
  m.checked = !vm["unchecked"].as<bool>();
  return m;
}

void add_substeps_flag(po::options_description& d) {
  d.add_options()("substeps", po::value<int>()->default_value(8),
                  "ground truth grid: this many points per trajectory period, then bisection to "
                  "1e-9 s");
}

ReplayOptions replay_options(const po::variables_map& vm) {
  ReplayOptions o;
  static_cast<CellWatchdogOptions&>(o) = watchdog_options(vm);
  o.ground_truth_substeps = vm["substeps"].as<int>();
  if (o.ground_truth_substeps < 1) throw InputError("--substeps", "must be >= 1");
  return o;
}

std::string json_opt(const std::optional<double>& v) { return v ? json_number(*v) : "null"; }

std::string summary_json(const ReplaySummary& s, const ReplayOptions& o, const std::string& extra) {
  std::ostringstream j;
  j << "{" << extra << "\"first_stop_t\":" << json_opt(s.first_stop_t_s)
    << ",\"first_contact_t\":" << json_opt(s.first_contact_t_s)
    << ",\"lead_time\":" << json_number(s.lead_time_s)
    << ",\"outcome\":" << json_string(std::string(to_string(s.outcome)))
    << ",\"stopped_in_time\":" << (s.stopped_in_time ? "true" : "false")
    << ",\"false_stop\":" << (s.false_stop ? "true" : "false")
    << ",\"warned_in_time\":" << (s.warned_in_time ? "true" : "false")
    << ",\"first_stop_reason\":" << json_string(s.first_stop_reason)
    << ",\"first_stop_pair\":" << json_string(s.first_stop_pair) << ",\"cycles\":" << s.cycles
    << ",\"stop_cycles\":" << s.stop_cycles << ",\"skipped_pair_cycles\":" << s.skipped_pair_cycles
    << ",\"escalated_pair_cycles\":" << s.escalated_pair_cycles
    << ",\"longest_skip_streak\":" << s.longest_skip_streak
    << ",\"condition_max\":" << json_number(s.condition_max)
    << ",\"response_time\":" << json_number(o.watchdog.response_time_s)
    << ",\"safety\":" << json_number(o.watchdog.safety_m) << "}";
  return j.str();
}

}  // namespace

int cmd_trajectory(const std::vector<std::string>& args, Io io) {
  return guarded("trajectory", io, [&] {
    po::options_description desc("options");
    add_cell_flags(desc, false);
    desc.add_options()("duration", po::value<double>()->default_value(10.0), "seconds")(
        "seed", po::value<std::uint64_t>()->default_value(1), "seed of the waypoints")(
        "period", po::value<double>()->default_value(0.004),
        "sample period, s (0.004 = 250 Hz, ABB externally guided motion)")(
        "out", po::value<std::string>()->required(), "output CSV");
    add_motion_options(desc);
    po::variables_map vm;
    if (!parse_options(args, desc,
                       "usage: capwatch trajectory --cell FILE --duration D --seed S --out FILE\n\n"
                       "Each robot moves independently through random joint-space waypoints within "
                       "its limits;\nbetween waypoints every joint follows a cosine profile that "
                       "respects the velocity and\nacceleration limits. Unless --unchecked, no "
                       "robot touches itself along its motion and the\ncell starts without "
                       "contact (the robots may still meet later: that is the point).\nCSV header "
                       "t,<robot>.q1,...; seconds and radians.",
                       vm, io)) {
      return kExitOk;
    }
    CellMotionSettings m = motion_flags(vm);
    const WatchedCell w = load_watched_cell(vm);
    m.options.period_s = vm["period"].as<double>();
    if (!(m.options.period_s > 0.0) || !std::isfinite(m.options.period_s)) {
      throw InputError("--period", "must be > 0");
    }
    const Trajectory t =
        generate_cell_trajectory(*w.cell, w.candidates, m, vm["seed"].as<std::uint64_t>());
    std::ostringstream csv;
    write_trajectory_csv(t, csv);
    write_file_atomic(vm["out"].as<std::string>(), csv.str(), "--out");
    io.out << "wrote " << t.t_s.size() << " samples (" << format_double(m.options.duration_s) << " s) to "
           << vm["out"].as<std::string>() << "\n";
    return kExitOk;
  });
}

namespace {

std::string cycles_csv(const ReplayResult& r, const kinematics::Cell& cell,
                       const std::vector<PairIndex>& pairs) {
  std::ostringstream csv;
  csv << "t,verdict,min_margin,pair,skipped,condition_max,reason,escalated,detail\n";
  for (const CycleRecord& c : r.cycles) {
    const WatchdogVerdict& v = c.verdict;
    csv << format_double(c.t_s) << ',' << (v.stop ? "stop" : "go") << ','
        << format_double(v.margin_m) << ','
        << (v.deciding_pair >= 0 ? cell.pair_name(pairs[static_cast<std::size_t>(v.deciding_pair)])
                               : std::string()) << ','
        << v.skipped << ',' << format_double(v.condition_max) << ',' << to_string(v.reason) << ','
        << v.escalated << ',' << c.detail << '\n';
  }
  return csv.str();
}

}  // namespace

int cmd_replay(const std::vector<std::string>& args, Io io) {
  return guarded("replay", io, [&] {
    po::options_description desc("options");
    add_cell_flags(desc, true);
    desc.add_options()("trajectory", po::value<std::string>()->required(), "trajectory CSV")(
        "out", po::value<std::string>(), "folder for cycles.csv and summary.json");
    add_watchdog_flags(desc, true, true);
    add_substeps_flag(desc);
    po::variables_map vm;
    if (!parse_options(
            args, desc,
            "usage: capwatch replay --cell FILE --trajectory FILE --backend B [--criterion C] "
            "[--skip-policy P]\n       [--response-time T] [--safety S] [--out DIR]\n\n"
            "Runs the watchdog on every sample after the first (which primes it) and prints the\n"
            "summary JSON. --out also writes cycles.csv "
            "(t,verdict,min_margin,pair,skipped,condition_max,reason,escalated,detail)\n"
            "and summary.json. The robots are assumed to keep moving for the response time after a "
            "stop:\nstopped_in_time means no contact, or a stop at least t_r before it; outcome is "
            "one of\nno_contact, unavoidable, in_time, late, missed (docs/watchdog.md).",
            vm, io)) {
      return kExitOk;
    }
    const ReplayOptions o = replay_options(vm);
    const Registry registry = make_registry();
    if (!registry.contains(o.backend)) registry.create(o.backend);  // throws the listing error
    const WatchedCell w = load_watched_cell(vm);
    const Trajectory traj = read_trajectory_csv(vm["trajectory"].as<std::string>(),
                                                w.cell->robot_names(), w.cell->joints_per_robot());
    std::optional<OutputFolder> folder;  // written whole or not at all (core/io/files.hpp)
    if (vm.count("out")) folder.emplace(vm["out"].as<std::string>(), "--out");
    const ReplayResult r = replay(*w.cell, w.pairs, traj, o, registry);
    const std::string extra = "\"backend\":" + json_string(o.backend) + ",\"criterion\":" +
                              json_string(std::string(to_string(o.watchdog.criterion))) +
                              ",\"skip_policy\":" +
                              json_string(std::string(to_string(o.watchdog.skip_policy))) +
                              ",\"trajectory\":" + json_string(vm["trajectory"].as<std::string>()) +
                              ",\"pairs\":" + std::to_string(w.pairs.size()) + ",";
    const std::string summary = summary_json(r.summary, o, extra);
    if (folder) {
      write_file_atomic(folder->file("cycles.csv"), cycles_csv(r, *w.cell, w.pairs), "--out");
      write_file_atomic(folder->file("summary.json"), summary + "\n", "--out");
      folder->commit();
    }
    io.out << summary << "\n";
    return kExitOk;
  });
}

namespace {

po::options_description evaluate_options() {
  po::options_description desc("options");
  add_cell_flags(desc, true);
  desc.add_options()("trajectories", po::value<std::size_t>()->default_value(20),
                     "number of seeded trajectories")(
      "seed", po::value<std::uint64_t>()->default_value(1), "trajectory i uses seed + i")(
      "duration", po::value<double>()->default_value(10.0), "seconds per trajectory")(
      "backends", po::value<std::string>()->default_value("paper,exact"), "comma-separated")(
      "criteria", po::value<std::string>()->default_value("paper,bound"), "comma-separated")(
      "skip-policies", po::value<std::string>()->default_value("previous,fallback,stop"),
      "comma-separated")("threads", po::value<unsigned>()->default_value(1),
                         "worker threads (one trajectory at a time each)")(
      "out", po::value<std::string>(), "folder for evaluation.csv and table.md");
  add_motion_options(desc);
  add_watchdog_flags(desc, false, false);
  add_substeps_flag(desc);
  return desc;
}

// Every flag but the cell's, checked before the long run starts.
EvaluationSettings evaluation_settings(const po::variables_map& vm, const Registry& registry) {
  EvaluationSettings es;
  es.replay = replay_options(vm);
  es.backends = split_list(vm["backends"].as<std::string>(), "--backends");
  es.criteria.clear();
  for (const auto& c : split_list(vm["criteria"].as<std::string>(), "--criteria")) {
    es.criteria.push_back(parse_criterion(c, "--criteria"));
  }
  es.policies.clear();
  for (const auto& p : split_list(vm["skip-policies"].as<std::string>(), "--skip-policies")) {
    es.policies.push_back(parse_policy(p, "--skip-policies"));
  }
  for (const auto& b : es.backends) {
    if (!registry.contains(b)) {
      try {
        registry.create(b);
      } catch (const std::exception& e) {
        throw InputError("--backends", e.what());
      }
    }
  }
  es.trajectories = vm["trajectories"].as<std::size_t>();
  es.seed = vm["seed"].as<std::uint64_t>();
  es.threads = std::max(1u, vm["threads"].as<unsigned>());
  es.motion = motion_flags(vm);
  return es;
}

}  // namespace

int cmd_evaluate(const std::vector<std::string>& args, Io io) {
  return guarded("evaluate", io, [&] {
    po::options_description desc = evaluate_options();
    po::variables_map vm;
    if (!parse_options(
            args, desc,
            "usage: capwatch evaluate --cell FILE --trajectories N --seed S --backends LIST "
            "--criteria LIST --skip-policies LIST\n\n"
            "Generates N seeded trajectories, finds each one's first contact with the reference "
            "oracle,\nreplays it with every backend x criterion x skip policy and prints one table "
            "row per combination,\nwith the one outcome classification (docs/watchdog.md): "
            "unavoidable (a contact sooner than t_r\nafter the start), in time (a first stop at "
            "least t_r before the contact), late (before it, by\nless than t_r), missed (no stop "
            "before the contact); false stops (a stop with no contact within\n2 t_r after it), "
            "lead time percentiles over the stopped avoidable contacts, and the longest skip\n"
            "streak.",
            vm, io)) {
      return kExitOk;
    }
    const Registry registry = make_registry();
    EvaluationSettings es = evaluation_settings(vm, registry);
    const WatchedCell w = load_watched_cell(vm);
    es.scope = w.scope;
    std::optional<OutputFolder> folder;  // written whole or not at all (core/io/files.hpp)
    if (vm.count("out")) folder.emplace(vm["out"].as<std::string>(), "--out");
    std::mutex err_mutex;
    const Evaluation e =
        run_evaluation(*w.cell, w.candidates, w.pairs, es, registry, [&](std::size_t done) {
          std::lock_guard<std::mutex> lock(err_mutex);
          io.err << "evaluate: " << done << "/" << es.trajectories << " trajectories\n";
        });
    const std::string table = evaluation_table(e, es, w.pairs.size());
    if (folder) {
      write_file_atomic(folder->file("evaluation.csv"), evaluation_csv(e, es), "--out");
      write_file_atomic(folder->file("table.md"), table, "--out");
      folder->commit();
    }
    io.out << table;
    return kExitOk;
  });
}

}  // namespace capwatch::cli
