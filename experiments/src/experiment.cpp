// The sweeps of `capwatch experiment`. Every item (a pair of a set, a configuration, a grid point, a
// trajectory) draws its numbers from its own seed (derive_seed) and writes rows with a global row id,
// so that the output does not depend on the thread count and shards merge by row id.
#include "capwatch/experiments/experiment.hpp"

#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/paper.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/limits.hpp"
#include "capwatch/core/build_info.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/core/thread_pool.hpp"
#include "capwatch/core/pair_sets.hpp"
#include "capwatch/experiments/progress.hpp"
#include "capwatch/experiments/trajectory_generator.hpp"
#include "capwatch/watchdog/ground_truth.hpp"
#include "capwatch/watchdog/replay.hpp"
#include "capwatch/core/rng.hpp"
#include "capwatch/core/stats.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/kinematics/cell.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <optional>
#include <sstream>
#include <thread>

namespace capwatch {

namespace kin = kinematics;
namespace fs = std::filesystem;

std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream * 0x100000001B3ULL + index + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

namespace {

// Sub-streams of derive_seed, one per sweep.
enum Stream : std::uint64_t {
  kConfigurations = 1,
  kTrajectories = 3,
  kNeverClose = 4,
  kLatencyConfigurations = 5
};

constexpr double kInf = std::numeric_limits<double>::infinity();
// kappa is reported in metres (the paper's SI units) and, to show that it is not unit-free, in mm.
constexpr double kMillimetresPerMetre = 1000.0;

void write_file(const fs::path& path, const std::string& body) {
  write_file_atomic(path.string(), body, "output.dir");
}

// The paper's diagnostics of one pair, whatever the backends: its case, the infinite-line
// parameters that decide it (the paper backend's own paper_solve and paper_case_id) and its kappa in
// two units.
struct PaperView {
  int case_id = 0;  // 0: a singular system (parallel or zero length), kappa = inf
  double mu_n = DistanceResult::kNaN;
  double mu_m = DistanceResult::kNaN;
  double kappa_si = kInf;
  double kappa_mm = kInf;
};

PaperView paper_view(const Capsule& a, const Capsule& b) {
  const PaperSolve si = paper_solve(a.p0_W, a.p1_W, b.p0_W, b.p1_W);
  PaperView v;
  if (si.singular) return v;
  v.case_id = paper_case_id(si.mu_n, si.mu_m);
  v.mu_n = si.mu_n;
  v.mu_m = si.mu_m;
  v.kappa_si = std::fmax(si.kappa_n, si.kappa_m);
  const PaperSolve mm = paper_solve(a.p0_W, a.p1_W, b.p0_W, b.p1_W, kMillimetresPerMetre);
  v.kappa_mm = mm.singular ? kInf : std::fmax(mm.kappa_n, mm.kappa_m);
  return v;
}

// The per-thread state: one instance of every backend (DistanceBackend is not thread safe), one cell.
struct Worker {
  std::vector<std::unique_ptr<DistanceBackend>> backends;
  std::vector<bool> skip_on_pairs;  // pairs.exclude_backends, per backend
  std::unique_ptr<DistanceBackend> reference;
  const kin::Cell* cell = nullptr;  // the shared, immutable cell of the setup
  kin::CellState fk_state;
  std::vector<Capsule> capsules;
};

struct CellSetup {
  std::optional<kin::Cell> cell;
  std::string label;             // the cell file's stem: the cell column of the trajectory files
  std::vector<PairIndex> pairs;  // tested by the sweeps
  std::vector<PairIndex> judged_pairs;  // the ground truth's (kinematics::judged_pairs)
  std::vector<std::string> pair_names;
  std::vector<std::size_t> grid_joints;  // cell joint indices
  std::vector<double> grid_base;
  std::size_t grid_points = 0;
  std::string pair_counts_csv;
  std::string note;  // the watched pairs leave out pairs that can touch or come within S
};

void random_configuration(const kin::Cell& cell, Rng& rng, std::span<double> q) {
  for (std::size_t j = 0; j < q.size(); ++j) {
    q[j] = rng.uniform(kin::sampling_lower(cell.lower_limits()[j]),
                       kin::sampling_upper(cell.upper_limits()[j]));
  }
}

// The tested pairs and pair_counts.csv: each pruning stage in turn, beside the paper's count.
void choose_pairs(const ExperimentConfig& c, const Registry& registry, const kin::Cell& cell,
                  CellSetup& s) {
  const std::size_t n = cell.num_components();
  std::ostringstream counts;
  counts << "stage,pairs,note\n";
  double factorial = 1.0;
  for (std::size_t i = 2; i + 1 <= n; ++i) factorial *= static_cast<double>(i);
  counts << "paper_claim," << format_double(factorial) << ",(n-1)! for n = " << n
         << " components\n";
  std::vector<PairIndex> pairs = kin::all_pairs(n);
  counts << "all," << pairs.size() << ",n(n-1)/2\n";
  std::vector<PairIndex> chosen = pairs;
  pairs = kin::without_adjacent(cell, pairs);
  counts << "non_adjacent," << pairs.size() << ",pairs that share a joint removed\n";
  if (c.candidates == "non_adjacent") chosen = pairs;
  pairs = kin::without_always_overlapping(cell, pairs);
  counts << "structural," << pairs.size()
         << ",pairs of one robot that overlap in every configuration removed\n";
  if (c.candidates == "structural") chosen = pairs;
  pairs = kin::without_unreachable(cell, pairs, c.reach_margin_m);
  counts << "reachable," << pairs.size() << ",reach bounds within " << c.reach_margin_m
         << " m (conservative)\n";
  if (c.candidates == "reachable") chosen = pairs;
  if (c.never_close_samples > 0) {
    auto exact = registry.create("exact");
    Rng rng(derive_seed(c.seed, kNeverClose, 0));
    const kin::JointSampler sampler = [&](std::span<double> q) { random_configuration(cell, rng, q); };
    pairs = kin::without_never_close(cell, pairs, *exact, c.never_close_samples,
                                     c.never_close_margin_m, sampler);
    counts << "never_close," << pairs.size() << ",never within " << c.never_close_margin_m
           << " m in " << c.never_close_samples << " sampled configurations (an estimate)\n";
    if (c.candidates == "never_close") chosen = pairs;
  }
  if (c.scope == "between_robots") {
    chosen = kin::inter_robot_pairs(cell, chosen);
    counts << "between_robots," << chosen.size() << ",pairs of the " << c.candidates
           << " stage whose components belong to two different robots\n";
  }
  s.pairs = chosen;
  s.judged_pairs = kin::judged_pairs(cell, s.pairs);
  // The watchdog sweep and the cycle latency run CellWatchdog on these pairs: refuse now, naming
  // the keys, instead of in the middle of the run.
  bool nothing = false;
  const std::string problem = unwatchable_pairs(cell, s.pairs, &nothing);
  if ((c.trajectories > 0 || c.metric_latency) && !problem.empty()) {
    if (!nothing) {
      c.fail("cell.scope", "cell.candidates = " + c.candidates + " under cell.scope = " + c.scope +
                               ": " + problem);
    }
    c.fail("cell.scope", "no pairs to watch: cell.candidates = " + c.candidates +
                             " under cell.scope = " + c.scope + " leaves " +
                             std::to_string(s.pairs.size()) + " pairs (" +
                             problem.substr(std::string_view("no pairs to watch: ").size()) + ")");
  }
  s.pair_counts_csv = counts.str();
  // Pairs of two robots that can come within the largest S of the watchdog.safety_m axis (0:
  // touch) but are not watched: the sampled never_close stage can drop them, and the reachable
  // stage prunes at cell.reach_margin_m, not at S. The ground truth still judges a contact on
  // them; the note says that the watchdog cannot stop for them (printed by run_experiment).
  if (c.trajectories > 0) {
    const auto& axis = c.axes.safety_m;
    const double largest_s = axis.empty() ? 0.0 : *std::max_element(axis.begin(), axis.end());
    s.note = kin::unwatched_pairs_note(
        cell, s.pairs, "cell.candidates = " + c.candidates + " under cell.scope = " + c.scope,
        largest_s,
        "the ground truth judges a contact on one missed; cell.candidates = reachable with "
        "cell.reach_margin_m = " + limit_number_text(largest_s) + " watches them");
  }
  for (const PairIndex& p : s.pairs) {
    s.pair_names.push_back(cell.pair_name(p));
  }
}

// Grid joints are "<robot>.q<k>", k from 1 in chain order.
std::size_t grid_joint_index(const ExperimentConfig& c, const kin::Cell& cell,
                             const std::string& name) {
  const std::size_t dot = name.rfind(".q");
  std::optional<std::size_t> index;
  if (dot != std::string::npos) {
    const std::string robot = name.substr(0, dot);
    char* end = nullptr;
    const long k = std::strtol(name.c_str() + dot + 2, &end, 10);
    for (const auto& r : cell.robots()) {
      if (r.name == robot && *end == '\0' && k >= 1 &&
          static_cast<std::size_t>(k) <= r.model.chain().num_joints()) {
        index = r.first_joint + static_cast<std::size_t>(k) - 1;
      }
    }
  }
  if (!index) {
    c.fail("grid.joints", quoted_excerpt(name) + " is not a joint of the cell (<robot>.q<k>)");
  }
  return *index;
}

void setup_grid(const ExperimentConfig& c, const kin::Cell& cell, CellSetup& s) {
  for (const std::string& name : c.grid_joints) {
    s.grid_joints.push_back(grid_joint_index(c, cell, name));
  }
  if (s.grid_joints.empty()) return;
  if (!c.grid_base_rad.empty() && c.grid_base_rad.size() != cell.num_joints()) {
    c.fail("grid.base", "expected " + std::to_string(cell.num_joints()) + " values, got " +
                            std::to_string(c.grid_base_rad.size()));
  }
  s.grid_base = c.grid_base_rad;
  if (s.grid_base.empty()) {
    for (std::size_t j = 0; j < cell.num_joints(); ++j) {
      s.grid_base.push_back(0.5 * (kin::sampling_lower(cell.lower_limits()[j]) + kin::sampling_upper(cell.upper_limits()[j])));
    }
  }
  // A bad value is named at the key's own line (or its flag), with the joint it is for.
  // A value given as a flag is named at the flag (it was blamed on the config file).
  const auto where = c.origin.find("grid.base");
  const bool given = where != c.origin.end() && where->second.source != "default";
  cell.check_joint_values(s.grid_base, true, given ? where->second.source : c.config_path,
                          "grid.base", given ? where->second.line : 0);
  // Within limits::grid_points (checked with the config).
  s.grid_points = static_cast<std::size_t>(c.grid_points());
}

CellSetup setup_cell(const ExperimentConfig& c, const Registry& registry, const std::string& file,
                     bool main) {
  CellSetup s;
  if (file.empty()) return s;
  // A cell file that is not there, a folder or a device, is named at the config's key
  // ("nope.ini: cannot open file", the reader's, named neither the config nor the key).
  if (const auto problem = input_file_problem(file)) {
    c.fail("cell.file", problem->missing ? "no such file " + quoted_excerpt(file)
                                         : quoted_excerpt(file) + " " + problem->text);
  }
  s.cell.emplace(kin::Cell::load(file));
  s.label = fs::path(file).stem().string();
  choose_pairs(c, registry, *s.cell, s);
  if (main) setup_grid(c, *s.cell, s);
  return s;
}

// One setup per cell of the cell.file axis; the first is the main one (every sweep but the
// trajectories uses it, and only it has the grid).
std::vector<CellSetup> setup_cells(const ExperimentConfig& c, const Registry& registry) {
  std::vector<CellSetup> out;
  for (std::size_t i = 0; i < c.axes.cell_files.size(); ++i) {
    out.push_back(setup_cell(c, registry, c.axes.cell_files[i], i == 0));
  }
  if (out.empty()) out.emplace_back();
  return out;
}

// A trajectory task's place on the axes: its set (cell, period, bias) and its index in the set.
struct TrajectoryItem {
  std::size_t cell = 0, period = 0, bias = 0, index = 0;
};
TrajectoryItem trajectory_item(const ExperimentConfig& c, std::size_t task_index) {
  const std::size_t set = task_index / c.trajectories;
  const std::size_t nb = c.axes.shared_bias.size(), np = c.axes.period_s.size();
  return {set / (np * nb), (set / nb) % np, set % nb, task_index % c.trajectories};
}

// The columns every distance row has, then three per backend.
std::string distances_header(const std::vector<std::string>& backends) {
  std::string h = "row,sweep,group,item,pair,case,mu_n,mu_m,kappa_si,kappa_mm,reference_m";
  for (const auto& b : backends) h += "," + b + ":distance_m," + b + ":status," + b + ":clear";
  return h + "\n";
}

// One distances.csv row. clear: the backend says the capsules do not touch. For a backend with a
// separation distance that is status ok and distance > 0; for a boolean backend (libccd) it is
// !intersects(a, b, 0). Anything unanswered is not clear (DistanceBackend::intersects).
void distance_row(std::string& out, std::uint64_t row, const char* sweep, const std::string& group,
                  std::size_t item, std::size_t pair, const Capsule& a, const Capsule& b,
                  Worker& w) {
  const PaperView pv = paper_view(a, b);
  const double ref = w.reference ? w.reference->distance(a, b).distance_m : DistanceResult::kNaN;
  out += std::to_string(row) + "," + sweep + "," + group + "," + std::to_string(item) + "," +
         std::to_string(pair) + "," + std::to_string(pv.case_id) + "," + format_double(pv.mu_n) + "," +
         format_double(pv.mu_m) + "," + format_double(pv.kappa_si) +
         "," + format_double(pv.kappa_mm) + "," + format_double(ref);
  for (std::size_t i = 0; i < w.backends.size(); ++i) {
    if (std::string_view(sweep) == "pairs" && w.skip_on_pairs[i]) {
      out += ",nan,not_run,0";
      continue;
    }
    auto& backend = w.backends[i];
    const DistanceResult r = backend->distance(a, b);
    const bool clear = backend->capabilities().separation_distance ? r.ok() && r.distance_m > 0.0
                                                                   : !backend->intersects(a, b, 0.0);
    out += "," + format_double(r.distance_m) + "," + std::string(to_string(r.status)) + "," +
           (clear ? "1" : "0");
  }
  out += "\n";
}

enum class Sweep { pairs, configurations, grid, trajectory };
struct Task {
  Sweep sweep;
  std::size_t index;  // global item index within the sweep
};

struct TrajectoryOutput {
  std::string kappa_rows, streak_rows, watchdog_rows;
};

// The trajectory generator of `capwatch evaluate` (replay.hpp): shared-workspace waypoints and, when
// checked, no contact of the tested pairs at the start and none of a robot's own tested pairs along
// its motions. The tested pairs, not the whole stage: under scope between_robots the stage holds
// pairs of one robot's capsules that overlap in almost every configuration (link2-link4), and no
// start would pass.
std::uint64_t trajectory_seed(const ExperimentConfig& c, std::size_t index) {
  return derive_seed(c.seed, kTrajectories, index);
}

Trajectory make_trajectory(const ExperimentConfig& c, const kin::Cell& cell,
                           const std::vector<PairIndex>& tested, std::size_t index,
                           double period_s, double shared_bias) {
  CellMotionSettings m;
  m.options.duration_s = c.duration_s;
  m.options.period_s = period_s;
  m.options.slowest_factor = c.slowest_factor;
  m.options.speed_scale = c.speed_scale;
  m.acceleration_per_s = c.acceleration_per_s;
  m.shared_bias = shared_bias;
  m.shared_reach_m = c.shared_reach_m;
  m.checked = c.checked_trajectories;
  return generate_cell_trajectory(cell, tested, m, trajectory_seed(c, index));
}

// Row ids of the trajectory files leave room for every cycle of the longest trajectory (the
// shortest period of the axis).
std::uint64_t cycle_stride(const ExperimentConfig& c) {
  const double period = c.axes.period_s.empty()
                            ? c.period_s
                            : *std::min_element(c.axes.period_s.begin(), c.axes.period_s.end());
  return static_cast<std::uint64_t>(std::ceil(c.duration_s / period)) + 2;
}

// One trajectory of one set (cell, period, bias): its kappa series (Figure 6, the first period and
// bias of each cell only), its above-limit streaks for every kappa limit, and every watchdog on it
// for every kappa limit x safety distance, judged by both ground-truth models.
void run_trajectory(const ExperimentConfig& c, std::span<const CellSetup> setups,
                    const Registry& registry, std::size_t task_index, TrajectoryOutput& out) {
  const TrajectoryItem item = trajectory_item(c, task_index);
  const CellSetup& setup = setups[item.cell];
  const kin::Cell& cell = *setup.cell;
  const double period_s = c.axes.period_s[item.period];
  const double shared_bias = c.axes.shared_bias[item.bias];
  const std::size_t index = item.index;
  const Trajectory traj = make_trajectory(c, cell, setup.pairs, index, period_s, shared_bias);
  const std::size_t np = setup.pairs.size();
  const std::size_t cycles = traj.t_s.size();
  const std::uint64_t stride = cycle_stride(c);
  // The set's values, as the trajectory files' last columns: cell, period, bias.
  const std::string set_columns =
      setup.label + "," + format_double(period_s) + "," + format_double(shared_bias);
  kin::CellState fk_state = cell.make_state();
  std::vector<Capsule> capsules = cell.make_capsule_buffer();
  // kappa[(p * 2 + unit) * cycles + i]: pair p's kappa at cycle i, unit 0 = SI, 1 = mm.
  std::vector<double> kappa(np * 2 * cycles);
  const bool figure6 = index == c.figure6_trajectory && item.period == 0 && item.bias == 0;
  for (std::size_t i = 0; i < cycles; ++i) {
    cell.capsules_W(traj.q_rad[i], fk_state, capsules);
    for (std::size_t p = 0; p < np; ++p) {
      const PaperView pv = paper_view(capsules[setup.pairs[p].a], capsules[setup.pairs[p].b]);
      kappa[(p * 2 + 0) * cycles + i] = pv.kappa_si;
      kappa[(p * 2 + 1) * cycles + i] = pv.kappa_mm;
      if (figure6) {
        out.kappa_rows += std::to_string(item.cell * stride * np + i * np + p) + "," +
                          std::to_string(index) + "," + std::to_string(i) + "," +
                          format_double(traj.t_s[i]) + "," + setup.pair_names[p] + "," +
                          std::to_string(pv.case_id) + "," + format_double(pv.kappa_si) + "," +
                          format_double(pv.kappa_mm) + "," + setup.label + "\n";
      }
    }
  }
  const std::size_t nk = c.axes.kappa_max.size();
  std::unique_ptr<bool[]> flags(new bool[cycles]);
  for (std::size_t kj = 0; kj < nk; ++kj) {
    const double limit = c.axes.kappa_max[kj];
    for (std::size_t p = 0; p < np; ++p) {
      // A pair with a zero-length link (the flange-point link 6) has a singular system in every
      // cycle: its streaks are the whole trajectory whatever the limit, and are reported apart
      // from those of the moving pairs (pair_kind).
      const bool degenerate =
          cell.zero_length(setup.pairs[p].a) || cell.zero_length(setup.pairs[p].b);
      for (std::size_t unit = 0; unit < 2; ++unit) {
        // A singular system (kappa = inf) is above every limit: the paper skips it too.
        for (std::size_t i = 0; i < cycles; ++i) {
          flags[i] = !(kappa[(p * 2 + unit) * cycles + i] <= limit);
        }
        for (const stats::Run& run : stats::runs(std::span<const bool>(flags.get(), cycles))) {
          const std::uint64_t row =
              (((task_index * nk + kj) * np + p) * 2 + unit) * stride + run.start;
          out.streak_rows += std::to_string(row) + "," + std::to_string(index) + "," +
                             setup.pair_names[p] + "," + (unit == 0 ? "si" : "mm") + "," +
                             std::to_string(run.start) + "," + std::to_string(run.length) + "," +
                             std::to_string(cycles) + "," + set_columns + "," +
                             format_double(limit) + "," + (degenerate ? "degenerate" : "moving") + "\n";
        }
      }
    }
  }
  if (!c.metric_watchdog) return;
  TrajectoryTruth truth(cell, setup.judged_pairs, traj, c.ground_truth_substeps,
                        BrakingModel{c.response_time_s, c.braking_deceleration_per_s});
  const std::optional<double>& contact = truth.first_contact_t_s;
  std::uint64_t row = task_index * watchdog_rows_per_trajectory(c);
  auto opt = [](const std::optional<double>& v) { return v ? format_double(*v) : std::string("nan"); };
  for (const double kappa_max : c.axes.kappa_max) {
    for (const double safety_m : c.axes.safety_m) {
      for (const std::string& backend : c.watchdog_backends) {
        for (const std::string& criterion : c.criteria) {
          for (const std::string& policy : c.skip_policies) {
            ReplayOptions o;
            o.backend = backend;
            o.backend_options.kappa_max = kappa_max;
            o.watchdog.response_time_s = c.response_time_s;
            o.watchdog.safety_m = safety_m;
            o.watchdog.criterion = *criterion_from_string(criterion);
            o.watchdog.skip_policy = *skip_policy_from_string(policy);
            o.false_stop_window_s = c.false_stop_window_s;
            o.ground_truth_substeps = c.ground_truth_substeps;
            o.braking_deceleration_per_s = c.braking_deceleration_per_s;
            const ReplaySummary s = replay(cell, setup.pairs, traj, o, registry,
                                           std::optional<std::optional<double>>(contact),
                                           &*truth.braking)
                                        .summary;
            out.watchdog_rows +=
                std::to_string(row++) + "," + std::to_string(index) + "," + backend + "," +
                criterion + "," + policy + "," + std::to_string(s.cycles) + "," +
                opt(s.first_contact_t_s) + "," + opt(s.first_stop_t_s) + "," +
                format_double(s.lead_time_s) + "," + std::string(to_string(s.outcome)) + "," +
                (judged_flag(s.stopped_in_time) ? "1" : "0") + "," +
                (judged_flag(s.false_stop) ? "1" : "0") + "," +
                (s.first_stop_reason.empty() ? "-" : s.first_stop_reason) + "," +
                (s.first_stop_pair.empty() ? "-" : s.first_stop_pair) + "," +
                std::to_string(s.stop_cycles) + "," + std::to_string(s.skipped_pair_cycles) + "," +
                std::to_string(s.escalated_pair_cycles) + "," +
                std::to_string(s.longest_skip_streak) + "," + set_columns + "," +
                format_double(kappa_max) + "," + format_double(safety_m) + "," +
                std::string(to_string(s.braking_outcome)) + "," +
                format_double(s.braking_rest_t_s) + "," + format_double(s.braking_contact_t_s) +
                "\n";
          }
        }
      }
    }
  }
}

// Row ids of latency.csv are global (group, backend, sample) so that the shards' rows merge by id.
struct LatencyLayout {
  std::uint64_t per_series = 0;
  std::uint64_t series_per_group = 0;
  const RunSettings& run;
  bool in_shard(std::size_t k) const { return capwatch::in_shard(k, run.shard_index, run.shard_count); }
};

using PairGroup = std::pair<std::string, std::vector<CapsulePair>>;

// The pair sets, then the cell's candidate pairs in random configurations.
std::vector<PairGroup> latency_pair_groups(const ExperimentConfig& c, const CellSetup& setup) {
  std::vector<PairGroup> groups;
  for (const auto& set : c.pair_sets) groups.emplace_back(set, pair_set(set, c.latency_pairs, c.seed));
  if (setup.cell && !setup.pairs.empty()) {
    const kin::Cell& cell = *setup.cell;
    kin::CellState fk_state = cell.make_state();
    std::vector<Capsule> caps = cell.make_capsule_buffer();
    std::vector<double> q(cell.num_joints());
    std::vector<CapsulePair> pairs;
    for (std::size_t k = 0; pairs.size() < c.latency_pairs; ++k) {
      Rng rng(derive_seed(c.seed, kLatencyConfigurations, k));
      random_configuration(cell, rng, q);
      cell.capsules_W(q, fk_state, caps);
      for (const PairIndex& p : setup.pairs) {
        if (pairs.size() < c.latency_pairs) pairs.push_back({caps[p.a], caps[p.b]});
      }
    }
    groups.emplace_back("cell", std::move(pairs));
  }
  return groups;
}

// One call per pair of every group: first the clock alone, then every backend.
void time_pair_groups(const ExperimentConfig& c, const Registry& registry,
                      const std::vector<PairGroup>& groups, const LatencyLayout& layout,
                      std::ostringstream& rows, Progress& progress, volatile double& sink) {
  using clock = std::chrono::steady_clock;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const auto& [group, pairs] = groups[g];
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      if (!layout.in_shard(k)) continue;
      const auto t0 = clock::now();
      const auto t1 = clock::now();
      rows << (g * layout.series_per_group) * layout.per_series + k << ",timer,-," << group << ","
           << k << "," << std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count()
           << "\n";
    }
    progress.add(pairs.size());
    for (std::size_t b = 0; b < c.backends.size(); ++b) {
      const std::string& name = c.backends[b];
      const bool excluded = std::find(c.pairs_exclude.begin(), c.pairs_exclude.end(), name) !=
                            c.pairs_exclude.end();
      if (excluded && group != "cell") continue;
      BackendOptions options;
      options.kappa_max = c.kappa_max;
      auto backend = registry.create(name, options);
      // A boolean backend is timed on the query it answers.
      const bool boolean = !backend->capabilities().separation_distance;
      auto call = [&](const CapsulePair& p) {
        sink = boolean ? static_cast<double>(backend->intersects(p.a, p.b, 0.0))
                       : backend->distance(p.a, p.b).distance_m;
      };
      for (std::size_t k = 0; k < std::min(c.latency_warmup, pairs.size()); ++k) call(pairs[k]);
      for (std::size_t k = 0; k < pairs.size(); ++k) {
        if (!layout.in_shard(k)) continue;
        const auto t0 = clock::now();
        call(pairs[k]);
        const auto t1 = clock::now();
        rows << (g * layout.series_per_group + b + 1) * layout.per_series + k << ","
             << (boolean ? "intersects" : "distance") << "," << name << "," << group
             << "," << k << "," << std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count()
             << "\n";
      }
      progress.add(pairs.size());
    }
  }
}

// Watchdog cycles: FK of every joint + every candidate pair + eq. (3), the paper's criterion and
// skip policy, along trajectory 0. Cycles run in order on every shard (the watchdog keeps
// history); a shard times its own cycles only. first_series: the series after the pair groups'.
void time_cycles(const ExperimentConfig& c, const CellSetup& setup, const Registry& registry,
                 std::uint64_t first_series, const LatencyLayout& layout, std::ostringstream& rows,
                 volatile double& sink) {
  using clock = std::chrono::steady_clock;
  const kin::Cell& cell = *setup.cell;
  const Trajectory traj = make_trajectory(c, cell, setup.pairs, 0, c.period_s, c.shared_bias);
  for (std::size_t b = 0; b < c.backends.size(); ++b) {
    const std::string& name = c.backends[b];
    CellWatchdogOptions wo;
    wo.backend = name;
    wo.backend_options.kappa_max = c.kappa_max;
    wo.watchdog.response_time_s = c.response_time_s;
    wo.watchdog.safety_m = c.safety_m;
    CellWatchdog watchdog(cell, setup.pairs, wo, registry);
    const std::size_t total_cycles = c.latency_warmup + c.latency_cycles;
    std::size_t i = 0;
    for (std::size_t k = 0; k < total_cycles; ++k) {
      if (i == 0) {  // (re)start the trajectory: the first sample primes, untimed
        watchdog.reset();
        watchdog.step(traj.t_s[0], traj.q_rad[0]);
        i = 1;
      }
      const auto t0 = clock::now();
      const CellVerdict& v = watchdog.step(traj.t_s[i], traj.q_rad[i]);
      const auto t1 = clock::now();
      sink = v.verdict.margin_m;
      i = i + 1 == traj.t_s.size() ? 0 : i + 1;
      if (k < c.latency_warmup || !layout.in_shard(k - c.latency_warmup)) continue;
      rows << (first_series + b) * layout.per_series + (k - c.latency_warmup) << ",cycle," << name
           << ",cell," << k - c.latency_warmup << ","
           << std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count() << "\n";
    }
  }
}

// Latency, on the calling thread after the sweeps (nothing else of ours competes for the core).
// Each call is timed on its own with steady_clock; the clock's own cost is measured the same way
// (the "timer" rows) so that a reader can subtract it.
std::string measure_latency(const ExperimentConfig& c, const RunSettings& run, const CellSetup& setup,
                            const Registry& registry, ExperimentIo io) {
  std::ostringstream rows;
  rows << "row,kind,backend,group,sample,ns\n";
  const LatencyLayout layout{std::max(c.latency_pairs, c.latency_cycles), c.backends.size() + 1,
                             run};
  volatile double sink = 0.0;
  const std::vector<PairGroup> groups = latency_pair_groups(c, setup);
  std::size_t total = 0;
  for (const auto& g : groups) total += g.second.size() * (c.backends.size() + 1);
  Progress progress(io.err, io.err_is_terminal, "latency", total, io.cancel);
  time_pair_groups(c, registry, groups, layout, rows, progress, sink);
  if (setup.cell && c.latency_cycles > 0 && !setup.pairs.empty()) {
    time_cycles(c, setup, registry, groups.size() * layout.series_per_group, layout, rows, sink);
  }
  progress.finish();
  (void)sink;
  return rows.str();
}

std::string hostname() {
  char buf[256] = {};
  return gethostname(buf, sizeof buf - 1) == 0 ? buf : "unknown";
}

std::vector<Task> shard_tasks(const ExperimentConfig& c, const RunSettings& run,
                              const CellSetup& setup) {
  auto in_shard = [&](std::size_t k) { return capwatch::in_shard(k, run.shard_index, run.shard_count); };
  std::vector<Task> tasks;
  // Trajectories first: they are the longest items, and a pool balances best when they start early.
  for (std::size_t k = 0; k < c.trajectories * c.axes.trajectory_sets(); ++k) {
    if (in_shard(k)) tasks.push_back({Sweep::trajectory, k});
  }
  for (std::size_t k = 0; k < c.pair_sets.size() * c.pairs_per_set; ++k) {
    if (in_shard(k)) tasks.push_back({Sweep::pairs, k});
  }
  for (std::size_t k = 0; k < c.configurations; ++k) {
    if (in_shard(k)) tasks.push_back({Sweep::configurations, k});
  }
  for (std::size_t k = 0; k < setup.grid_points; ++k) {
    if (in_shard(k)) tasks.push_back({Sweep::grid, k});
  }
  return tasks;
}

Worker make_worker(const ExperimentConfig& c, const CellSetup& setup, const Registry& registry) {
  Worker w;
  BackendOptions options;
  options.kappa_max = c.kappa_max;
  for (const auto& name : c.backends) {
    w.backends.push_back(registry.create(name, options));
    w.skip_on_pairs.push_back(std::find(c.pairs_exclude.begin(), c.pairs_exclude.end(), name) !=
                              c.pairs_exclude.end());
  }
  if (c.metric_accuracy) w.reference = registry.create("reference");
  if (setup.cell) {
    w.cell = &*setup.cell;
    w.fk_state = w.cell->make_state();
    w.capsules = w.cell->make_capsule_buffer();
  }
  return w;
}

// The rows of every item, in item order; each task writes only its own slot.
struct SweepRows {
  std::vector<std::vector<CapsulePair>> sets;  // the pair sets, drawn once
  std::vector<std::string> pair_rows, config_rows, grid_rows;
  std::vector<TrajectoryOutput> traj_out;
};

// Every candidate pair of the cell in configuration qv, under the ids of distance_row_id.
void cell_rows(const ExperimentConfig& c, const CellSetup& setup, Worker& w, const char* sweep,
               bool grid, std::size_t item, std::span<const double> qv, std::string& out) {
  const std::size_t np = setup.pairs.size();
  w.cell->capsules_W(qv, w.fk_state, w.capsules);
  for (std::size_t p = 0; p < np; ++p) {
    distance_row(out, distance_row_id(c, grid, item, p, np), sweep, setup.pair_names[p], item, p,
                 w.capsules[setup.pairs[p].a], w.capsules[setup.pairs[p].b], w);
  }
}

void run_task(const ExperimentConfig& c, std::span<const CellSetup> setups,
              const Registry& registry, Worker& w, const Task& t, SweepRows& out) {
  const CellSetup& setup = setups.front();
  switch (t.sweep) {
    case Sweep::pairs: {
      const std::size_t set = t.index / c.pairs_per_set, i = t.index % c.pairs_per_set;
      const CapsulePair& p = out.sets[set][i];
      distance_row(out.pair_rows[t.index], t.index, "pairs", c.pair_sets[set], i, 0, p.a, p.b, w);
      break;
    }
    case Sweep::configurations: {
      std::vector<double> qc(w.cell->num_joints());
      Rng rng(derive_seed(c.seed, kConfigurations, t.index));
      random_configuration(*w.cell, rng, qc);
      cell_rows(c, setup, w, "configurations", false, t.index, qc, out.config_rows[t.index]);
      break;
    }
    case Sweep::grid: {
      std::vector<double> qg = setup.grid_base;
      std::size_t rest = t.index;
      for (std::size_t d = setup.grid_joints.size(); d-- > 0;) {
        const std::size_t j = setup.grid_joints[d], step = rest % c.grid_steps;
        rest /= c.grid_steps;
        const double lo = kin::sampling_lower(w.cell->lower_limits()[j]), hi = kin::sampling_upper(w.cell->upper_limits()[j]);
        qg[j] = lo + (hi - lo) * static_cast<double>(step) / static_cast<double>(c.grid_steps - 1);
      }
      cell_rows(c, setup, w, "grid", true, t.index, qg, out.grid_rows[t.index]);
      break;
    }
    case Sweep::trajectory:
      run_trajectory(c, setups, registry, t.index, out.traj_out[t.index]);
      break;
  }
}

SweepRows run_sweeps(const ExperimentConfig& c, const RunSettings& run,
                     std::span<const CellSetup> setups, const Registry& registry, ExperimentIo io) {
  const CellSetup& setup = setups.front();
  const std::vector<Task> tasks = shard_tasks(c, run, setup);
  SweepRows out;
  for (const auto& name : c.pair_sets) out.sets.push_back(pair_set(name, c.pairs_per_set, c.seed));
  out.pair_rows.resize(c.pair_sets.size() * c.pairs_per_set);
  out.config_rows.resize(c.configurations);
  out.grid_rows.resize(setup.grid_points);
  out.traj_out.resize(c.trajectories * c.axes.trajectory_sets());
  // Progress counts distance evaluations, not items: a trajectory costs thousands of times a pair
  // row, and an ETA from items alone was off by orders of magnitude while the trajectories ran.
  // Each item's count is what it asks for: per backend (and the reference) one per pair row, one
  // per watched pair of a cell row; per trajectory, every cycle's judged pairs once per ground
  // truth substep and its watched pairs once per replayed combination (and for κ).
  const std::size_t per_row = c.backends.size() + (c.metric_accuracy ? 1 : 0);
  const std::size_t combos = c.metric_watchdog ? watchdog_rows_per_trajectory(c) : 0;
  const auto weight = [&](const Task& t) -> std::size_t {
    switch (t.sweep) {
      case Sweep::pairs:
        return per_row;
      case Sweep::configurations:
      case Sweep::grid:
        return per_row * setup.pairs.size();
      case Sweep::trajectory: {
        const TrajectoryItem item = trajectory_item(c, t.index);
        const double cycles = static_cast<double>(
            trajectory_sample_count(c.duration_s, c.axes.period_s[item.period], {"config", 0, ""}) - 1);
        // The ground truth (and its braking paths) on the judged pairs, the replays and the
        // condition numbers on the watched ones.
        const CellSetup& s = setups[item.cell];
        const std::size_t per_cycle =
            s.judged_pairs.size() * static_cast<std::size_t>(c.ground_truth_substeps) +
            s.pairs.size() * (combos + 1);
        return static_cast<std::size_t>(std::max(1.0, cycles)) * std::max<std::size_t>(1, per_cycle);
      }
    }
    return 1;
  };
  std::size_t total = 0;
  for (const Task& t : tasks) total += weight(t);
  Progress progress(io.err, io.err_is_terminal,
                    "experiment " + c.name + " (distance evaluations)", total, io.cancel);
  parallel_for(
      tasks.size(), run.threads, [&] { return make_worker(c, setup, registry); },
      [&](Worker& w, std::size_t i) { run_task(c, setups, registry, w, tasks[i], out); },
      [&](std::size_t i) { progress.add(weight(tasks[i])); });
  return out;
}

// config.ini: the resolved config under a header naming the build and the backends' libraries.
void write_config(const fs::path& dir, const ExperimentConfig& c, const Registry& registry,
                  std::span<const CellSetup> setups) {
  const BuildInfo& build = build_info();
  std::string header = "# capwatch experiment: resolved config (file, then flags)\n";
  header += "# git revision: " + build.git_revision + "\n";
  header += "# compiler: " + build.compiler + "; flags: " + build.compiler_flags + " (" + build.build_type + ")\n";
  // Every backend the run uses: the sweeps' and the watchdog metric's.
  header += "# backends:";
  const auto used = [&c](const std::string& name) {
    return std::find(c.backends.begin(), c.backends.end(), name) != c.backends.end() ||
           (c.metric_watchdog && std::find(c.watchdog_backends.begin(), c.watchdog_backends.end(),
                                           name) != c.watchdog_backends.end());
  };
  for (const BackendInfo& info : registry.list()) {
    if (used(info.name)) header += " " + info.name + " (" + info.library + " " + info.version + ");";
  }
  // The contents of every file the run read its cells from, so that shards computed on cells that
  // differ under the same path (another checkout, an edited model) have configs that differ, which
  // merge refuses. Each name as the file that refers to it writes it.
  for (const CellSetup& s : setups) {
    if (!s.cell) continue;
    header += "\n# cell " + s.label + " read:";
    for (const kin::CellInput& input : s.cell->input_files()) {
      header += "\n#   " + input.name + ": " + input.fingerprint;
    }
  }
  write_file(dir / "config.ini", header + "\n" + c.resolved_text);
}

void write_sweep_files(const fs::path& dir, const ExperimentConfig& c, const CellSetup& setup,
                       const SweepRows& out) {
  std::string distances = distances_header(c.backends);
  for (const auto* rows : {&out.pair_rows, &out.config_rows, &out.grid_rows}) {
    for (const auto& r : *rows) distances += r;
  }
  write_file(dir / "distances.csv", distances);
  std::string kappa = "row,trajectory,cycle,t_s,pair,case,kappa_si,kappa_mm,cell\n";
  std::string streaks =
      "row,trajectory,pair,unit,start,length,cycles,cell,period_s,shared_bias,kappa_max,"
      "pair_kind\n";
  std::string watchdog =
      "row,trajectory,backend,criterion,skip_policy,cycles,first_contact_t_s,first_stop_t_s,"
      "lead_time_s,outcome,stopped_in_time,false_stop,first_stop_reason,first_stop_pair,stop_cycles,"
      "skipped_pair_cycles,escalated_pair_cycles,longest_skip_streak,cell,period_s,shared_bias,"
      "kappa_max,safety_m,braking_outcome,braking_rest_t_s,braking_contact_t_s\n";
  for (const auto& t : out.traj_out) {
    kappa += t.kappa_rows;
    streaks += t.streak_rows;
    watchdog += t.watchdog_rows;
  }
  write_file(dir / "kappa_trajectory.csv", kappa);
  write_file(dir / "streaks.csv", streaks);
  write_file(dir / "watchdog.csv", watchdog);
  write_file(dir / "pair_counts.csv", setup.pair_counts_csv.empty() ? "stage,pairs,note\n"
                                                                    : setup.pair_counts_csv);
}

}  // namespace

std::uint64_t distance_row_id(const ExperimentConfig& c, bool grid, std::uint64_t item,
                              std::uint64_t pair, std::uint64_t pairs) {
  const std::uint64_t offset =
      c.pair_sets.size() * c.pairs_per_set + (grid ? c.configurations * pairs : 0);
  return offset + item * pairs + pair;
}

std::uint64_t watchdog_rows_per_trajectory(const ExperimentConfig& c) {
  return c.axes.watchdog_settings() * c.watchdog_backends.size() * c.criteria.size() *
         c.skip_policies.size();
}

const std::vector<std::string>& experiment_file_names() {
  static const std::vector<std::string> names{
      "config.ini",  "distances.csv", "kappa_trajectory.csv", "latency.csv",
      "pair_counts.csv", "run.txt", "streaks.csv", "summary.json",
      "tables.md",   "timing.json",   "timing.md",            "watchdog.csv"};
  return names;
}

void run_experiment(const ExperimentConfig& c, const RunSettings& run, const Registry& registry,
                    ExperimentIo io) {
  const auto start = std::chrono::steady_clock::now();
  // Unguarded, a backend that aborts on some adversarial pairs would take the run down (and leave
  // its folder locked): refused before anything is written.
  if (!c.pair_sets.empty() && c.pairs_per_set > 0) {
    for (const std::string& name : c.backends) {
      const std::string& why = registry.info(name).aborts_on_pair_sets;
      if (why.empty() || std::find(c.pairs_exclude.begin(), c.pairs_exclude.end(), name) !=
                             c.pairs_exclude.end()) {
        continue;
      }
      c.fail("pairs.exclude_backends",
             name + " aborts the process on some of the pair sets (" + why +
                 "): list it here, or leave the pair sets out (pairs.count = 0)");
    }
  }
  // The folder first: a second writer of the same folder is refused before any work.
  OutputFolder folder(c.out_dir, "output.dir", experiment_file_names());
  const std::vector<CellSetup> setups = setup_cells(c, registry);
  for (const CellSetup& s : setups) {
    if (!s.note.empty()) io.err << "capwatch experiment: note: " << s.label << ": " << s.note << "\n";
  }
  const CellSetup& setup = setups.front();
  std::size_t most_pairs = 0;
  for (const CellSetup& s : setups) most_pairs = std::max(most_pairs, s.pairs.size());
  check_output_size(estimated_output_bytes(c, most_pairs), run.force, "output.dir");
  const fs::path dir(folder.path());

  const SweepRows rows = run_sweeps(c, run, setups, registry, io);
  const double sweep_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  write_config(dir, c, registry, setups);
  write_sweep_files(dir, c, setup, rows);

  const std::string latency = c.metric_latency ? measure_latency(c, run, setup, registry, io)
                                               : std::string("row,kind,backend,group,sample,ns\n");
  write_file(dir / "latency.csv", latency);
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::ostringstream run_txt;
  run_txt << "shard = " << run.shard_index << "/" << run.shard_count << "\nthreads = " << run.threads
          << "\nhost = " << hostname() << "\nsweep_s = " << format_double(sweep_s)
          << "\ntotal_s = " << format_double(total_s)
          << "\ngit_revision = " << build_info().git_revision << "\n";
  write_file(dir / "run.txt", run_txt.str());

  write_reports(folder.path(), registry);
  write_timing(folder.path());
  folder.commit();
}

ExperimentTrajectory experiment_trajectory(const ExperimentConfig& c, const Registry& registry,
                                           std::size_t index, const std::string& index_where) {
  if (c.trajectories == 0) {
    c.fail("trajectories.count", "the experiment " + quoted_excerpt(c.name) +
                                     " has no trajectories (trajectories.count = 0)");
  }
  if (index >= c.trajectories) {
    throw InputError(index_where, std::to_string(index) + " is not a trajectory of the experiment " +
                                      quoted_excerpt(c.name) + ": trajectories.count = " +
                                      std::to_string(c.trajectories) + " (indices 0 to " +
                                      std::to_string(c.trajectories - 1) + ")");
  }
  // The set of the first values, as trajectory_item numbers it: cell 0, period 0, bias 0.
  const CellSetup setup = setup_cell(c, registry, c.axes.cell_files.front(), false);
  ExperimentTrajectory out;
  out.cell_file = c.axes.cell_files.front();
  out.watched_pairs = setup.pairs.size();
  out.period_s = c.axes.period_s.front();
  out.shared_bias = c.axes.shared_bias.front();
  out.seed = trajectory_seed(c, index);
  out.trajectory =
      make_trajectory(c, *setup.cell, setup.pairs, index, out.period_s, out.shared_bias);
  return out;
}

}  // namespace capwatch
