#include "capwatch/experiments/trajectory.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/parse.hpp"
#include "capwatch/experiments/format.hpp"
#include "capwatch/experiments/rng.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numeric>
#include <ostream>
#include <stdexcept>

namespace capwatch {

std::size_t Trajectory::num_joints() const {
  return std::accumulate(joints_per_robot.begin(), joints_per_robot.end(), std::size_t{0});
}

std::size_t Trajectory::offset(std::size_t robot) const {
  return std::accumulate(joints_per_robot.begin(), joints_per_robot.begin() + robot,
                         std::size_t{0});
}

namespace {

// One robot's stop-and-go motion through random waypoints, sampled at the given times.
class WaypointMotion {
 public:
  WaypointMotion(const RobotMotionLimits& limits, const TrajectoryOptions& o, Rng& rng,
                 std::size_t robot)
      : limits_(limits), options_(o), rng_(rng), robot_(robot) {
    restart();
  }

  /// A new, valid first waypoint.
  void restart() {
    for (int k = 0;; ++k) {
      if (k == options_.max_draws) fail("a valid start configuration");
      from_ = draw();
      if (!options_.robot_valid || options_.robot_valid(robot_, from_)) break;
    }
    to_ = from_;
    start_s_ = 0.0;
    duration_s_ = 0.0;
  }
  const std::vector<double>& start() const { return from_; }

  void sample(double t_s, double* q_out) {
    while (t_s >= start_s_ + duration_s_) next_segment();
    const double s = (t_s - start_s_) / duration_s_;
    const double blend = 0.5 * (1.0 - std::cos(M_PI * s));
    for (std::size_t j = 0; j < from_.size(); ++j) q_out[j] = from_[j] + (to_[j] - from_[j]) * blend;
  }

 private:
  std::vector<double> draw() {
    std::vector<double> q(limits_.lower_rad.size());
    for (std::size_t j = 0; j < q.size(); ++j) {
      const double lo = limits_.lower_rad[j], hi = limits_.upper_rad[j];
      const double m = options_.limit_margin_fraction * (hi - lo);
      q[j] = rng_.uniform(lo + m, hi - m);
    }
    return q;
  }

  [[noreturn]] void fail(const char* what) const {
    throw std::runtime_error("generate_trajectory: robot " + limits_.name + ": no " + what + " in " +
                             std::to_string(options_.max_draws) + " draws");
  }

  // The whole straight joint-space segment from from_ to q satisfies robot_valid.
  bool segment_valid(const std::vector<double>& q) const {
    if (!options_.robot_valid) return true;
    double largest = 0.0;
    for (std::size_t j = 0; j < q.size(); ++j) largest = std::max(largest, std::abs(q[j] - from_[j]));
    const int steps = std::max(1, static_cast<int>(std::ceil(largest / 0.01)));
    std::vector<double> x(q.size());
    for (int k = 1; k <= steps; ++k) {
      const double w = static_cast<double>(k) / steps;
      for (std::size_t j = 0; j < q.size(); ++j) x[j] = from_[j] + w * (q[j] - from_[j]);
      if (!options_.robot_valid(robot_, x)) return false;
    }
    return true;
  }

  void next_segment() {
    start_s_ += duration_s_;
    from_ = to_;
    const bool prefer = options_.waypoint_preferred && rng_.uniform() < options_.waypoint_bias;
    for (int k = 0;; ++k) {
      if (k == options_.max_draws) fail("valid next waypoint");
      to_ = draw();
      if (prefer && !options_.waypoint_preferred(robot_, to_)) continue;
      if (segment_valid(to_)) break;
    }
    const double s = options_.speed_scale;
    double t_min = 0.0;
    for (std::size_t j = 0; j < from_.size(); ++j) {
      const double dq = std::abs(to_[j] - from_[j]);
      const double by_velocity = M_PI * dq / (2.0 * s * limits_.velocity_radps[j]);
      const double by_acceleration =
          std::sqrt(M_PI * M_PI * dq / (2.0 * s * s * limits_.acceleration_radps2[j]));
      t_min = std::max({t_min, by_velocity, by_acceleration});
    }
    duration_s_ = std::max(t_min, options_.period_s) * rng_.uniform(1.0, options_.slowest_factor);
  }

  const RobotMotionLimits& limits_;
  const TrajectoryOptions& options_;
  Rng& rng_;
  std::size_t robot_;
  std::vector<double> from_, to_;
  double start_s_, duration_s_;
};

std::vector<std::string> header_columns(const std::vector<std::string>& names,
                                        const std::vector<std::size_t>& joints) {
  std::vector<std::string> cols{"t"};
  for (std::size_t r = 0; r < names.size(); ++r) {
    for (std::size_t j = 0; j < joints[r]; ++j) cols.push_back(names[r] + ".q" + std::to_string(j + 1));
  }
  return cols;
}

}  // namespace

Trajectory generate_trajectory(const std::vector<RobotMotionLimits>& robots,
                               const TrajectoryOptions& o) {
  if (!(o.period_s > 0.0) || !(o.duration_s >= 0.0) || !(o.slowest_factor >= 1.0) ||
      !(o.speed_scale > 0.0)) {
    throw std::invalid_argument("generate_trajectory: bad options");
  }
  Trajectory traj;
  for (const auto& r : robots) {
    traj.robot_names.push_back(r.name);
    traj.joints_per_robot.push_back(r.lower_rad.size());
  }
  // One independent stream per robot, derived from the seed: adding a robot does not change the
  // motion of the others.
  std::vector<Rng> rngs;
  for (std::size_t r = 0; r < robots.size(); ++r) rngs.emplace_back(o.seed * 1000003ULL + r);
  std::vector<WaypointMotion> motions;
  motions.reserve(robots.size());
  for (std::size_t r = 0; r < robots.size(); ++r) motions.emplace_back(robots[r], o, rngs[r], r);
  if (o.start_valid) {
    std::vector<double> q0;
    for (int k = 0;; ++k) {
      q0.clear();
      for (const auto& m : motions) q0.insert(q0.end(), m.start().begin(), m.start().end());
      if (o.start_valid(q0)) break;
      if (k == o.max_draws) {
        throw std::runtime_error("generate_trajectory: no valid start of the cell in " +
                                 std::to_string(o.max_draws) + " draws");
      }
      for (auto& m : motions) m.restart();
    }
  }

  const auto samples = static_cast<std::size_t>(std::floor(o.duration_s / o.period_s + 1e-9)) + 1;
  const std::size_t n = traj.num_joints();
  traj.t_s.resize(samples);
  traj.q_rad.assign(samples, std::vector<double>(n));
  for (std::size_t i = 0; i < samples; ++i) {
    const double t = static_cast<double>(i) * o.period_s;  // no accumulated rounding
    traj.t_s[i] = t;
    for (std::size_t r = 0; r < robots.size(); ++r) motions[r].sample(t, &traj.q_rad[i][traj.offset(r)]);
  }
  return traj;
}

void write_trajectory_csv(const Trajectory& traj, std::ostream& out) {
  const auto cols = header_columns(traj.robot_names, traj.joints_per_robot);
  for (std::size_t c = 0; c < cols.size(); ++c) out << (c ? "," : "") << cols[c];
  out << '\n';
  for (std::size_t i = 0; i < traj.t_s.size(); ++i) {
    out << format_double(traj.t_s[i]);
    for (const double q : traj.q_rad[i]) out << ',' << format_double(q);
    out << '\n';
  }
}

void write_trajectory_csv(const Trajectory& traj, const std::string& path) {
  std::ofstream f(path);
  if (!f) throw InputError(path, 0, "--out", "cannot open for writing");
  write_trajectory_csv(traj, f);
  if (!f.flush()) throw InputError(path, 0, "--out", "write failed");
}

Trajectory read_trajectory_csv(std::istream& in, const std::string& source,
                               const std::vector<std::string>& robot_names,
                               const std::vector<std::size_t>& joints_per_robot) {
  Trajectory traj;
  traj.robot_names = robot_names;
  traj.joints_per_robot = joints_per_robot;
  const auto cols = header_columns(robot_names, joints_per_robot);
  std::string line;
  long line_no = 0;
  bool have_header = false;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string_view t = trim(line);
    if (t.empty()) continue;
    const auto fields = split(t, ',');
    if (!have_header) {
      for (std::size_t c = 0; c < std::max(fields.size(), cols.size()); ++c) {
        const std::string got = c < fields.size() ? std::string(trim(fields[c])) : "<missing>";
        const std::string want = c < cols.size() ? cols[c] : "<none>";
        if (got != want) {
          throw InputError(source, line_no, "header column " + std::to_string(c + 1),
                           "expected '" + want + "', got '" + got + "'");
        }
      }
      have_header = true;
      continue;
    }
    const std::string row = "row " + std::to_string(traj.t_s.size());
    if (fields.size() != cols.size()) {
      throw InputError(source, line_no, row,
                       "expected " + std::to_string(cols.size()) + " columns, got " +
                           std::to_string(fields.size()));
    }
    const double time = parse_double(fields[0], {source, line_no, row + ", column t"});
    if (!traj.t_s.empty() && !(time > traj.t_s.back())) {
      throw InputError(source, line_no, row + ", column t",
                       "time " + format_double(time) + " does not increase");
    }
    std::vector<double> q(cols.size() - 1);
    for (std::size_t c = 1; c < cols.size(); ++c) {
      q[c - 1] = parse_double(fields[c], {source, line_no, row + ", column " + cols[c]}, true);
    }
    traj.t_s.push_back(time);
    traj.q_rad.push_back(std::move(q));
  }
  if (!have_header) throw InputError(source, line_no, "header", "file is empty");
  return traj;
}

Trajectory read_trajectory_csv(const std::string& path, const std::vector<std::string>& robot_names,
                               const std::vector<std::size_t>& joints_per_robot) {
  std::ifstream f(path);
  if (!f) throw InputError(path, 0, "", "cannot open file");
  return read_trajectory_csv(f, path, robot_names, joints_per_robot);
}

void interpolate(const Trajectory& traj, double t_s, std::vector<double>& q_out) {
  const auto& ts = traj.t_s;
  q_out.resize(traj.num_joints());
  if (ts.empty()) throw std::invalid_argument("interpolate: empty trajectory");
  if (t_s <= ts.front()) {
    q_out = traj.q_rad.front();
    return;
  }
  if (t_s >= ts.back()) {
    q_out = traj.q_rad.back();
    return;
  }
  const auto hi = static_cast<std::size_t>(std::upper_bound(ts.begin(), ts.end(), t_s) - ts.begin());
  const std::size_t lo = hi - 1;
  const double w = (t_s - ts[lo]) / (ts[hi] - ts[lo]);
  for (std::size_t j = 0; j < q_out.size(); ++j) {
    q_out[j] = traj.q_rad[lo][j] + w * (traj.q_rad[hi][j] - traj.q_rad[lo][j]);
  }
}

}  // namespace capwatch
