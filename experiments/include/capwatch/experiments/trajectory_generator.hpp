#pragma once
// The generator of "non-predictable" motions of the paper's robots: random joint-space waypoints
// within the joint, velocity and acceleration limits, and the cell-specific rules that make them
// plausible (shared-workspace bias, no self-contact, no contact at the start).

#include "capwatch/core/capsule.hpp"
#include "capwatch/watchdog/trajectory.hpp"

#include <cstdint>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace capwatch::kinematics {
class Cell;
}

namespace capwatch {

/// Limits of one robot for the generator (radians, rad/s, rad/s^2), one entry per joint.
struct RobotMotionLimits {
  std::string name;  ///< robot name in the cell; columns are "<name>.q1" ...
  std::vector<double> lower_rad, upper_rad;
  std::vector<double> velocity_radps;
  std::vector<double> acceleration_radps2;
};

struct TrajectoryOptions {
  double duration_s = 10.0;
  double period_s = 0.004;  ///< 250 Hz, the rate of ABB's externally guided motion
  std::uint64_t seed = 1;
  /// Each segment's duration is the shortest that respects the velocity and acceleration limits,
  /// stretched by a factor drawn uniformly from [1, slowest_factor].
  double slowest_factor = 2.0;
  /// Waypoints are drawn from the limits shrunk by this fraction of the range at each end.
  double limit_margin_fraction = 0.02;
  /// Time scaling of every motion: velocity limits times this, acceleration limits times its square
  /// (1 = as fast as the limits allow; ABB's reduced-speed mode is far slower).
  double speed_scale = 1.0;
  /// When set, a robot's waypoint is accepted only if robot_valid holds along the whole joint-space
  /// segment to it (checked every 0.01 rad of the largest joint motion): e.g. no self-contact, which
  /// a robot's own controller would prevent.
  std::function<bool(std::size_t robot, std::span<const double> q_robot)> robot_valid;
  /// When set, the first waypoints of all robots are redrawn until start_valid holds for the whole
  /// cell joint vector (e.g. the robots do not start in contact).
  std::function<bool(std::span<const double> q_all)> start_valid;
  /// With probability waypoint_bias a waypoint must also satisfy waypoint_preferred (e.g. reach into
  /// the workspace the robots share, so that approaches are frequent). The draw comes from the
  /// robot's own seeded stream.
  double waypoint_bias = 0.0;
  std::function<bool(std::size_t robot, std::span<const double> q_robot)> waypoint_preferred;
  /// Draws per waypoint before generate_trajectory gives up (std::runtime_error).
  int max_draws = 10000;
};

/// What generate_trajectory throws when its draws find no valid start or waypoint (a cell or
/// options that admit no motion); generate_cell_trajectory turns it into an InputError on the cell.
class InfeasibleMotion : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Each robot moves independently through random joint-space waypoints; between two waypoints every
/// joint follows q0 + (q1 - q0)(1 - cos(pi s))/2, s = t/T, which starts and ends at rest, stays on the
/// straight joint-space segment between the waypoints, and peaks at velocity |dq| pi / (2T) and
/// acceleration |dq| pi^2 / (2T^2); T is chosen so that both peaks are within the (scaled) limits for
/// every joint.
Trajectory generate_trajectory(const std::vector<RobotMotionLimits>& robots,
                               const TrajectoryOptions& options);


/// Robot motion limits of a cell for the trajectory generator: position and velocity limits from
/// the models; acceleration limits = acceleration_per_s * velocity limit (the IRB 120 data sheet
/// gives none; see docs/watchdog.md).
std::vector<RobotMotionLimits> motion_limits(const kinematics::Cell& cell, double acceleration_per_s);

/// Biases a fraction of each robot's waypoints into the workspace the robots share: the flange must
/// be within reach_m of another robot's base origin. Sets waypoint_bias and waypoint_preferred.
void add_shared_workspace_bias(const kinematics::Cell& cell, double bias, double reach_m,
                               TrajectoryOptions& options);

/// Makes generated trajectories plausible for the cell: each robot's waypoints and the segments
/// between them keep every candidate pair within that robot clear of contact (a robot's own
/// controller prevents self-collision), and the cell starts with no candidate pair in contact.
/// Sets options.robot_valid and options.start_valid; each call makes independent state (one per
/// thread). The predicates refer to `cell`, which must outlive `options`.
void add_cell_validity(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs,
                       TrajectoryOptions& options);

/// How trajectories of a cell are generated: the generator's options (the seed is given per
/// trajectory) and the cell-specific rules above.
struct CellMotionSettings {
  TrajectoryOptions options;
  double acceleration_per_s = 4.0;  ///< acceleration limit = this * velocity limit
  double shared_bias = 0.0;         ///< add_shared_workspace_bias when > 0
  double shared_reach_m = 0.58;
  bool checked = true;  ///< add_cell_validity on `candidates`
};

/// One trajectory of `cell` with `seed`: the one place where the bias, the validity rules and the
/// motion limits are put together for `capwatch trajectory`, `evaluate` and the experiment sweeps.
/// Each call makes fresh predicate state, so calls from several threads are independent.
Trajectory generate_cell_trajectory(const kinematics::Cell& cell,
                                    const std::vector<PairIndex>& candidates,
                                    const CellMotionSettings& settings, std::uint64_t seed);

}  // namespace capwatch
