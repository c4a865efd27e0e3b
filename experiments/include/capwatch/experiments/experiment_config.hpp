#pragma once
// Experiment configs: INI files read with Boost.Program_options, every key also a flag
// (--section.key) that overrides the file. Every value is checked here, before anything runs, and a
// bad one is an InputError naming the file, the line and the key (or the flag).

#include "capwatch/core/parse.hpp"

#include <cmath>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

namespace capwatch {

/// One config key: section.key, its default (as text) and its help line.
struct ConfigKey {
  const char* name;  ///< "section.key"; the flag is "--section.key"
  const char* default_value;
  const char* help;
};
/// Every key, in the order `capwatch experiment --help`, the README and the recorded config list them.
const std::vector<ConfigKey>& experiment_config_keys();

struct ExperimentConfig {
  std::string config_path;  ///< the file given to --config
  std::string name;
  std::uint64_t seed = 1;
  std::vector<std::string> backends;  ///< resolved against the registry ("all" expanded)
  double kappa_max = 1e6;             ///< SI units, as the paper defines kappa

  /// The axes of the trajectory sweep (sensitivity grids): experiment.kappa_max, cell.file,
  /// trajectories.period_s, trajectories.shared_bias and watchdog.safety_m each take a comma list,
  /// and the trajectories are run for every combination. The scalar fields hold each list's first
  /// value, which is what every other sweep (pairs, configurations, grid, latency) uses.
  struct Axes {
    std::vector<double> kappa_max;
    std::vector<std::string> cell_files;  ///< resolved paths
    std::vector<double> period_s;
    std::vector<double> shared_bias;
    std::vector<double> safety_m;
    /// Trajectory sets: one per (cell, period, bias), cell slowest, bias fastest.
    std::size_t trajectory_sets() const {
      return cell_files.size() * period_s.size() * shared_bias.size();
    }
    /// Watchdog settings per trajectory and backend x criterion x policy: kappa x safety.
    std::size_t watchdog_settings() const { return kappa_max.size() * safety_m.size(); }
  };
  Axes axes;

  std::string cell_file;   ///< resolved path ("" when the config uses no cell)
  std::string candidates;  ///< all | non_adjacent | reachable | never_close
  std::string scope;       ///< between_robots | all
  double reach_margin_m = 0.0;
  std::size_t never_close_samples = 0;
  double never_close_margin_m = 0.0;

  std::vector<std::string> pair_sets;
  std::size_t pairs_per_set = 0;
  std::vector<std::string> pairs_exclude;  ///< backends not run on the pair sets

  std::size_t configurations = 0;

  std::vector<std::string> grid_joints;  ///< "<robot>.q<k>" names
  std::size_t grid_steps = 0;
  /// The grid sweep's points: grid_steps ^ (number of grid joints), 0 without grid joints. A
  /// double, so that the limit check sees a count too large for an integer.
  double grid_points() const {
    return grid_joints.empty() ? 0.0
                               : std::pow(static_cast<double>(grid_steps),
                                          static_cast<double>(grid_joints.size()));
  }
  std::vector<double> grid_base_rad;     ///< empty: mid-range of every joint

  std::size_t trajectories = 0;
  double duration_s = 0.0;
  double period_s = 0.0;
  double slowest_factor = 0.0;
  double acceleration_per_s = 0.0;  ///< acceleration limit / velocity limit
  double speed_scale = 1.0;
  double shared_bias = 0.0;
  double shared_reach_m = 0.0;
  bool checked_trajectories = true;
  std::size_t figure6_trajectory = 0;

  std::vector<std::string> watchdog_backends;
  std::vector<std::string> criteria;
  std::vector<std::string> skip_policies;
  double response_time_s = 0.0;
  double safety_m = 0.0;
  int ground_truth_substeps = 0;
  double false_stop_window_s = 0.0;  ///< NaN: 2 t_r
  /// The braking model of the ground truth, judged beside the response-time rule (ground_truth.hpp):
  /// joint deceleration = this * the joint's velocity limit.
  double braking_deceleration_per_s = 4.0;

  bool metric_accuracy = true, metric_conditioning = true, metric_watchdog = true,
       metric_latency = true;
  double tolerance_m = 0.0;

  std::size_t latency_pairs = 0;
  std::size_t latency_cycles = 0;
  std::size_t latency_warmup = 0;

  std::string out_dir;

  /// Where each key's value came from (file and line, or the flag), for errors found later, when
  /// the cell is loaded (an unknown grid joint, a figure6 index past the trajectory count).
  std::map<std::string, SourceRef> origin;
  /// Throws InputError at the origin of `key`.
  [[noreturn]] void fail(const std::string& key, const std::string& message) const;

  /// Every key but output.dir as "section.key = value" lines, resolved (file, then flags): the part
  /// of the config that determines the results. The output folder is where, not what.
  std::string resolved_text;
};

/// Run-time settings that never change a result.
struct RunSettings {
  std::size_t threads = 1;
  std::size_t shard_index = 0;  ///< --shard i/N: this run evaluates the items k with k % N == i
  std::size_t shard_count = 1;
  bool force = false;  ///< --force: write results estimated above limits::output_bytes
};

/// An upper bound of the bytes a run writes into output.dir (distances.csv, the trajectory,
/// watchdog and latency files) when the sweeps test `num_pairs` cell pairs; run_experiment refuses
/// a run above limits::output_bytes unless RunSettings::force.
double estimated_output_bytes(const ExperimentConfig& config, std::size_t num_pairs);

struct ParsedExperimentArgs {
  bool help = false;  ///< --help was given; the usage has been written
  ExperimentConfig config;
  RunSettings run;
};

/// Parses `capwatch experiment` arguments: --config FILE (required), the convenience flags
/// --backend B (experiment.backends = B), --out DIR (output.dir), --threads N, --shard i/N, and
/// --section.key for every key. `known_backends` are the registry's names, for "all" and for
/// checking. A relative cell.file from the file is relative to the file's folder; from a flag, to the
/// working directory. With --help, writes the usage to help_out and returns help = true.
ParsedExperimentArgs parse_experiment_args(const std::vector<std::string>& args,
                                           const std::vector<std::string>& known_backends,
                                           std::ostream& help_out);

/// The usage text, with the full key list.
std::string experiment_usage();

}  // namespace capwatch
