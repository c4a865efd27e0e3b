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
  /// Criterion::bound: per-joint speeds from the joint velocity limits instead of the measured
  /// |q(tau) - q(tau-1)| / dT (see README "The bound criterion").
  bool bound_from_limits = false;
};

/// One cycle of a replay (the first sample primes the watchdog and has no verdict).
struct CycleRecord {
  double t_s = 0.0;
  WatchdogVerdict verdict;
  std::string detail;  ///< for invalid input: the first offending joint ("r1.q3=nan")
};

struct ReplaySummary {
  std::optional<double> first_stop_t_s;
  std::optional<double> first_contact_t_s;
  double lead_time_s = DistanceResult::kNaN;  ///< contact - first stop (NaN without both)
  bool stopped_in_time = true;  ///< no contact, or a stop at least t_r before it
  bool false_stop = false;      ///< a stop with no contact within the false-stop window after it
  /// Independent of earlier, unrelated stops: some cycle in [contact - 2 t_r, contact - t_r] said
  /// stop (true when there is no contact). The first stop ends a real run, but a stop long before
  /// the contact may have been for another near miss; this asks whether this approach was seen.
  bool warned_in_time = true;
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

/// First time any candidate pair's `reference` signed distance is below zero: a grid of
/// (sample interval) / substeps with joint values interpolated linearly finds the first grid point in
/// contact, and bisection between it and the grid point before refines the time to 1e-9 s. Grid
/// points with non-finite joint values are passed over. nullopt when there is no contact.
std::optional<double> first_contact_time(const kinematics::Cell& cell,
                                         const std::vector<PairIndex>& pairs,
                                         const Trajectory& trajectory, int substeps);

/// Replays `trajectory` through a watchdog on `pairs` of `cell`. Joint values outside the limits
/// or non-finite reach the watchdog as invalid input (a stop with reason invalid_input).
/// first_contact_t_s: the ground truth when already known (evaluate computes it once per trajectory);
/// when not given it is computed here.
ReplayResult replay(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs,
                    const Trajectory& trajectory, const ReplayOptions& options,
                    const Registry& registry,
                    const std::optional<std::optional<double>>& first_contact_t_s = std::nullopt);

/// The candidate pairs of a file, or when path is empty every pair minus the adjacent ones, minus
/// those that always overlap, minus those whose reach bounds keep them apart (the conservative
/// stages of `capwatch candidates`).
std::vector<PairIndex> load_candidates(const kinematics::Cell& cell, const std::string& path);

/// Per-capsule speed bounds (m/s) for the bound criterion: for each robot, chain_speed_bounds over
/// its link capsules (and tool) with per-joint speeds qdot_radps (cell joint order, >= 0); static
/// base capsules get 0. Throws InputError for a prismatic joint (the lever-arm bound is for
/// revolute joints).
void cell_speed_bounds(const kinematics::Cell& cell, std::span<const Capsule> capsules,
                       std::span<const double> qdot_radps, std::span<double> out_mps);

/// Robot motion limits of a cell for the trajectory generator: position and velocity limits from
/// the models; acceleration limits = acceleration_per_s * velocity limit (the IRB 120 data sheet
/// gives none; see README).
std::vector<RobotMotionLimits> motion_limits(const kinematics::Cell& cell, double acceleration_per_s);

/// Keeps only the pairs whose components belong to different robots.
std::vector<PairIndex> inter_robot_pairs(const kinematics::Cell& cell,
                                         std::span<const PairIndex> pairs);

/// Biases a fraction of each robot's waypoints into the workspace the robots share: the flange must
/// be within reach_m of another robot's base origin. Sets waypoint_bias and waypoint_preferred.
void add_shared_workspace_bias(const kinematics::Cell& cell, double bias, double reach_m,
                               TrajectoryOptions& options);

/// Makes generated trajectories plausible for the cell: each robot's waypoints and the segments
/// between them keep every candidate pair within that robot clear of contact (a robot's own
/// controller prevents self-collision), and the cell starts with no candidate pair in contact.
/// Sets options.robot_valid and options.start_valid; each call makes independent state (one per
/// thread).
void add_cell_validity(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs,
                       TrajectoryOptions& options);

/// Robot names and joint counts of a cell, for reading trajectory files.
std::vector<std::string> robot_names(const kinematics::Cell& cell);
std::vector<std::size_t> joints_per_robot(const kinematics::Cell& cell);

}  // namespace capwatch
