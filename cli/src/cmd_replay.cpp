// capwatch trajectory | replay | evaluate: the watchdog on recorded or generated motions of a cell,
// judged against the reference ground truth.
#include "capwatch/backends/all.hpp"
#include "capwatch/core/build_info.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/core/limits.hpp"
#include "capwatch/experiments/evaluate.hpp"
#include "capwatch/experiments/experiment.hpp"
#include "capwatch/experiments/experiment_config.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/viewer/view.hpp"
#include "replay_support.hpp"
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
                  ("joint acceleration limit = this * velocity limit, 1/s (the data sheet gives "
                   "none)" + limit_help(limits::scale)).c_str())(
      "speed-scale", po::value<double>()->default_value(1.0),
      ("time scaling: velocity limits x this, acceleration limits x its square" +
       limit_help(limits::scale)).c_str())(
      "slowest-factor", po::value<double>()->default_value(2.0),
      ("each segment lasts between 1 and this many times its shortest feasible duration" +
       limit_help(limits::slowest_factor)).c_str())(
      "unchecked", po::bool_switch(),
      "do not reject self-contact along the motions or contact at the start")(
      "shared-bias", po::value<double>()->default_value(0.5),
      ("probability that a waypoint must put the flange into the shared workspace (within "
       "--shared-reach of another robot's base), so that the robots meet often" +
       limit_help(limits::fraction)).c_str())(
      "shared-reach", po::value<double>()->default_value(0.58, "0.58"),
      ("m; the IRB 120 reaches 0.58 m" + limit_help(limits::reach)).c_str());
}

// --duration and --period: each within its limit, together at least two samples.
std::size_t sample_flags(const po::variables_map& vm, double& duration_s, double& period_s) {
  duration_s = number_flag(vm, "duration", limits::duration);
  period_s = number_flag(vm, "period", limits::period);
  return trajectory_sample_count(duration_s, period_s, {"--duration", 0, ""});
}

// The generator settings of the motion flags, validated.
CellMotionSettings motion_flags(const po::variables_map& vm) {
  CellMotionSettings m;
  TrajectoryOptions& o = m.options;
  sample_flags(vm, o.duration_s, o.period_s);
  o.slowest_factor = number_flag(vm, "slowest-factor", limits::slowest_factor);
  o.speed_scale = number_flag(vm, "speed-scale", limits::scale);
  m.acceleration_per_s = number_flag(vm, "acceleration-scale", limits::scale);
  m.shared_bias = number_flag(vm, "shared-bias", limits::fraction);
  m.shared_reach_m = number_flag(vm, "shared-reach", limits::reach);
  m.checked = !vm["unchecked"].as<bool>();
  return m;
}

// Above 1, --speed-scale makes motions faster than the joint velocity limits, which the watchdog's
// joint speed rule calls invalid input: said, since the runs then measure the rule.
std::string speed_scale_note(const CellMotionSettings& m) {
  if (!(m.options.speed_scale > 1.0)) return {};
  return "--speed-scale " + limit_number_text(m.options.speed_scale) +
         " moves the joints faster than their velocity limits: the watchdog calls each sample that "
         "moved faster than a limit allows invalid input (STOP; the joint speed rule, "
         "docs/watchdog.md)";
}

// --duration and --period (the period is fixed at the ABB rate in evaluate's help unless given).
void add_sample_flags(po::options_description& d) {
  d.add_options()("duration", po::value<double>()->default_value(10.0),
                  ("seconds per trajectory" + limit_help(limits::duration)).c_str())(
      "period", po::value<double>()->default_value(0.004, "0.004"),
      ("sample period, s (0.004 = 250 Hz, ABB externally guided motion)" +
       limit_help(limits::period) + "; duration / period + 1 samples" +
       limit_help(limits::trajectory_samples)).c_str());
}

}  // namespace

void add_substeps_flag(po::options_description& d) {
  d.add_options()("substeps", po::value<std::string>()->default_value("8"),
                  ("ground truth grid: this many points per trajectory period, then bisection to "
                   "1e-9 s" + limit_help(limits::substeps)).c_str());
}

ReplayOptions replay_options(const po::variables_map& vm) {
  ReplayOptions o;
  static_cast<CellWatchdogOptions&>(o) = watchdog_options(vm);
  o.ground_truth_substeps = static_cast<int>(integer_flag(vm, "substeps", limits::substeps));
  return o;
}

namespace {

// The keys of an experiment config as --section.key, as `capwatch experiment` takes them (but
// output.dir: nothing is written there), hidden from trajectory's help.
po::options_description experiment_key_flags() {
  po::options_description keys("experiment keys");
  for (const ConfigKey& k : experiment_config_keys()) {
    if (std::string_view(k.name) != "output.dir") {
      keys.add_options()(k.name, po::value<std::string>(), k.help);
    }
  }
  return keys;
}

// trajectory --experiment FILE --index I: the trajectory the experiment's sweep generates and
// replays, from the config alone (experiment_trajectory); the generator flags are refused.
int experiment_trajectory_command(const po::variables_map& vm,
                                  const po::options_description& generator,
                                  const po::options_description& keys, Io io) {
  for (const auto& option : generator.options()) {
    const std::string& name = option->long_name();
    if (vm.count(name) && !vm[name].defaulted()) {
      throw InputError("--" + name,
                       "not with --experiment: the experiment's config decides the trajectory "
                       "(override one of its keys with --section.key)");
    }
  }
  if (!vm.count("index")) throw InputError("--index", "required with --experiment");
  std::vector<std::string> args{"--config", vm["experiment"].as<std::string>()};
  for (const auto& option : keys.options()) {
    const std::string& name = option->long_name();
    if (vm.count(name)) {
      args.push_back("--" + name);
      args.push_back(vm[name].as<std::string>());
    }
  }
  const Registry registry = make_registry();
  std::ostringstream no_help;  // --help never reaches the experiment's parser
  const ExperimentConfig c = parse_experiment_args(args, registry.names(), no_help).config;
  const auto index = static_cast<std::size_t>(integer_flag(vm, "index", limits::trajectory_count));
  if (c.trajectories > 0) {
    const std::size_t samples = trajectory_sample_count(c.duration_s, c.axes.period_s.front(),
                                                        {"trajectories.duration_s", 0, ""});
    const std::size_t joints = kinematics::Cell::load(c.axes.cell_files.front()).num_joints();
    check_output(vm, estimated_trajectory_csv_bytes(samples, joints), "--out");
  }
  const ExperimentTrajectory t = experiment_trajectory(c, registry, index, "--index");
  std::ostringstream csv;
  write_trajectory_csv(t.trajectory, csv);
  const std::string out = vm["out"].as<std::string>();
  write_file_atomic(out, csv.str(), "--out");
  io.out << "wrote trajectory " << index << " of the experiment " << c.name << " ("
         << t.trajectory.t_s.size() << " samples, " << format_double(c.duration_s) << " s; cell "
         << t.cell_file << ", period " << format_double(t.period_s) << " s, shared bias "
         << format_double(t.shared_bias) << ", seed " << t.seed << ", " << t.watched_pairs
         << " watched pairs) to " << out << "\n";
  return kExitOk;
}

}  // namespace

int cmd_trajectory(const std::vector<std::string>& args, Io io) {
  return guarded("trajectory", io, [&] {
    po::options_description generator("generator (not with --experiment)");
    add_cell_flags(generator, false);
    add_sample_flags(generator);
    generator.add_options()("seed", po::value<std::string>()->default_value("1"),
                            ("seed of the waypoints" + limit_help(limits::seed)).c_str());
    add_motion_options(generator);
    po::options_description desc("options");
    desc.add_options()("out", po::value<std::string>()->required(), "output CSV")(
        "experiment", po::value<std::string>(),
        "an experiment config (capwatch experiment --config): write its trajectory --index "
        "instead of generating one from the flags below")(
        "index", po::value<std::string>(),
        ("with --experiment: the trajectory, 0 to trajectories.count - 1 (the trajectory column "
         "of its watchdog.csv)" + limit_help(limits::trajectory_count)).c_str());
    add_force_flag(desc);
    desc.add(generator);
    const po::options_description keys = experiment_key_flags();
    po::variables_map vm;
    if (!parse_options(args, desc,
                       "usage: capwatch trajectory --cell FILE --duration D --seed S --out FILE\n"
                       "       capwatch trajectory --experiment CONFIG --index I --out FILE "
                       "[--<section>.<key> VALUE ...]\n\n"
                       "Each robot moves independently through random joint-space waypoints within "
                       "its limits;\nbetween waypoints every joint follows a cosine profile that "
                       "respects the velocity and\nacceleration limits. Unless --unchecked, no "
                       "robot touches itself along its motion and the\ncell starts without "
                       "contact (the robots may still meet later: that is the point).\nCSV header "
                       "t,<robot>.q1,...; seconds and radians. The file's size is estimated "
                       "first;\n"
                       "above the limit output_bytes it is refused unless --force.\n\n"
                       "--experiment CONFIG --index I writes trajectory I of the experiment's "
                       "trajectory sweep,\nexactly as `capwatch experiment` generates and replays "
                       "it (its own seed stream, cell,\nwatched pairs and generator keys): the row "
                       "trajectory = I of its watchdog.csv. With axes\n(comma lists of cell.file, "
                       "trajectories.period_s, trajectories.shared_bias) it is the set of\nthe "
                       "first values; --<section>.<key> VALUE overrides a key of the config as in "
                       "`capwatch\nexperiment`, e.g. --trajectories.shared_bias 0.8 for another "
                       "set (docs/experiments.md).",
                       vm, io, &keys)) {
      return kExitOk;
    }
    check_output_files(vm, {"out"});
    if (vm.count("experiment")) return experiment_trajectory_command(vm, generator, keys, io);
    for (const auto& option : keys.options()) {
      if (vm.count(option->long_name())) {
        throw InputError("--" + option->long_name(), "a key of an experiment config: needs --experiment");
      }
    }
    if (vm.count("index")) throw InputError("--index", "needs --experiment");
    const CellMotionSettings m = motion_flags(vm);
    note(io, "trajectory", speed_scale_note(m));
    const auto seed = static_cast<std::uint64_t>(integer_flag(vm, "seed", limits::seed));
    const std::size_t samples =
        trajectory_sample_count(m.options.duration_s, m.options.period_s, {"--duration", 0, ""});
    const WatchedCell w = load_watched_cell(vm);
    check_output(vm, estimated_trajectory_csv_bytes(samples, w.cell->num_joints()), "--out");
    const Trajectory t = generate_cell_trajectory(*w.cell, w.candidates, m, seed);
    std::ostringstream csv;
    write_trajectory_csv(t, csv);
    write_file_atomic(vm["out"].as<std::string>(), csv.str(), "--out");
    // The time the file ends at: the last sample, which --duration / --period rounds down to.
    io.out << "wrote " << t.t_s.size() << " samples (0 to " << limit_number_text(t.t_s.back()) << " s) to "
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
        "out", po::value<std::string>(), "folder for cycles.csv, summary.json and view.json")(
        "html", po::value<std::string>(),
        "write the replay as one self-contained HTML page (3-D view, timeline; docs/viewer.md)")(
        "compare", po::value<std::string>(),
        "comma-separated backends to replay instead of --backend, each with the same settings: "
        "one summary line each, one timeline each in --html (--out holds the first)");
    add_watchdog_flags(desc, true, true);
    add_guard_flags(desc, "time box of one guarded cycle's distances in seconds (default " +
                              format_double(kDefaultGuardTimeout_s) + ")");
    add_substeps_flag(desc);
    po::variables_map vm;
    if (!parse_options(
            args, desc,
            "usage: capwatch replay --cell FILE --trajectory FILE --backend B [--criterion C] "
            "[--skip-policy P]\n       [--response-time T] [--safety S] [--out DIR] [--html FILE] "
            "[--compare B1,B2]\n\n"
            "Runs the watchdog on every sample after the first (which primes it) and prints the\n"
            "summary JSON. --out also writes cycles.csv "
            "(t,verdict,min_margin,pair,skipped,condition_max,reason,escalated,detail),\n"
            "summary.json and view.json (the data of a view page, for capwatch view). The robots "
            "are assumed to keep moving\nfor the response time after a stop: stopped_in_time means "
            "no contact, or a stop at least t_r before it;\noutcome is one of no_contact, "
            "unavoidable, in_time, late, missed, or unjudged when no contact comes before a sample\n"
            "outside the joint domain (nan, or beyond a limit: unjudged_sample names it), after "
            "which the ground truth cannot tell (docs/watchdog.md).\n--html FILE writes one HTML "
            "page that works offline (three.js inlined from Debian's libjs-three):\nthe capsules "
            "moving, each pair's margin as colour, the deciding pair on STOP, critical points and\n"
            "velocities, a GO/STOP timeline with the first stop, the first contact and the lead "
            "time\n(docs/viewer.md). --compare exact,paper replays both backends into one page.",
            vm, io)) {
      return kExitOk;
    }
    check_output_files(vm, {"html"});
    const ReplayOptions o = replay_options(vm);
    const Registry registry = make_registry();
    std::vector<std::string> backends{o.backend};
    if (vm.count("compare")) {
      if (!vm["backend"].defaulted()) {
        throw InputError("--compare", "give either --backend or --compare, not both");
      }
      backends = split_list(vm["compare"].as<std::string>(), "--compare");
    }
    for (const std::string& b : backends) {
      check_backend(registry, b, vm.count("compare") ? "--compare" : "--backend");
    }
    if (vm.count("html")) viewer::check_view_assets();
    const WatchedCell w = load_watched_cell(vm);
    note(io, "replay", w.note);
    const std::string traj_path = vm["trajectory"].as<std::string>();
    const Trajectory traj =
        read_trajectory_csv(traj_path, w.cell->robot_names(), w.cell->joints_per_robot());
    // Now that every input is read: neither output may replace one, checked before any work.
    check_output_files(vm, {"html"});
    std::optional<OutputFolder> folder;  // written whole or not at all (core/io/files.hpp)
    if (vm.count("out")) {
      folder.emplace(vm["out"].as<std::string>(), "--out",
                     std::vector<std::string>{"cycles.csv", "summary.json", "view.json"});
    }
    // Once every input is good (bad input is one line), before the work.
    const std::vector<Criterion> criteria{o.watchdog.criterion};
    note(io, "replay", unused_flag_note(vm, backends, &criteria));
    viewer::ViewBuilder view(*w.cell, w.pairs,
                             {vm["cell"].as<std::string>(), traj_path, w.scope,
                              build_info().git_revision});
    std::optional<std::optional<double>> contact;  // the ground truth, computed once
    std::string first_summary;
    for (std::size_t k = 0; k < backends.size(); ++k) {
      ReplayOptions ok = o;
      ok.backend = backends[k];
      const ReplayResult r = view.add_run(traj, ok, registry, contact);
      contact = r.summary.first_contact_t_s;
      const std::string extra = "\"backend\":" + json_string(ok.backend) + ",\"criterion\":" +
                                json_string(std::string(to_string(o.watchdog.criterion))) +
                                ",\"skip_policy\":" +
                                json_string(std::string(to_string(o.watchdog.skip_policy))) +
                                ",\"trajectory\":" + json_string(traj_path) +
                                ",\"pairs\":" + std::to_string(w.pairs.size()) + ",";
      const std::string summary =
          summary_json(r.summary, o.watchdog.response_time_s, o.watchdog.safety_m, extra);
      if (folder && k == 0) {
        write_file_atomic(folder->file("cycles.csv"), cycles_csv(r, *w.cell, w.pairs), "--out");
        write_file_atomic(folder->file("summary.json"), summary + "\n", "--out");
      }
      io.out << summary << "\n";
    }
    std::string data;
    if (folder || vm.count("html")) data = viewer::view_json(view.view());
    if (folder) {
      write_file_atomic(folder->file("view.json"), data + "\n", "--out");
      folder->commit();
    }
    if (vm.count("html")) {
      write_file_atomic(vm["html"].as<std::string>(),
                        viewer::view_html(data, "capwatch replay: " + traj_path), "--html");
    }
    return kExitOk;
  });
}

int cmd_view(const std::vector<std::string>& args, Io io) {
  return guarded("view", io, [&] {
    po::options_description desc("options");
    desc.add_options()("in", po::value<std::string>()->required(),
                       "a replay folder (capwatch replay --out) holding view.json")(
        "html", po::value<std::string>()->required(), "the HTML page to write");
    po::variables_map vm;
    if (!parse_options(args, desc,
                       "usage: capwatch view --in DIR --html FILE\n\n"
                       "Writes the view page of a saved replay folder (its view.json): the same "
                       "page as\ncapwatch replay --html, without replaying (docs/viewer.md).",
                       vm, io)) {
      return kExitOk;
    }
    const std::string in = vm["in"].as<std::string>();
    const std::string path = (std::filesystem::path(in) / "view.json").string();
    viewer::check_view_assets();
    // The input first (a small file): an --html onto it is then named as the input it is.
    const std::string data = read_text_file(path, "--in");
    viewer::check_view_json(data, path);
    check_output_files(vm, {"html"});
    std::string_view body(data);
    if (!body.empty() && body.back() == '\n') body.remove_suffix(1);
    const std::string out = vm["html"].as<std::string>();
    write_file_atomic(out, viewer::view_html(body, "capwatch view: " + in), "--html");
    io.out << "wrote " << out << "\n";
    return kExitOk;
  });
}

namespace {

po::options_description evaluate_options() {
  po::options_description desc("options");
  add_cell_flags(desc, true);
  desc.add_options()("trajectories", po::value<std::string>()->default_value("20"),
                     ("number of seeded trajectories" + limit_help(limits::trajectories)).c_str())(
      "seed", po::value<std::string>()->default_value("1"),
      ("trajectory i uses seed + i" + limit_help(limits::seed)).c_str());
  add_sample_flags(desc);
  desc.add_options()("backends", po::value<std::string>()->default_value("paper,exact"),
                     "comma-separated")(
      "criteria", po::value<std::string>()->default_value("paper,bound"), "comma-separated")(
      "skip-policies", po::value<std::string>()->default_value("previous,fallback,stop"),
      "comma-separated")("threads", po::value<std::string>()->default_value("1"),
                         ("worker threads (one trajectory at a time each)" +
                          limit_help(limits::threads)).c_str())(
      "out", po::value<std::string>(), "folder for evaluation.csv and table.md")(
      "braking-deceleration", po::value<std::string>()->default_value("4"),
      ("braking model of the ground truth, judged beside the t_r rule: after a stop the robots "
       "move on for t_r, then brake at this x each joint's velocity limit (rad/s^2) to rest" +
       limit_help(limits::scale)).c_str())(
      "html", po::value<std::string>(),
      "folder for index.html (every trajectory's outcomes and lead times) and one view page per "
      "trajectory with every combination's timeline (docs/viewer.md)");
  add_motion_options(desc);
  add_force_flag(desc);
  add_watchdog_flags(desc, false, false);
  add_guard_flags(desc, "time box of one guarded cycle's distances in seconds (default " +
                            format_double(kDefaultGuardTimeout_s) + ")");
  add_substeps_flag(desc);
  return desc;
}

// Every flag but the cell's, checked before the long run starts.
EvaluationSettings evaluation_settings(const po::variables_map& vm, const Registry& registry) {
  EvaluationSettings es;
  es.replay = replay_options(vm);
  es.replay.braking_deceleration_per_s = parse_limited_double(
      vm["braking-deceleration"].as<std::string>(), limits::scale, {"--braking-deceleration", 0, ""});
  es.backends = split_list(vm["backends"].as<std::string>(), "--backends");
  es.criteria.clear();
  for (const auto& c : split_list(vm["criteria"].as<std::string>(), "--criteria")) {
    es.criteria.push_back(parse_criterion(c, "--criteria"));
  }
  es.policies.clear();
  for (const auto& p : split_list(vm["skip-policies"].as<std::string>(), "--skip-policies")) {
    es.policies.push_back(parse_policy(p, "--skip-policies"));
  }
  for (const auto& b : es.backends) check_backend(registry, b, "--backends");
  es.trajectories =
      static_cast<std::size_t>(integer_flag(vm, "trajectories", limits::trajectories));
  es.seed = static_cast<std::uint64_t>(integer_flag(vm, "seed", limits::seed));
  // Trajectory i uses seed + i: the last one's seed must be one `capwatch trajectory` accepts, so
  // that every trajectory of the run can be regenerated.
  const auto max_seed = static_cast<std::uint64_t>(limits::seed.max);  // 2^53 - 1: exact
  if (es.trajectories > 0 && es.seed > max_seed - (es.trajectories - 1)) {
    throw InputError("--seed", std::to_string(es.seed) + " + " +
                                   std::to_string(es.trajectories - 1) +
                                   " (the last trajectory's seed) is outside the limit seed = " +
                                   range_text(limits::seed));
  }
  es.threads = static_cast<std::size_t>(integer_flag(vm, "threads", limits::threads));
  es.motion = motion_flags(vm);
  // As the experiment runner refuses it: a period beyond t_r is stale history at every cycle.
  const double t_r = es.replay.watchdog.response_time_s;
  if (stale_history(es.motion.options.period_s, t_r)) {
    throw InputError("--period", format_double(es.motion.options.period_s) +
                                     " s is longer than the response time " + format_double(t_r) +
                                     " s (--response-time): every cycle would have stale history");
  }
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
            "streak; in time and late also under the braking model (--braking-deceleration). Every count is checked against its limit first (docs/experiments.md, "
            "\"Limits\"),\nand --out is refused when evaluation.csv is estimated above the limit "
            "output_bytes,\nunless --force. --html DIR writes index.html (every trajectory's "
            "outcomes and lead times)\nand one 3-D view page per trajectory with every "
            "combination's timeline (docs/viewer.md),\nchecked against the same limit.",
            vm, io)) {
      return kExitOk;
    }
    const Registry registry = make_registry();
    EvaluationSettings es = evaluation_settings(vm, registry);
    const WatchedCell w = load_watched_cell(vm);
    note(io, "evaluate", w.note);
    note(io, "evaluate", speed_scale_note(es.motion));
    es.scope = w.scope;
    if (vm.count("out")) check_output(vm, estimated_evaluation_csv_bytes(es), "--out");
    const std::vector<EvaluationCombo> combos = evaluation_combos(es);
    if (vm.count("html")) {
      viewer::check_view_assets();
      const std::size_t cycles = trajectory_sample_count(es.motion.options.duration_s,
                                                         es.motion.options.period_s,
                                                         {"--duration", 0, ""});
      const double per_view =
          viewer::estimated_view_bytes(cycles, w.cell->num_components(), w.pairs.size(),
                                       combos.size()) +
          static_cast<double>(std::filesystem::file_size(viewer::three_js_path())) + 16384.0;
      check_output(vm, per_view * static_cast<double>(es.trajectories), "--html");
    }
    std::optional<OutputFolder> folder;  // written whole or not at all (core/io/files.hpp)
    if (vm.count("out")) {
      folder.emplace(vm["out"].as<std::string>(), "--out",
                     std::vector<std::string>{"evaluation.csv", "table.md"});
    }
    auto view_name = [](std::size_t i) {
      char buf[48];
      std::snprintf(buf, sizeof buf, "trajectory_%03zu.html", i);
      return std::string(buf);
    };
    std::optional<OutputFolder> html;
    if (vm.count("html")) {
      // Every name it will write, so that someone else's folder is refused before the work.
      std::vector<std::string> pages{"index.html"};
      for (std::size_t i = 0; i < es.trajectories; ++i) pages.push_back(view_name(i));
      html.emplace(vm["html"].as<std::string>(), "--html", std::move(pages));
    }
    // Once every input is good (bad input is one line), before the work.
    note(io, "evaluate", unused_flag_note(vm, es.backends, &es.criteria));
    // One page per trajectory: every combination replayed again with the viewer's recorder.
    EvaluationTrajectoryHook draw;
    if (html) {
      draw = [&](std::size_t i, const Trajectory& t, const std::optional<double>& contact) {
        const std::string label = "trajectory " + std::to_string(i) + " (generated, seed " +
                                  std::to_string(es.seed + i) + ")";
        viewer::ViewBuilder view(*w.cell, w.pairs,
                                 {vm["cell"].as<std::string>(), label, w.scope,
                                  build_info().git_revision});
        for (const EvaluationCombo& c : combos) {
          view.add_run(t, combo_options(es, c), registry, contact);
        }
        write_file_atomic(html->file(view_name(i)),
                          viewer::view_html(viewer::view_json(view.view()),
                                            "capwatch evaluate: " + label),
                          "--html");
      };
    }
    std::mutex err_mutex;
    const Evaluation e = run_evaluation(
        *w.cell, w.candidates, w.pairs, es, registry,
        [&](std::size_t done) {
          std::lock_guard<std::mutex> lock(err_mutex);
          io.err << "evaluate: " << done << "/" << es.trajectories << " trajectories\n";
        },
        draw);
    if (html) {
      std::vector<std::string> columns;
      for (const EvaluationCombo& c : e.combos) {
        columns.push_back(c.backend + " / " + std::string(to_string(c.criterion)) +
                          (c.backend == "paper" ? " / " + std::string(to_string(c.policy)) : ""));
      }
      std::vector<viewer::IndexRow> rows;
      for (std::size_t i = 0; i < e.rows.size(); ++i) {
        viewer::IndexRow row;
        row.href = view_name(i);
        row.label = "trajectory " + std::to_string(i) + " (seed " + std::to_string(es.seed + i) + ")";
        for (const ReplaySummary& s : e.rows[i]) {
          row.outcome.emplace_back(to_string(s.outcome));
          row.lead_time_s.push_back(s.lead_time_s);
          row.false_stop.push_back(judged_flag(s.false_stop));
          row.first_contact_t_s = s.first_contact_t_s;
        }
        rows.push_back(std::move(row));
      }
      write_file_atomic(html->file("index.html"),
                        viewer::index_html("capwatch evaluate: " + std::to_string(es.trajectories) +
                                               " trajectories",
                                           columns, rows),
                        "--html");
      html->commit();
    }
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
