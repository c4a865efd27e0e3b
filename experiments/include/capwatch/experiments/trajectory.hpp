#pragma once
// Joint-space trajectories of a cell: the "non-predictable" motions of the paper's robots, their CSV
// format, and interpolation between samples.

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <span>
#include <string>
#include <vector>

namespace capwatch {

/// Limits of one robot for the generator (radians, rad/s, rad/s^2), one entry per joint.
struct RobotMotionLimits {
  std::string name;  ///< robot name in the cell; columns are "<name>.q1" ...
  std::vector<double> lower_rad, upper_rad;
  std::vector<double> velocity_radps;
  std::vector<double> acceleration_radps2;
};

/// A sampled trajectory: row i holds time t_s[i] and every joint of every robot, robots in cell
/// order, joints in chain order.
struct Trajectory {
  std::vector<std::string> robot_names;
  std::vector<std::size_t> joints_per_robot;
  std::vector<double> t_s;
  std::vector<std::vector<double>> q_rad;  ///< q_rad[i] has sum(joints_per_robot) values

  std::size_t num_joints() const;
  /// Column index of robot r's first joint in a row.
  std::size_t offset(std::size_t robot) const;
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

/// Each robot moves independently through random joint-space waypoints; between two waypoints every
/// joint follows q0 + (q1 - q0)(1 - cos(pi s))/2, s = t/T, which starts and ends at rest, stays on the
/// straight joint-space segment between the waypoints, and peaks at velocity |dq| pi / (2T) and
/// acceleration |dq| pi^2 / (2T^2); T is chosen so that both peaks are within the (scaled) limits for
/// every joint.
Trajectory generate_trajectory(const std::vector<RobotMotionLimits>& robots,
                               const TrajectoryOptions& options);

/// Header t,<robot>.q1,...; seconds and radians, %.17g.
void write_trajectory_csv(const Trajectory& traj, std::ostream& out);
void write_trajectory_csv(const Trajectory& traj, const std::string& path);

/// Reads a trajectory whose header must name exactly `robot_names`, each with joints q1..qN in
/// order (N from joints_per_robot). Throws InputError with file, line and column for a wrong header,
/// a wrong column count, a non-number, a non-finite or non-increasing time. Joint values may be nan
/// or inf (a sensor fault is data, and the watchdog must stop on it), but not text.
Trajectory read_trajectory_csv(const std::string& path, const std::vector<std::string>& robot_names,
                               const std::vector<std::size_t>& joints_per_robot);
Trajectory read_trajectory_csv(std::istream& in, const std::string& source,
                               const std::vector<std::string>& robot_names,
                               const std::vector<std::size_t>& joints_per_robot);

/// Joint values at time t by linear interpolation between samples (clamped to the ends).
void interpolate(const Trajectory& traj, double t_s, std::vector<double>& q_out);

}  // namespace capwatch
