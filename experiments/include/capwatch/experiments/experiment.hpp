#pragma once
// The experiment runner behind `capwatch experiment` and `capwatch merge`: sweeps -> raw CSV files,
// then every metric computed from those files (so a merged set of shards and a single run go through
// the same code from the same bytes).

#include "capwatch/core/registry.hpp"
#include "capwatch/experiments/experiment_config.hpp"
#include "capwatch/watchdog/trajectory.hpp"

#include <atomic>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

namespace capwatch {

/// Where the runner reports progress.
struct ExperimentIo {
  std::ostream& err;
  bool err_is_terminal = false;
  /// When given and set (from another thread), the run stops at its next unit of work by throwing
  /// Interrupted (progress.hpp), and nothing is committed.
  const std::atomic<bool>* cancel = nullptr;
};

/// Runs every sweep of `config` (the items of this shard, on run.threads threads), writes the raw
/// CSV files, config.ini and run.txt into config.out_dir, then the reports (write_reports) and,
/// when latency is measured, the timings (write_timing). Throws InputError for a bad cell, grid
/// joint or unwritable folder.
void run_experiment(const ExperimentConfig& config, const RunSettings& run,
                    const Registry& registry, ExperimentIo io);

/// The one rule of --shard i/N: item k of a sweep (a trajectory task, a pair-set row, a
/// configuration, a grid point, a latency sample) runs in shard k % N.
inline bool in_shard(std::uint64_t k, std::size_t shard, std::size_t shards) {
  return k % shards == shard;
}

/// The row ids of distances.csv and watchdog.csv, which merge orders by and checks: the pair sets'
/// rows first ([0, sets x count)), then configuration q's pair p, then grid point g's pair p, each
/// item with `pairs` rows; a trajectory task's watchdog rows one block after another.
std::uint64_t distance_row_id(const ExperimentConfig& config, bool grid, std::uint64_t item,
                              std::uint64_t pair, std::uint64_t pairs);
std::uint64_t watchdog_rows_per_trajectory(const ExperimentConfig& config);

/// Every file a results folder of an experiment (a run, a shard or a merge) can hold besides its
/// manifest: what OutputFolder judges a folder without a manifest by before the run, so that
/// someone else's folder is refused before any work, not at the commit after it.
const std::vector<std::string>& experiment_file_names();

/// Reads the raw CSV files and config.ini of a results folder and writes summary.json and tables.md.
void write_reports(const std::string& dir, const Registry& registry);

/// Reads latency.csv and run.txt of a results folder and writes timing.json and timing.md.
void write_timing(const std::string& dir);

/// Combines the folders of the shards 0/N .. N-1/N of one experiment into out_dir: the raw rows are
/// merged by row id, then the reports are recomputed. Throws InputError when the folders do not hold
/// the same config and build, a shard is missing or given twice, or a row appears twice.
void merge_results(const std::vector<std::string>& dirs, const std::string& out_dir,
                   const Registry& registry);

/// One trajectory of an experiment's trajectory sweep, as the sweep generates and replays it.
struct ExperimentTrajectory {
  Trajectory trajectory;
  std::string cell_file;  ///< the cell it moves (the first value of cell.file), resolved path
  std::size_t watched_pairs = 0;  ///< the pairs the sweep watches on it (cell.candidates, cell.scope)
  double period_s = 0.0;          ///< the first value of trajectories.period_s
  double shared_bias = 0.0;       ///< the first value of trajectories.shared_bias
  std::uint64_t seed = 0;         ///< the generator's seed, derived from experiment.seed and index
};

/// Trajectory `index` of the experiment's trajectory sweep in the set of the first value of every
/// axis (cell.file, trajectories.period_s, trajectories.shared_bias): exactly the trajectory that
/// run_experiment replays as row `trajectory = index` of that set in watchdog.csv (the same seed,
/// cell, watched pairs and generator settings). A config whose axis lists hold one value each (the
/// command line can override an axis key) picks any set. Throws InputError naming `index_where`
/// when index >= trajectories.count, and naming trajectories.count when it is 0.
ExperimentTrajectory experiment_trajectory(const ExperimentConfig& config, const Registry& registry,
                                           std::size_t index,
                                           const std::string& index_where = "index");

/// Seed of sub-stream `index` of sweep `stream`: a SplitMix64 mix, so that item k of a sweep draws
/// the same numbers whichever shard or thread evaluates it.
std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream, std::uint64_t index);

}  // namespace capwatch
