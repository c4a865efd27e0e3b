#pragma once
// Joint-space trajectories of a cell: samples of every robot's joints, their CSV format, and
// interpolation between samples. The generator of random motions is in capwatch::experiments.

#include "capwatch/core/parse.hpp"

#include <cstdint>
#include <iosfwd>
#include <span>
#include <string>
#include <vector>

namespace capwatch {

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

/// A trajectory has at least two samples: the first one primes the watchdog, so one sample gives
/// no cycle at all.
inline constexpr std::size_t kMinTrajectorySamples = 2;

/// The samples of a trajectory of duration_s sampled every period_s (floor(duration / period) + 1),
/// checked: duration and period within limits::duration and limits::period, the count within
/// limits::trajectory_samples (so at least two). Throws InputError at `where` naming the limit.
std::size_t trajectory_sample_count(double duration_s, double period_s, const SourceRef& where);
/// The time of the last of those samples, (count - 1) * period as the generator stamps it: it can
/// round a hair past duration_s (0.7 s at 0.1 s: 0.7000000000000001).
double trajectory_last_sample_s(double duration_s, double period_s, const SourceRef& where);

/// An upper bound of the size of write_trajectory_csv's output: 25 bytes per number.
double estimated_trajectory_csv_bytes(std::size_t samples, std::size_t num_joints);

/// Header t,<robot>.q1,...; seconds and radians, %.17g.
void write_trajectory_csv(const Trajectory& traj, std::ostream& out);
void write_trajectory_csv(const Trajectory& traj, const std::string& path);

/// Reads a trajectory whose header must name exactly `robot_names`, each with joints q1..qN in
/// order (N from joints_per_robot). Throws InputError with file, line and column for a wrong header,
/// a wrong column count, a non-number, a non-finite or non-increasing time, or fewer than
/// kMinTrajectorySamples rows. Joint values may be nan
/// or inf (a sensor fault is data, and the watchdog must stop on it), but not text.
Trajectory read_trajectory_csv(const std::string& path, const std::vector<std::string>& robot_names,
                               const std::vector<std::size_t>& joints_per_robot);
Trajectory read_trajectory_csv(std::istream& in, const std::string& source,
                               const std::vector<std::string>& robot_names,
                               const std::vector<std::size_t>& joints_per_robot);

/// Joint values at time t by linear interpolation between samples (clamped to the ends).
void interpolate(const Trajectory& traj, double t_s, std::vector<double>& q_out);

}  // namespace capwatch
