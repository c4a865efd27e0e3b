// capwatch trajectory | replay | evaluate: the watchdog on recorded or generated motions of a cell,
// judged against the reference ground truth.
#include "capwatch/backends/all.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/experiments/cli_support.hpp"
#include "capwatch/experiments/format.hpp"
#include "capwatch/experiments/replay.hpp"
#include "capwatch/experiments/stats.hpp"
#include "capwatch/kinematics/cell.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <ostream>
#include <sstream>
#include <thread>

namespace capwatch::cli {
namespace {

const char* const kDefaultCell = "data/cells/two_irb120.ini";

void add_cell_options(po::options_description& d) {
  d.add_options()("cell", po::value<std::string>()->default_value(kDefaultCell),
                  "cell file (robots, models, base poses)")(
      "candidates", po::value<std::string>()->default_value(""),
      "candidate-pair file (capwatch candidates --out); default: every pair minus the adjacent "
      "ones, the always-overlapping ones and those the reach bounds keep apart");
}

void add_pair_scope_option(po::options_description& d) {
  d.add_options()("pairs", po::value<std::string>()->default_value("inter"),
                  "'inter': only pairs of different robots are watched and judged (a robot's own "
                  "controller prevents self-collision); 'all': every candidate pair");
}

std::vector<PairIndex> scoped_pairs(const kinematics::Cell& cell, const po::variables_map& vm) {
  const auto pairs = load_candidates(cell, vm["candidates"].as<std::string>());
  const std::string scope = vm["pairs"].as<std::string>();
  if (scope == "all") return pairs;
  if (scope == "inter") return inter_robot_pairs(cell, pairs);
  throw InputError("--pairs", "unknown value '" + scope + "' (known: inter, all)");
}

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

// Trajectory options from the motion flags; validity checks on the cell's candidate pairs.
TrajectoryOptions motion_options(const po::variables_map& vm, const kinematics::Cell& cell,
                                 const std::vector<PairIndex>& all_candidates, double* accel) {
  TrajectoryOptions o;
  o.duration_s = vm["duration"].as<double>();
  o.slowest_factor = vm["slowest-factor"].as<double>();
  o.speed_scale = vm["speed-scale"].as<double>();
  *accel = vm["acceleration-scale"].as<double>();
  if (!(o.duration_s > 0.0) || !std::isfinite(o.duration_s)) {
    throw InputError("--duration", "must be a finite number > 0");
  }
  if (!(*accel > 0.0) || !std::isfinite(*accel)) throw InputError("--acceleration-scale", "must be > 0");
  if (!(o.speed_scale > 0.0) || !std::isfinite(o.speed_scale)) {
    throw InputError("--speed-scale", "must be > 0");
  }
  if (!(o.slowest_factor >= 1.0) || !std::isfinite(o.slowest_factor)) {
    throw InputError("--slowest-factor", "must be >= 1");
  }
  const double bias = vm["shared-bias"].as<double>();
  const double reach = vm["shared-reach"].as<double>();
  if (!(bias >= 0.0 && bias <= 1.0)) throw InputError("--shared-bias", "must be in [0, 1]");
  if (!(reach > 0.0) || !std::isfinite(reach)) throw InputError("--shared-reach", "must be > 0");
  if (bias > 0.0) add_shared_workspace_bias(cell, bias, reach, o);
  if (!vm["unchecked"].as<bool>()) add_cell_validity(cell, all_candidates, o);
  return o;
}

// Three significant digits for tables; nan stays nan.
std::string short_number(double v) {
  if (!std::isfinite(v)) return format_double(v);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

void add_watchdog_options(po::options_description& d) {
  d.add_options()("response-time", po::value<double>()->default_value(0.5),
                  "t_r of eq. (3), s (the paper measured 0.5 s)")(
      "safety", po::value<double>()->default_value(0.0), "S of eq. (3), the safety reserve, m")(
      "kappa-max", po::value<double>()->default_value(BackendOptions{}.kappa_max),
      "paper backend: kappa_inf above this reports ill_conditioned")(
      "bound-speeds", po::value<std::string>()->default_value("measured"),
      "bound criterion: joint speeds 'measured' (|dq|/dT of the last period) or 'limits' (joint "
      "velocity limits)")(
      "substeps", po::value<int>()->default_value(8),
      "ground truth grid: this many points per trajectory period, then bisection to 1e-9 s");
}

template <typename E>
E parse_enum(const std::string& flag, const std::string& text, std::optional<E> (*from)(std::string_view),
             const char* known) {
  const auto v = from(text);
  if (!v) throw InputError(flag, "unknown value '" + text + "' (known: " + known + ")");
  return *v;
}

Criterion parse_criterion(const std::string& s) {
  return parse_enum<Criterion>("--criterion", s, criterion_from_string, "paper, bound");
}
SkipPolicy parse_policy(const std::string& s) {
  return parse_enum<SkipPolicy>("--skip-policy", s, skip_policy_from_string,
                                "previous, fallback, stop");
}

ReplayOptions replay_options(const po::variables_map& vm) {
  ReplayOptions o;
  o.watchdog.response_time_s = vm["response-time"].as<double>();
  o.watchdog.safety_m = vm["safety"].as<double>();
  o.backend_options.kappa_max = vm["kappa-max"].as<double>();
  o.ground_truth_substeps = vm["substeps"].as<int>();
  const std::string speeds = vm["bound-speeds"].as<std::string>();
  if (speeds != "measured" && speeds != "limits") {
    throw InputError("--bound-speeds", "unknown value '" + speeds + "' (known: measured, limits)");
  }
  o.bound_from_limits = speeds == "limits";
  if (!(o.watchdog.response_time_s >= 0.0) || !std::isfinite(o.watchdog.response_time_s)) {
    throw InputError("--response-time", "must be a finite number >= 0");
  }
  if (!(o.watchdog.safety_m >= 0.0) || !std::isfinite(o.watchdog.safety_m)) {
    throw InputError("--safety", "must be a finite number >= 0");
  }
  if (!(o.backend_options.kappa_max > 0.0)) throw InputError("--kappa-max", "must be > 0");
  if (o.ground_truth_substeps < 1) throw InputError("--substeps", "must be >= 1");
  return o;
}

std::vector<std::string> split_list(const std::string& text, const std::string& flag) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) throw InputError(flag, "empty entry in list '" + text + "'");
    out.push_back(item);
  }
  if (out.empty()) throw InputError(flag, "empty list");
  return out;
}

std::string json_opt(const std::optional<double>& v) { return v ? json_number(*v) : "null"; }

std::string summary_json(const ReplaySummary& s, const ReplayOptions& o, const std::string& extra) {
  std::ostringstream j;
  j << "{" << extra << "\"first_stop_t\":" << json_opt(s.first_stop_t_s)
    << ",\"first_contact_t\":" << json_opt(s.first_contact_t_s)
    << ",\"lead_time\":" << json_number(s.lead_time_s)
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

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream f(path);
  if (!f) throw InputError(path.string(), 0, "--out", "cannot open for writing");
  f << text;
  if (!f.flush()) throw InputError(path.string(), 0, "--out", "write failed");
}

void make_out_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir, 0, "--out", "cannot create directory: " + ec.message());
}

}  // namespace

int cmd_trajectory(const std::vector<std::string>& args, Io io) {
  return guarded("trajectory", io, [&] {
    po::options_description desc("options");
    add_cell_options(desc);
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
    const auto cell = kinematics::Cell::load(vm["cell"].as<std::string>());
    double accel = 0.0;
    TrajectoryOptions o =
        motion_options(vm, cell, load_candidates(cell, vm["candidates"].as<std::string>()), &accel);
    o.seed = vm["seed"].as<std::uint64_t>();
    o.period_s = vm["period"].as<double>();
    if (!(o.period_s > 0.0) || !std::isfinite(o.period_s)) throw InputError("--period", "must be > 0");
    const Trajectory t = generate_trajectory(motion_limits(cell, accel), o);
    write_trajectory_csv(t, vm["out"].as<std::string>());
    io.out << "wrote " << t.t_s.size() << " samples (" << format_double(o.duration_s) << " s) to "
           << vm["out"].as<std::string>() << "\n";
    return kExitOk;
  });
}

int cmd_replay(const std::vector<std::string>& args, Io io) {
  return guarded("replay", io, [&] {
    po::options_description desc("options");
    add_cell_options(desc);
    desc.add_options()("trajectory", po::value<std::string>()->required(), "trajectory CSV")(
        "backend", po::value<std::string>()->default_value("exact"), "distance backend")(
        "criterion", po::value<std::string>()->default_value("paper"), "paper | bound")(
        "skip-policy", po::value<std::string>()->default_value("previous"),
        "previous | fallback | stop")("out", po::value<std::string>(),
                                      "folder for cycles.csv and summary.json");
    add_pair_scope_option(desc);
    add_watchdog_options(desc);
    po::variables_map vm;
    if (!parse_options(
            args, desc,
            "usage: capwatch replay --cell FILE --trajectory FILE --backend B [--criterion C] "
            "[--skip-policy P]\n       [--response-time T] [--safety S] [--out DIR]\n\n"
            "Runs the watchdog on every sample after the first (which primes it) and prints the\n"
            "summary JSON. --out also writes cycles.csv "
            "(t,verdict,min_margin,pair,skipped,condition_max,reason,escalated,detail)\n"
            "and summary.json. The robots are assumed to keep moving for the response time after a "
            "stop:\nstopped_in_time means no contact, or a stop at least t_r before it.",
            vm, io)) {
      return kExitOk;
    }
    ReplayOptions o = replay_options(vm);
    o.backend = vm["backend"].as<std::string>();
    o.watchdog.criterion = parse_criterion(vm["criterion"].as<std::string>());
    o.watchdog.skip_policy = parse_policy(vm["skip-policy"].as<std::string>());
    const Registry registry = make_registry();
    if (!registry.contains(o.backend)) registry.create(o.backend);  // throws the listing error
    const auto cell = kinematics::Cell::load(vm["cell"].as<std::string>());
    const auto pairs = scoped_pairs(cell, vm);
    const Trajectory traj = read_trajectory_csv(vm["trajectory"].as<std::string>(),
                                                robot_names(cell), joints_per_robot(cell));
    const ReplayResult r = replay(cell, pairs, traj, o, registry);
    const std::string extra = "\"backend\":" + json_string(o.backend) + ",\"criterion\":" +
                              json_string(std::string(to_string(o.watchdog.criterion))) +
                              ",\"skip_policy\":" +
                              json_string(std::string(to_string(o.watchdog.skip_policy))) +
                              ",\"trajectory\":" + json_string(vm["trajectory"].as<std::string>()) +
                              ",\"pairs\":" + std::to_string(pairs.size()) + ",";
    const std::string summary = summary_json(r.summary, o, extra);
    if (vm.count("out")) {
      const std::string dir = vm["out"].as<std::string>();
      make_out_dir(dir);
      std::ostringstream csv;
      csv << "t,verdict,min_margin,pair,skipped,condition_max,reason,escalated,detail\n";
      const auto& names = cell.component_names();
      for (const CycleRecord& c : r.cycles) {
        const WatchdogVerdict& v = c.verdict;
        std::string pair;
        if (v.deciding_pair >= 0) {
          const PairIndex& p = pairs[static_cast<std::size_t>(v.deciding_pair)];
          pair = names[p.a] + "-" + names[p.b];
        }
        csv << format_double(c.t_s) << ',' << (v.stop ? "stop" : "go") << ','
            << format_double(v.margin_m) << ',' << pair << ',' << v.skipped << ','
            << format_double(v.condition_max) << ',' << to_string(v.reason) << ',' << v.escalated
            << ',' << c.detail << '\n';
      }
      write_file(std::filesystem::path(dir) / "cycles.csv", csv.str());
      write_file(std::filesystem::path(dir) / "summary.json", summary + "\n");
    }
    io.out << summary << "\n";
    return kExitOk;
  });
}

int cmd_evaluate(const std::vector<std::string>& args, Io io) {
  return guarded("evaluate", io, [&] {
    po::options_description desc("options");
    add_cell_options(desc);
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
    add_pair_scope_option(desc);
    add_motion_options(desc);
    add_watchdog_options(desc);
    po::variables_map vm;
    if (!parse_options(
            args, desc,
            "usage: capwatch evaluate --cell FILE --trajectories N --seed S --backends LIST "
            "--criteria LIST --skip-policies LIST\n\n"
            "Generates N seeded trajectories, finds each one's first contact with the reference "
            "oracle,\nreplays it with every backend x criterion x skip policy and prints one table "
            "row per combination:\nmissed collisions (a contact without a stop at least t_r "
            "before it; contacts sooner than t_r\nafter the start are unavoidable and counted "
            "apart), false stops (a stop with no contact within\n2 t_r after it), lead time "
            "percentiles over the avoidable contacts, and the longest skip streak.",
            vm, io)) {
      return kExitOk;
    }
    const ReplayOptions base = replay_options(vm);
    const auto backends = split_list(vm["backends"].as<std::string>(), "--backends");
    std::vector<Criterion> criteria;
    for (const auto& c : split_list(vm["criteria"].as<std::string>(), "--criteria")) {
      criteria.push_back(parse_criterion(c));
    }
    std::vector<SkipPolicy> policies;
    for (const auto& p : split_list(vm["skip-policies"].as<std::string>(), "--skip-policies")) {
      policies.push_back(parse_policy(p));
    }
    const Registry registry = make_registry();
    for (const auto& b : backends) registry.create(b);  // unknown names fail before any work
    const std::size_t n = vm["trajectories"].as<std::size_t>();
    const std::uint64_t seed = vm["seed"].as<std::uint64_t>();
    const unsigned threads = std::max(1u, vm["threads"].as<unsigned>());
    const auto cell = kinematics::Cell::load(vm["cell"].as<std::string>());
    const auto candidates = load_candidates(cell, vm["candidates"].as<std::string>());
    const auto pairs = scoped_pairs(cell, vm);
    double accel = 0.0;
    const TrajectoryOptions topt = motion_options(vm, cell, candidates, &accel);
    const auto limits = motion_limits(cell, accel);

    struct Combo {
      std::string backend;
      Criterion criterion;
      SkipPolicy policy;
    };
    std::vector<Combo> combos;
    for (const auto& b : backends) {
      for (Criterion c : criteria) {
        for (SkipPolicy p : policies) {
          // The skip policy only matters for a backend that skips; list it once otherwise.
          if (b != "paper" && p != policies.front()) continue;
          combos.push_back({b, c, p});
        }
      }
    }
    // rows[trajectory][combo]
    std::vector<std::vector<ReplaySummary>> rows(n, std::vector<ReplaySummary>(combos.size()));
    std::atomic<std::size_t> next{0}, done{0};
    std::mutex err_mutex;
    std::string worker_error;
    auto work = [&] {
      try {
        for (std::size_t i = next++; i < n; i = next++) {
          TrajectoryOptions o = topt;
          o.seed = seed + i;
          // Fresh validity and bias state per thread (the predicates keep FK buffers).
          if (o.waypoint_preferred) {
            add_shared_workspace_bias(cell, o.waypoint_bias, vm["shared-reach"].as<double>(), o);
          }
          if (!vm["unchecked"].as<bool>()) add_cell_validity(cell, candidates, o);
          const Trajectory t = generate_trajectory(limits, o);
          const auto contact = first_contact_time(cell, pairs, t, base.ground_truth_substeps);
          for (std::size_t c = 0; c < combos.size(); ++c) {
            ReplayOptions ro = base;
            ro.backend = combos[c].backend;
            ro.watchdog.criterion = combos[c].criterion;
            ro.watchdog.skip_policy = combos[c].policy;
            rows[i][c] = replay(cell, pairs, t, ro, registry, contact).summary;
          }
          const std::size_t d = ++done;
          std::lock_guard<std::mutex> lock(err_mutex);
          io.err << "evaluate: " << d << "/" << n << " trajectories\n";
        }
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(err_mutex);
        worker_error = e.what();
        next = n;
      }
    };
    std::vector<std::thread> pool;
    for (unsigned k = 1; k < threads; ++k) pool.emplace_back(work);
    work();
    for (auto& th : pool) th.join();
    if (!worker_error.empty()) throw std::runtime_error(worker_error);

    std::ostringstream csv, table;
    csv << "trajectory,seed,backend,criterion,skip_policy,first_contact_t,first_stop_t,lead_time,"
           "stopped_in_time,false_stop,warned_in_time,first_stop_reason,first_stop_pair,skipped_pair_cycles,"
           "escalated_pair_cycles,longest_skip_streak,condition_max\n";
    const double t_r = base.watchdog.response_time_s;
    table << "Evaluation: " << n << " trajectories of " << format_double(topt.duration_s)
          << " s (seeds " << seed << ".." << seed + n - 1 << ", speed scale "
          << short_number(topt.speed_scale) << ", shared-workspace bias "
          << short_number(topt.waypoint_bias) << "), " << pairs.size() << " "
          << vm["pairs"].as<std::string>() << " candidate pairs, t_r = " << format_double(t_r)
          << " s, S = " << format_double(base.watchdog.safety_m) << " m, bound speeds "
          << (base.bound_from_limits ? "limits" : "measured") << ".\n\n"
          << "| backend | criterion | skip policy | contacts | unavoidable | missed | of which no "
             "stop | not warned | false stops | lead p10 (s) | lead p50 (s) | lead min (s) | "
             "longest skip streak | escalated pair-cycles |\n"
          << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (std::size_t c = 0; c < combos.size(); ++c) {
      std::size_t contacts = 0, unavoidable = 0, missed = 0, no_stop = 0, false_stops = 0,
                  escalated = 0, not_warned = 0;
      std::uint32_t streak = 0;
      std::vector<double> leads;
      for (std::size_t i = 0; i < n; ++i) {
        const ReplaySummary& s = rows[i][c];
        csv << i << ',' << seed + i << ',' << combos[c].backend << ','
            << to_string(combos[c].criterion) << ',' << to_string(combos[c].policy) << ','
            << (s.first_contact_t_s ? format_double(*s.first_contact_t_s) : "") << ','
            << (s.first_stop_t_s ? format_double(*s.first_stop_t_s) : "") << ','
            << format_double(s.lead_time_s) << ',' << s.stopped_in_time << ',' << s.false_stop
            << ',' << s.warned_in_time << ',' << s.first_stop_reason << ',' << s.first_stop_pair << ','
            << s.skipped_pair_cycles << ',' << s.escalated_pair_cycles << ','
            << s.longest_skip_streak << ',' << format_double(s.condition_max) << '\n';
        if (s.first_contact_t_s && *s.first_contact_t_s < t_r) {
          // No watchdog can stop a contact that comes sooner than t_r after the start.
          ++contacts;
          ++unavoidable;
        } else if (s.first_contact_t_s) {
          ++contacts;
          if (!s.stopped_in_time) ++missed;
          if (!s.first_stop_t_s || s.lead_time_s <= 0.0) ++no_stop;
          if (!s.warned_in_time) ++not_warned;
          if (!std::isnan(s.lead_time_s)) leads.push_back(s.lead_time_s);
        }
        if (s.false_stop) ++false_stops;
        streak = std::max(streak, s.longest_skip_streak);
        escalated += s.escalated_pair_cycles;
      }
      std::sort(leads.begin(), leads.end());
      table << "| " << combos[c].backend << " | " << to_string(combos[c].criterion) << " | "
            << (combos[c].backend == "paper" ? std::string(to_string(combos[c].policy)) : "—")
            << " | " << contacts << " | " << unavoidable << " | " << missed << " | " << no_stop
            << " | " << not_warned
            << " | " << false_stops << " | " << short_number(stats::percentile_sorted(leads, 10))
            << " | " << short_number(stats::percentile_sorted(leads, 50)) << " | "
            << (leads.empty() ? "nan" : short_number(leads.front())) << " | " << streak << " | "
            << escalated << " |\n";
    }
    if (vm.count("out")) {
      const std::string dir = vm["out"].as<std::string>();
      make_out_dir(dir);
      write_file(std::filesystem::path(dir) / "evaluation.csv", csv.str());
      write_file(std::filesystem::path(dir) / "table.md", table.str());
    }
    io.out << table.str();
    return kExitOk;
  });
}

}  // namespace capwatch::cli
