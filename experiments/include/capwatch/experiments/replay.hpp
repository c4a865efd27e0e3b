#pragma once
// Replaying a trajectory of a cell through the watchdog, and the ground truth it is judged against.

#include "capwatch/core/registry.hpp"
#include "capwatch/core/watchdog.hpp"
#include "capwatch/experiments/trajectory.hpp"

#include <optional>
#include <string>
#include <vector>

namespace capwatch::kinematics {
class Cell;
}

namespace capwatch {

struct ReplayOptions {
  std::string backend = "exact";
  BackendOptions backend_options;
  WatchdogConfig watchdog;  ///< t_r, S, criterion, skip policy
  /// A stop is false when no contact follows within this window after it; NaN means 2 t_r, the
  /// look-ahead the paper's doubled response time implies.
  double false_stop_window_s = DistanceResult::kNaN;
  /// Ground truth is evaluated on a grid this many times finer than the trajectory's samples.
  int ground_truth_substeps = 8;
};

/// One cycle of a replay (the first sample primes the watchdog and has no verdict).
struct CycleRecord {
  double t_s = 0.0;
  WatchdogVerdict verdict;
};

struct ReplaySummary {
  std::optional<double> first_stop_t_s;
  std::optional<double> first_contact_t_s;
  double lead_time_s = DistanceResult::kNaN;  ///< contact - first stop (NaN without both)
  bool stopped_in_time = true;  ///< no contact, or a stop at least t_r before it
  bool false_stop = false;      ///< a stop with no contact within the false-stop window after it
  std::string first_stop_reason;
  std::string first_stop_pair;          ///< component names "r1.link3-r2.link4"
  std::size_t cycles = 0;
  std::size_t stop_cycles = 0;
  std::size_t skipped_pair_cycles = 0;  ///< sum over cycles of pairs skipped
  std::size_t escalated_pair_cycles = 0;
  std::uint32_t longest_skip_streak = 0;
  double condition_max = DistanceResult::kNaN;
};

struct ReplayResult {
  std::vector<CycleRecord> cycles;
  ReplaySummary summary;
};

/// First time any candidate pair's `reference` signed distance is below zero, on a grid of
/// trajectory-period / substeps with joint values interpolated linearly; nullopt when none.
std::optional<double> first_contact_time(const kinematics::Cell& cell,
                                         const std::vector<PairIndex>& pairs,
                                         const Trajectory& trajectory, int substeps);

/// Replays `trajectory` through a watchdog on `pairs` of `cell`. Joint values outside the limits
/// or non-finite reach the watchdog as invalid input (a stop with reason invalid_input).
ReplayResult replay(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs,
                    const Trajectory& trajectory, const ReplayOptions& options,
                    const Registry& registry,
                    const std::optional<double>& first_contact_t_s = std::nullopt);

}  // namespace capwatch
