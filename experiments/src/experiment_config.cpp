#include "capwatch/experiments/experiment_config.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/ini.hpp"
#include "capwatch/core/limits.hpp"
#include "capwatch/core/watchdog.hpp"
#include "capwatch/core/pair_sets.hpp"
#include "capwatch/watchdog/cell_watchdog.hpp"
#include "capwatch/watchdog/trajectory.hpp"

#include <boost/program_options.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <set>
#include <sstream>

namespace capwatch {
namespace {

namespace po = boost::program_options;

const std::vector<std::string> kCandidateStages{"all", "non_adjacent", "structural", "reachable",
                                                "never_close"};
const std::vector<std::string> kMetrics{"accuracy", "conditioning", "watchdog", "latency"};

// A key as the file gave it: its value and its line.
struct FileEntry {
  std::string value;
  long line = 0;
};

// Every key of the file with its value and line, through the one INI reader of the project (the
// same dialect as the model and cell files). Unknown and repeated keys are errors at their line.
std::map<std::string, FileEntry> read_config_file(const std::string& path) {
  const IniFile file = IniFile::read(path);
  std::set<std::string> known;
  for (const ConfigKey& k : experiment_config_keys()) known.insert(k.name);
  std::map<std::string, FileEntry> entries;
  for (const IniSection& section : file.sections()) {
    for (const IniEntry& e : section.entries) {
      const std::string name = section.name + "." + e.key;
      if (!known.count(name)) {
        throw InputError(path, e.line, name,
                         "unknown key (capwatch experiment --help lists the keys)");
      }
      const auto it = entries.find(name);
      if (it != entries.end()) {
        throw InputError(path, e.line, name,
                         "given twice (first on line " + std::to_string(it->second.line) + ")");
      }
      entries[name] = {e.value, e.line};
    }
  }
  return entries;
}

// The short flags of two keys (apply_short_flags); an error about the key names the flag given.
const std::pair<std::string, std::string> kShortFlags[] = {
    {"out", "output.dir"}, {"backend", "experiment.backends"}};

// Resolves each key to text (flag, else file, else default) and converts it with errors at the
// right place.
class Resolver {
 public:
  Resolver(const po::variables_map& cmdline, std::string path, std::map<std::string, FileEntry> file)
      : cmdline_(cmdline), path_(std::move(path)), file_(std::move(file)) {}

  SourceRef where(const std::string& key) const {
    for (const auto& [flag, long_key] : kShortFlags) {
      if (key == long_key && cmdline_.count(flag)) return {"--" + flag, 0, ""};
    }
    if (cmdline_.count(key)) return {"--" + key, 0, ""};
    const auto it = file_.find(key);
    if (it != file_.end()) return {path_, it->second.line, key};
    return {"default", 0, key};
  }
  bool from_file(const std::string& key) const { return !cmdline_.count(key) && file_.count(key); }
  bool on_command_line(const std::string& key) const { return cmdline_.count(key) != 0; }
  /// Of two keys that decide one value together, the one given most directly (a flag before the
  /// file, the file before a default); `first` when they tie. A check of the pair blames it.
  const std::string& given_of(const std::string& first, const std::string& second) const {
    const auto rank = [&](const std::string& key) {
      return cmdline_.count(key) ? 2 : file_.count(key) ? 1 : 0;
    };
    return rank(second) > rank(first) ? second : first;
  }

  std::string text(const std::string& key) const {
    // A flag wins over the file, the file over the default.
    if (cmdline_.count(key)) return std::string(trim(cmdline_[key].as<std::string>()));
    const auto it = file_.find(key);
    if (it != file_.end()) return it->second.value;
    for (const ConfigKey& k : experiment_config_keys()) {
      if (key == k.name) return k.default_value;
    }
    throw std::logic_error("no such config key " + key);
  }

  [[noreturn]] void fail(const std::string& key, const std::string& message) const {
    const SourceRef w = where(key);
    if (w.line > 0) throw InputError(w.source, w.line, key, message);
    throw InputError(w.source == "default" ? key : w.source, message);
  }

  // Numbers and counts are checked against their named limit (capwatch/core/limits.hpp); the
  // limit's message is told at the key's origin.
  double number(const std::string& key, const Limit& limit, bool allow_nan = false) const {
    const std::string t = text(key);
    double v = 0.0;
    try {
      v = parse_double(t, where(key), allow_nan);
    } catch (const InputError&) {
      fail(key, quoted_excerpt(t) + " is not a number");
    }
    if (allow_nan && std::isnan(v)) return v;
    try {
      return check_limit(v, limit, {});
    } catch (const InputError& e) {
      fail(key, e.what());
    }
  }
  // A comma list of numbers, each within the limit (an axis of the trajectory sweep), at least one.
  std::vector<double> numbers(const std::string& key, const Limit& limit) const {
    const std::string t = text(key);
    std::vector<double> out;
    for (std::string_view part : split(t, ',')) {
      const std::string item(trim(part));
      double v = 0.0;
      try {
        v = parse_double(item, where(key), false);
      } catch (const InputError&) {
        fail(key, quoted_excerpt(item) + " is not a number");
      }
      try {
        check_limit(v, limit, {});
      } catch (const InputError& e) {
        fail(key, e.what());
      }
      if (std::find(out.begin(), out.end(), v) != out.end()) {
        fail(key, quoted_excerpt(item) + " is listed twice");
      }
      out.push_back(v);
    }
    return out;
  }
  std::size_t count(const std::string& key, const Limit& limit) const {
    try {
      return static_cast<std::size_t>(parse_limited_integer(text(key), limit, {}));
    } catch (const InputError& e) {
      fail(key, e.what());
    }
  }
  std::vector<std::string> list(const std::string& key,
                                const std::vector<std::string>* allowed) const {
    std::vector<std::string> out;
    const std::string t = text(key);
    if (t.empty()) return out;
    for (std::string_view part : split(t, ',')) {
      const std::string item(trim(part));
      if (item.empty()) fail(key, "empty name in the list " + quoted_excerpt(t));
      if (allowed && std::find(allowed->begin(), allowed->end(), item) == allowed->end()) {
        std::string known;
        for (const auto& a : *allowed) known += (known.empty() ? "" : ", ") + a;
        fail(key, "unknown name " + quoted_excerpt(item) + " (known: " + known + ")");
      }
      if (std::find(out.begin(), out.end(), item) != out.end()) {
        fail(key, quoted_excerpt(item) + " is listed twice");
      }
      out.push_back(item);
    }
    return out;
  }
  std::string choice(const std::string& key, const std::vector<std::string>& allowed) const {
    const auto v = list(key, &allowed);
    if (v.size() != 1) fail(key, "expected exactly one of the names");
    return v.front();
  }

 private:
  const po::variables_map& cmdline_;
  std::string path_;
  std::map<std::string, FileEntry> file_;
};

}  // namespace

const std::vector<ConfigKey>& experiment_config_keys() {
  static const std::vector<ConfigKey> keys{
      {"experiment.name", "experiment",
       "a label for the run, one folder name (letters, digits, _ - .); the default output folder "
       "is results/<name>"},
      {"experiment.seed", "1", "seed of every sweep (pair sets, configurations, grids, trajectories)"},
      {"experiment.backends", "paper,exact,reference",
       "backends to evaluate, comma-separated, or 'all' (every compiled one); --backend B picks one"},
      {"experiment.kappa_max", "1e6",
       "paper backend and conditioning: kappa_inf(A) above this (SI units) is a skip; a comma "
       "list is an axis of the trajectory sweep (the other sweeps use the first value)"},
      {"cell.file", "",
       "cell file (relative to this config's folder); needed by the cell sweeps; a comma list is an "
       "axis of the trajectory sweep (the other sweeps and the pair counts use the first)"},
      {"cell.candidates", "reachable",
       "pruning stage whose pairs the cell sweeps test: all, non_adjacent, structural, reachable, "
       "never_close"},
      {"cell.scope", "between_robots",
       "between_robots: only pairs of two different robots (a robot's own capsules may overlap in "
       "every configuration, e.g. link2-link4 of an IRB 120); all: every pair of the stage"},
      {"cell.reach_margin_m", "0", "reachable stage: keep pairs whose reach bounds come this close"},
      {"cell.never_close_samples", "2000",
       "never_close stage: random configurations drawn (MoveIt-style sampled matrix)"},
      {"cell.never_close_margin_m", "0.05",
       "never_close stage: drop pairs never seen closer than this (signed distance, exact backend)"},
      {"pairs.sets", "random,near_parallel,crossing,touching,zero_length,far,overlapping",
       "adversarial segment-pair sets (pair_sets.hpp); empty: no pair sweep"},
      {"pairs.count", "1000", "pairs per set; 0: no pair sweep"},
      {"pairs.exclude_backends", "",
       "backends not run on the pair sets (their rows say not_run); fcl-gjk must be listed when "
       "it runs with pair sets: FCL's libccd GJK/EPA aborts on an internal assertion for some "
       "of them, so a config without it here is refused"},
      {"configurations.count", "0",
       "uniform random joint configurations of the cell (within limits), every candidate pair"},
      {"grid.joints", "", "cell joints spanned by a grid, e.g. r1.q2,r2.q3; empty: no grid sweep"},
      {"grid.steps", "21", "grid points per grid joint, lower to upper limit inclusive"},
      {"grid.base", "",
       "values of all cell joints off the grid (comma-separated, rad; only with grid.joints); empty: "
       "mid-range"},
      {"trajectories.count", "0", "random trajectories of the cell (trajectory.hpp); 0: none"},
      {"trajectories.duration_s", "10", "length of each trajectory"},
      {"trajectories.period_s", "0.004",
       "sampling period dT (the 4 ms sensor period); a comma list is an axis"},
      {"trajectories.slowest_factor", "2",
       "each motion segment lasts 1..slowest_factor times its shortest feasible duration"},
      {"trajectories.acceleration_per_s", "4",
       "joint acceleration limit = this * the joint's velocity limit (the data sheet gives none)"},
      {"trajectories.speed_scale", "1", "velocity limits x this, acceleration limits x its square"},
      {"trajectories.shared_bias", "0.5",
       "probability that a waypoint puts the flange within shared_reach_m of the other robot's base; "
       "a comma list is an axis"},
      {"trajectories.shared_reach_m", "0.58", "the IRB 120 reaches 0.58 m"},
      {"trajectories.checked", "1",
       "1 (or true): no self-contact along a robot's motion and no contact at the start (as "
       "`capwatch evaluate`); 0 (or false): unchecked waypoints"},
      {"trajectories.figure6", "0", "index of the trajectory whose kappa series is written (Figure 6)"},
      {"watchdog.backends", "paper,exact", "backends replayed through the watchdog"},
      {"watchdog.criteria", "paper,bound", "velocity terms of eq. (3): paper, bound"},
      {"watchdog.skip_policies", "previous", "skip policies: previous, fallback, stop"},
      {"watchdog.response_time_s", "0.5", "t_r of eq. (3)"},
      {"watchdog.safety_m", "0", "S of eq. (3); a comma list is an axis"},
      {"watchdog.ground_truth_substeps", "8", "ground truth grid: this many steps per period"},
      {"watchdog.false_stop_window_s", "nan",
       "a stop with no contact within this time is false; nan: 2 t_r"},
      {"watchdog.braking_deceleration_per_s", "4",
       "braking model of the ground truth (reported beside the t_r rule): after a stop the robots "
       "move on for t_r, then brake at this x each joint's velocity limit (rad/s^2) to rest"},
      {"metrics.names", "accuracy,conditioning,watchdog,latency",
       "metrics computed: accuracy, conditioning, watchdog, latency"},
      {"metrics.tolerance_m", "1e-12",
       "errors within this of reference count as agreement, not as under- or over-estimates"},
      {"latency.pairs", "2000", "timed distance calls per backend and pair group (warm, one thread)"},
      {"latency.cycles", "1000", "timed watchdog cycles per backend (FK + candidate pairs + eq. 3)"},
      {"latency.warmup", "200", "untimed calls before each timed series"},
      {"output.dir", "", "output folder (--out DIR); empty: results/<experiment.name>"},
  };
  return keys;
}

void ExperimentConfig::fail(const std::string& key, const std::string& message) const {
  const auto it = origin.find(key);
  if (it != origin.end() && it->second.line > 0) {
    throw InputError(it->second.source, it->second.line, key, message);
  }
  throw InputError(it != origin.end() && it->second.source != "default" ? it->second.source : key,
                   message);
}

std::string experiment_usage() {
  std::ostringstream os;
  os << "usage: capwatch experiment --config FILE [--backend B] [--out DIR] [--threads N]\n"
        "                           [--shard i/N] [--<section>.<key> VALUE ...]\n"
        "\n"
        "Runs the sweeps a config names against its backends and writes, into the output folder:\n"
        "  config.ini      the resolved config (file, then flags), with seed, revision, compiler\n"
        "  distances.csv   one row per (sweep item, pair): paper case, kappa (SI and mm),\n"
        "                  reference distance, and per backend its distance, status and verdict\n"
        "  kappa_trajectory.csv  kappa of every candidate pair along trajectory `figure6`\n"
        "  streaks.csv     above-limit streaks of every pair along every trajectory (SI and mm)\n"
        "  watchdog.csv    one row per (trajectory, backend, criterion, skip policy)\n"
        "  pair_counts.csv candidate pairs after each pruning stage, beside the paper's (n-1)!\n"
        "  summary.json, tables.md   every metric, computed from the CSV files above\n"
        "  latency.csv, timing.json, timing.md   timings: they differ between runs and are kept\n"
        "                  out of the files above, so that shards merge into one run exactly\n"
        "  manifest.csv    bytes, lines and FNV-1a checksum of every file (checked by merge)\n"
        "The folder is written as <out>.tmp-<pid> and renamed into place when complete, under\n"
        "the lock <out>.capwatch-lock: a second writer exits 2, an error leaves <out> as it was, and only\n"
        "an empty folder or an earlier results folder is replaced. A write error (disk full)\n"
        "exits 1.\n"
        "Config files are INI: [section] headers, key = value, '#' comments. Every key is also a\n"
        "flag --section.key that overrides the file. Unknown keys and bad values exit 2 naming the\n"
        "file, the line and the key.\n"
        "\n"
        "  --config FILE     the experiment config (required)\n"
        "  --backend B       evaluate this one backend (sets experiment.backends)\n"
        "  --out DIR         output folder (sets output.dir)\n"
        "  --threads N       worker threads (default 1); results do not depend on N, timings are\n"
        "                    always measured on one thread after the sweeps\n"
        "  --shard i/N       evaluate only items k with k % N == i; `capwatch merge` combines shards\n"
        "  --force           write results estimated above the limit output_bytes\n"
        "\n"
        "Every number is checked against a named limit before anything runs (docs/experiments.md,\n"
        "\"Limits\"); so is the estimated size of the results.\n"
        "\n"
        "keys (section.key = default: meaning):\n";
  for (const ConfigKey& k : experiment_config_keys()) {
    os << "  " << k.name << " = " << k.default_value << "\n      " << k.help << "\n";
  }
  return os.str();
}

namespace {

// The command line holds the general flags and every config key as --section.key.
po::variables_map parse_command_line(const std::vector<std::string>& args) {
  po::options_description desc("options");
  desc.add_options()("help,h", "")("config", po::value<std::string>(), "")(
      "backend", po::value<std::string>(), "")("out", po::value<std::string>(), "")(
      "threads", po::value<std::string>(), "")("shard", po::value<std::string>(), "")(
      "force", "");
  for (const ConfigKey& k : experiment_config_keys()) {
    desc.add_options()(k.name, po::value<std::string>(), k.help);
  }
  // Plain arguments are collected and refused by name; flags are spelt in full (no guessing of
  // --experiment.nam for --experiment.name).
  desc.add_options()("capwatch-positional", po::value<std::vector<std::string>>()->multitoken(),
                     "");
  po::positional_options_description positional;
  positional.add("capwatch-positional", -1);
  po::variables_map cmdline;
  check_command_line(args);
  try {
    po::store(po::command_line_parser(args)
                  .options(desc)
                  .positional(positional)
                  .style(command_line_style())
                  .run(),
              cmdline);
  } catch (const po::error& e) {
    throw_options_error(e.what());
  }
  if (cmdline.count("capwatch-positional")) {
    throw_unexpected_argument(cmdline["capwatch-positional"].as<std::vector<std::string>>().front());
  }
  return cmdline;
}

// --out and --backend are short names of two keys; each conflicts with its long form.
void apply_short_flags(po::variables_map& cmdline) {
  for (const auto& [flag, key] : kShortFlags) {
    if (!cmdline.count(flag)) continue;
    if (cmdline.count(key)) {
      throw InputError("--" + flag, "give --" + flag + " or --" + key + ", not both");
    }
    cmdline.insert({key, cmdline[flag]});
  }
}

void resolve_experiment(const Resolver& r, const std::vector<std::string>& known_backends,
                        ExperimentConfig& c) {
  c.name = r.text("experiment.name");
  if (c.name.empty()) r.fail("experiment.name", "must not be empty");
  // The default output folder is results/<name>: a name is one folder name, so that it cannot
  // reach outside results/ ("../x", "/tmp/x") or carry control bytes into config.ini.
  const bool one_folder =
      c.name != "." && c.name != ".." && c.name.size() <= 128 &&
      std::all_of(c.name.begin(), c.name.end(), [](char ch) {
        return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.';
      });
  if (!one_folder) {
    r.fail("experiment.name", quoted_excerpt(c.name) +
                                  " is not a folder name (letters, digits, '_', '-', '.'; at most "
                                  "128)");
  }
  c.seed = r.count("experiment.seed", limits::seed);
  std::vector<std::string> backends = {"all"};
  if (r.text("experiment.backends") != "all") {
    backends = r.list("experiment.backends", &known_backends);
  }
  c.backends = backends == std::vector<std::string>{"all"} ? known_backends : backends;
  if (c.backends.empty()) r.fail("experiment.backends", "names no backend");
  c.axes.kappa_max = r.numbers("experiment.kappa_max", limits::kappa_max);
  c.kappa_max = c.axes.kappa_max.front();
}

void resolve_cell(const Resolver& r, const std::string& path, ExperimentConfig& c) {
  for (const std::string& file : r.list("cell.file", nullptr)) {
    std::string resolved = file;
    if (r.from_file("cell.file") && std::filesystem::path(file).is_relative()) {
      resolved = (std::filesystem::path(path).parent_path() / file).lexically_normal().string();
    }
    // The rows name a cell by its file's stem: two entries that are one file (by another path)
    // or two files of one stem would be run twice, or could not be told apart in the tables.
    const std::string stem = std::filesystem::path(resolved).stem().string();
    for (const std::string& other : c.axes.cell_files) {
      std::error_code ec;
      if (std::filesystem::equivalent(other, resolved, ec) ||
          std::filesystem::path(other).lexically_normal() ==
              std::filesystem::path(resolved).lexically_normal()) {
        r.fail("cell.file", quoted_excerpt(file) + " is listed twice (as " +
                                quoted_excerpt(other) + ")");
      }
      if (std::filesystem::path(other).stem().string() == stem) {
        r.fail("cell.file", quoted_excerpt(file) + " and " + quoted_excerpt(other) +
                                " have one name, '" + stem +
                                "', which the rows name a cell by: rename one");
      }
    }
    c.axes.cell_files.push_back(resolved);
  }
  c.cell_file = c.axes.cell_files.empty() ? std::string() : c.axes.cell_files.front();
  if (c.axes.cell_files.empty()) c.axes.cell_files.push_back("");
  c.candidates = r.choice("cell.candidates", kCandidateStages);
  c.scope = r.choice("cell.scope", {"between_robots", "all"});
  c.reach_margin_m = r.number("cell.reach_margin_m", limits::distance);
  c.never_close_samples = r.count("cell.never_close_samples", limits::samples);
  c.never_close_margin_m = r.number("cell.never_close_margin_m", limits::distance);
  if (c.candidates == "never_close" && c.never_close_samples == 0) {
    r.fail("cell.never_close_samples", "must be at least 1 when cell.candidates = never_close");
  }
}

// The pair sets, the random configurations and the grid.
void resolve_sweeps(const Resolver& r, const std::vector<std::string>& known_backends,
                    ExperimentConfig& c) {
  c.pair_sets = r.list("pairs.sets", &pair_set_names());
  c.pairs_per_set = r.count("pairs.count", limits::sweep_count);
  c.pairs_exclude = r.list("pairs.exclude_backends", &known_backends);
  c.configurations = r.count("configurations.count", limits::sweep_count);
  c.grid_joints = r.list("grid.joints", nullptr);
  c.grid_steps = r.count("grid.steps", limits::grid_steps);
  const double points = c.grid_points();
  if (points > limits::grid_points.max) {
    r.fail("grid.steps", std::to_string(c.grid_steps) + " steps over " +
                             std::to_string(c.grid_joints.size()) + " joints give " +
                             limit_number_text(points) +
                             " grid points, outside the limit grid_points = " +
                             range_text(limits::grid_points));
  }
  const std::string base = r.text("grid.base");
  // A grid the command line switched off (--grid.joints "", the documented way) leaves the file's
  // base without a use, which is no error.
  const bool grid_switched_off = r.on_command_line("grid.joints") && !r.on_command_line("grid.base");
  if (!base.empty() && c.grid_joints.empty() && !grid_switched_off) {
    // The base is checked against the cell's limits with the grid (setup_grid); without a grid it
    // would be neither used nor checked, and config.ini dropped it.
    r.fail("grid.base", "has no effect without grid.joints");
  }
  if (!base.empty()) {
    try {
      c.grid_base_rad = parse_double_list(base, r.where("grid.base"));
    } catch (const InputError&) {
      r.fail("grid.base", quoted_excerpt(base) + " is not a comma-separated list of numbers");
    }
  }
}

void resolve_trajectories(const Resolver& r, ExperimentConfig& c) {
  c.trajectories = r.count("trajectories.count", limits::trajectory_count);
  c.duration_s = r.number("trajectories.duration_s", limits::duration);
  c.axes.period_s = r.numbers("trajectories.period_s", limits::period);
  c.period_s = c.axes.period_s.front();
  for (const double period : c.axes.period_s) {
    try {
      trajectory_sample_count(c.duration_s, period, {});
    } catch (const InputError& e) {
      // The sample count is duration over period: the key the user gave is the one to fix.
      r.fail(r.given_of("trajectories.duration_s", "trajectories.period_s"), e.what());
    }
  }
  c.slowest_factor = r.number("trajectories.slowest_factor", limits::slowest_factor);
  c.acceleration_per_s = r.number("trajectories.acceleration_per_s", limits::scale);
  c.speed_scale = r.number("trajectories.speed_scale", limits::scale);
  c.axes.shared_bias = r.numbers("trajectories.shared_bias", limits::fraction);
  c.shared_bias = c.axes.shared_bias.front();
  c.shared_reach_m = r.number("trajectories.shared_reach_m", limits::reach);
  // true and false too: Python's run_experiment sends a bool so, which no number key reads.
  const std::string checked = r.choice("trajectories.checked", {"0", "1", "false", "true"});
  c.checked_trajectories = checked == "1" || checked == "true";
  c.figure6_trajectory = r.count("trajectories.figure6", limits::trajectory_count);
  if (c.trajectories > 0 && c.figure6_trajectory >= c.trajectories) {
    r.fail("trajectories.figure6", "must be below trajectories.count = " +
                                       std::to_string(c.trajectories));
  }
}

void resolve_watchdog(const Resolver& r, const std::vector<std::string>& known_backends,
                      ExperimentConfig& c) {
  c.watchdog_backends = r.list("watchdog.backends", &known_backends);
  c.criteria = r.list("watchdog.criteria", nullptr);
  for (const auto& s : c.criteria) {
    if (!criterion_from_string(s)) {
      r.fail("watchdog.criteria",
             "unknown criterion " + quoted_excerpt(s) + " (known: paper, bound)");
    }
  }
  c.skip_policies = r.list("watchdog.skip_policies", nullptr);
  for (const auto& s : c.skip_policies) {
    if (!skip_policy_from_string(s)) {
      r.fail("watchdog.skip_policies",
             "unknown policy " + quoted_excerpt(s) + " (known: previous, fallback, stop)");
    }
  }
  c.response_time_s = r.number("watchdog.response_time_s", limits::response_time);
  c.axes.safety_m = r.numbers("watchdog.safety_m", limits::distance);
  c.safety_m = c.axes.safety_m.front();
  c.ground_truth_substeps =
      static_cast<int>(r.count("watchdog.ground_truth_substeps", limits::substeps));
  c.false_stop_window_s = r.number("watchdog.false_stop_window_s", limits::time_window, true);
  c.braking_deceleration_per_s = r.number("watchdog.braking_deceleration_per_s", limits::scale);
}

// A sample more than t_r after the previous one has stale history (CellWatchdog): with such a
// period every cycle of the watchdog sweep would be STOP no_history. Refused, not run.
void check_periods(const Resolver& r, const ExperimentConfig& c) {
  if (c.trajectories > 0 && c.metric_watchdog) {
    for (const double period : c.axes.period_s) {
      if (stale_history(period, c.response_time_s)) {
        r.fail(r.given_of("trajectories.period_s", "watchdog.response_time_s"),
               "period " + format_double(period) + " s is longer than the response time " +
                   format_double(c.response_time_s) +
                   " s: every cycle would have stale history (docs/watchdog.md, the cell cycle)");
      }
    }
  }
}

// The trajectory sweep's replays, as a double (the product of the axes can overflow a size_t),
// against their limit before any list of them is allocated.
void check_trajectory_runs(const Resolver& r, const ExperimentConfig& c) {
  auto at_least_one = [](std::size_t n) { return static_cast<double>(std::max<std::size_t>(n, 1)); };
  const double runs =
      static_cast<double>(c.trajectories) * static_cast<double>(c.axes.cell_files.size()) *
      static_cast<double>(c.axes.period_s.size()) * static_cast<double>(c.axes.shared_bias.size()) *
      static_cast<double>(c.axes.kappa_max.size()) * static_cast<double>(c.axes.safety_m.size()) *
      at_least_one(c.watchdog_backends.size()) * at_least_one(c.criteria.size()) *
      at_least_one(c.skip_policies.size());
  if (runs > limits::trajectory_runs.max) {
    r.fail("trajectories.count",
           std::to_string(c.trajectories) + " trajectories over the axes of the trajectory sweep "
           "give " + limit_number_text(runs) + " replays, outside the limit trajectory_runs = " +
               range_text(limits::trajectory_runs));
  }
}

// The metrics and the latency series; the watchdog metric needs the watchdog section resolved.
void resolve_metrics(const Resolver& r, ExperimentConfig& c) {
  const auto metrics = r.list("metrics.names", &kMetrics);
  // A run without a metric computes every sweep and reports nothing.
  if (metrics.empty()) {
    std::string known;
    for (const auto& m : kMetrics) known += (known.empty() ? "" : ", ") + m;
    r.fail("metrics.names", "no metric named: a run would compute its sweeps and report nothing (known: " +
                                known + ")");
  }
  auto has = [&](const char* m) { return std::find(metrics.begin(), metrics.end(), m) != metrics.end(); };
  c.metric_accuracy = has("accuracy");
  c.metric_conditioning = has("conditioning");
  c.metric_watchdog = has("watchdog");
  c.metric_latency = has("latency");
  c.tolerance_m = r.number("metrics.tolerance_m", limits::tolerance);
  if (c.metric_watchdog && c.trajectories > 0) {
    // The key that is empty, at its own line.
    for (const auto& [key, values] :
         {std::pair<const char*, const std::vector<std::string>*>{"watchdog.backends",
                                                                  &c.watchdog_backends},
          {"watchdog.criteria", &c.criteria},
          {"watchdog.skip_policies", &c.skip_policies}}) {
      if (values->empty()) {
        r.fail(key, "is empty; the watchdog metric needs backends, criteria and skip policies");
      }
    }
  }

  c.latency_pairs = r.count("latency.pairs", limits::sweep_count);
  c.latency_cycles = r.count("latency.cycles", limits::sweep_count);
  c.latency_warmup = r.count("latency.warmup", limits::sweep_count);
}

// The config as it was resolved, in the INI dialect it was read in, so that a run can be repeated
// from its output folder.
std::string resolved_config_text(const Resolver& r, const ExperimentConfig& c) {
  std::ostringstream text;
  std::string section;
  for (const ConfigKey& k : experiment_config_keys()) {
    const std::string name = k.name;
    if (name == "output.dir") continue;
    const std::size_t dot = name.find('.');
    if (name.substr(0, dot) != section) {
      section = name.substr(0, dot);
      text << (text.tellp() > 0 ? "\n" : "") << "[" << section << "]\n";
    }
    std::string value = r.text(name);
    if (name == "experiment.backends") {  // "all" depends on the build: record what it meant
      value.clear();
      for (const auto& b : c.backends) value += (value.empty() ? "" : ",") + b;
    }
    // true and false are recorded as the 1 and 0 they mean, so that a run given either (Python
    // sends a bool as true/false) has the config.ini and summary of the other.
    if (name == "trajectories.checked") value = c.checked_trajectories ? "1" : "0";
    // A value the file would read back as another (a path with " #" in it): the run could not be
    // repeated from its folder.
    const std::string problem = ini_value_problem(value);
    if (!problem.empty()) r.fail(name, problem);
    text << name.substr(dot + 1) << " = " << value << "\n";
  }
  return text.str();
}

// --threads and --shard are not config keys: results do not depend on them.
RunSettings parse_run_settings(const po::variables_map& cmdline) {
  RunSettings run;
  run.force = cmdline.count("force") > 0;
  if (cmdline.count("threads")) {
    run.threads = static_cast<std::size_t>(
        parse_limited_integer(cmdline["threads"].as<std::string>(), limits::threads,
                              {"--threads", 0, ""}));
  }
  if (cmdline.count("shard")) {
    const std::string t = cmdline["shard"].as<std::string>();
    const auto parts = split(t, '/');
    if (parts.size() != 2) throw InputError("--shard", "expected i/N, got " + quoted_excerpt(t));
    run.shard_count =
        static_cast<std::size_t>(parse_limited_integer(parts[1], limits::shards,
                                                       {"--shard", 0, ""}));
    run.shard_index =
        static_cast<std::size_t>(parse_limited_integer(parts[0], limits::shard_index,
                                                       {"--shard", 0, ""}));
    if (run.shard_index >= run.shard_count) {
      throw InputError("--shard", "expected 0 <= i < N, got " + quoted_excerpt(t));
    }
  }
  return run;
}

}  // namespace

double estimated_output_bytes(const ExperimentConfig& c, std::size_t num_pairs) {
  // Generous bytes per row: the fixed columns, then three per backend.
  const double distance_row = 160.0 + 48.0 * static_cast<double>(c.backends.size());
  const double pairs = static_cast<double>(num_pairs);
  const double grid_points = c.grid_points();
  const double distance_rows = static_cast<double>(c.pair_sets.size() * c.pairs_per_set) +
                               (static_cast<double>(c.configurations) + grid_points) * pairs;
  const double shortest_period =
      c.axes.period_s.empty() ? c.period_s
                              : *std::min_element(c.axes.period_s.begin(), c.axes.period_s.end());
  const double samples = std::floor(c.duration_s / shortest_period) + 1.0;
  const double sets = static_cast<double>(std::max<std::size_t>(c.axes.trajectory_sets(), 1));
  const double trajectories = static_cast<double>(c.trajectories) * sets;
  const double combos = static_cast<double>(c.watchdog_backends.size() * c.criteria.size() *
                                            c.skip_policies.size() *
                                            std::max<std::size_t>(c.axes.watchdog_settings(), 1));
  // The figure-6 trajectory, once per cell.
  const double kappa_rows =
      trajectories > 0 ? samples * pairs * static_cast<double>(c.axes.cell_files.size()) : 0.0;
  // A streak row per run of cycles above the limit: at most every other cycle, in both units, per
  // kappa limit.
  const double streak_rows = trajectories * pairs * samples *
                             static_cast<double>(std::max<std::size_t>(c.axes.kappa_max.size(), 1));
  const double watchdog_rows = trajectories * combos;
  const double latency_rows = static_cast<double>(c.backends.size()) *
                              static_cast<double>(c.latency_pairs + c.latency_cycles);
  return distance_row * distance_rows + 120.0 * kappa_rows + 80.0 * streak_rows +
         300.0 * watchdog_rows + 60.0 * latency_rows;
}

ParsedExperimentArgs parse_experiment_args(const std::vector<std::string>& args,
                                           const std::vector<std::string>& known_backends,
                                           std::ostream& help_out) {
  po::variables_map cmdline = parse_command_line(args);
  ParsedExperimentArgs parsed;
  if (cmdline.count("help")) {
    help_out << experiment_usage();
    parsed.help = true;
    return parsed;
  }
  if (!cmdline.count("config")) throw InputError("--config", "required");
  const std::string path = cmdline["config"].as<std::string>();
  std::map<std::string, FileEntry> file = read_config_file(path);
  apply_short_flags(cmdline);
  const Resolver r(cmdline, path, file);

  ExperimentConfig& c = parsed.config;
  c.config_path = path;
  for (const ConfigKey& k : experiment_config_keys()) c.origin[k.name] = r.where(k.name);
  resolve_experiment(r, known_backends, c);
  resolve_cell(r, path, c);
  resolve_sweeps(r, known_backends, c);
  resolve_trajectories(r, c);
  resolve_watchdog(r, known_backends, c);
  check_trajectory_runs(r, c);
  resolve_metrics(r, c);
  check_periods(r, c);

  c.out_dir = r.text("output.dir");
  // An empty value in the config means the default; an empty --out names no folder.
  if (c.out_dir.empty() && r.on_command_line("output.dir")) {
    r.fail("output.dir", "empty folder name");
  }
  if (c.out_dir.empty()) c.out_dir = "results/" + c.name;

  const bool cell_sweep = c.configurations > 0 || !c.grid_joints.empty() || c.trajectories > 0;
  if (cell_sweep && c.cell_file.empty()) {
    r.fail(c.configurations > 0 ? "configurations.count"
           : c.trajectories > 0 ? "trajectories.count"
                                : "grid.joints",
           "needs cell.file");
  }
  c.resolved_text = resolved_config_text(r, c);
  parsed.run = parse_run_settings(cmdline);
  return parsed;
}

}  // namespace capwatch
