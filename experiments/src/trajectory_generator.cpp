// The trajectory generator: each robot moves independently through random joint-space waypoints.
#include "capwatch/experiments/trajectory_generator.hpp"

#include "capwatch/backends/exact.hpp"
#include "capwatch/core/capsule_buffer.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/rng.hpp"
#include "capwatch/kinematics/cell.hpp"
#include "capwatch/watchdog/cell_watchdog.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <memory>
#include <stdexcept>

namespace capwatch {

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
      if (k == options_.max_draws) fail("valid start configuration");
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
    throw InfeasibleMotion("robot " + limits_.name + ": no " + what + " in " +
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

}  // namespace

Trajectory generate_trajectory(const std::vector<RobotMotionLimits>& robots,
                               const TrajectoryOptions& o) {
  if (!(o.period_s > 0.0) || !(o.duration_s >= 0.0) || !(o.slowest_factor >= 1.0) ||
      !(o.speed_scale > 0.0)) {
    throw std::invalid_argument("generate_trajectory: bad options");
  }
  const std::size_t samples =
      trajectory_sample_count(o.duration_s, o.period_s, {"trajectory", 0, ""});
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
        throw InfeasibleMotion("no valid start of the cell in " + std::to_string(o.max_draws) +
                               " draws");
      }
      for (auto& m : motions) m.restart();
    }
  }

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

std::vector<RobotMotionLimits> motion_limits(const kinematics::Cell& cell, double acceleration_per_s) {
  std::vector<RobotMotionLimits> out;
  for (const auto& r : cell.robots()) {
    RobotMotionLimits m;
    m.name = r.name;
    for (const auto& j : r.model.chain().joints()) {
      // A continuous joint moves within one turn (its limits are infinite).
      m.lower_rad.push_back(kinematics::sampling_lower(j.lower));
      m.upper_rad.push_back(kinematics::sampling_upper(j.upper));
      m.velocity_radps.push_back(j.velocity);
      m.acceleration_radps2.push_back(acceleration_per_s * j.velocity);
    }
    out.push_back(std::move(m));
  }
  return out;
}

namespace {

// A checked configuration's answer carries over to a configuration this much closer: exact's
// distances are within 1e-12 m of the true ones (tested), so a pair the lever-arm bound keeps
// farther than this from contact is one exact would also answer clear.
constexpr double kCarrySlack_m = 1e-9;

// The validity rule, for a robot's own pairs and the cell's start alike: every pair of `buffer`
// at a positive exact signed distance (no answer, NaN, is a contact). distance_m receives them.
bool every_pair_clear(ExactBackend& exact, const CapsuleBuffer& buffer,
                      std::span<const PairIndex> pairs, std::span<double> distance_m) {
  exact.signed_distance_batch(buffer, pairs, distance_m);
  return std::all_of(distance_m.begin(), distance_m.end(), [](double d) { return d > 0.0; });
}

// One robot's "own candidate pairs clear" (add_cell_validity's robot_valid), asked of the
// configurations along a segment, 0.01 rad apart. The last configuration whose capsules were
// computed is kept with its pairs' distances: a configuration the lever-arm bound (the robot's
// speed bounds with the joint increments from there) proves still clear is answered without FK.
// Every other one gets FK and exact's lean batch, the same answer as before, for less.
class RobotValidity {
 public:
  RobotValidity(const kinematics::CellRobot& robot, std::vector<PairIndex> pairs)
      : robot_(robot),
        pairs_(std::move(pairs)),
        fk_(robot.model.chain().make_result()),
        caps_(robot.model.num_capsules()),
        buffer_(caps_),
        distance_m_(pairs_.size(), 0.0),
        dq_rad_(robot.model.chain().num_joints(), 0.0),
        move_m_(caps_.size(), 0.0) {
    try {  // chains the lever-arm bound does not cover are computed at every configuration
      robot_speed_bounds(robot_, caps_, dq_rad_, move_m_);
    } catch (const InputError&) {
      carry_ = false;
    }
  }

  bool operator()(std::span<const double> q) {
    if (known_ && still_clear(q)) return true;
    robot_.model.chain().forward(q, robot_.X_WB, fk_);
    robot_.model.capsules(fk_, caps_);
    buffer_.assign(caps_);
    const bool clear = every_pair_clear(exact_, buffer_, pairs_, distance_m_);
    last_q_.assign(q.begin(), q.end());
    known_ = carry_ && clear;
    return clear;
  }

 private:
  bool still_clear(std::span<const double> q) {
    for (std::size_t j = 0; j < dq_rad_.size(); ++j) dq_rad_[j] = std::abs(q[j] - last_q_[j]);
    if (!std::all_of(dq_rad_.begin(), dq_rad_.end(), [](double v) { return std::isfinite(v); })) {
      return false;
    }
    robot_speed_bounds(robot_, caps_, dq_rad_, move_m_);
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      if (!(distance_m_[k] - (move_m_[pairs_[k].a] + move_m_[pairs_[k].b]) > kCarrySlack_m)) {
        return false;
      }
    }
    return true;
  }

  const kinematics::CellRobot& robot_;
  std::vector<PairIndex> pairs_;  // robot-local capsule indices
  kinematics::FkResult fk_;
  std::vector<Capsule> caps_;
  CapsuleBuffer buffer_;
  std::vector<double> distance_m_;  // of last_q_
  std::vector<double> last_q_, dq_rad_, move_m_;
  ExactBackend exact_;
  bool carry_ = true;   // the lever-arm bound covers this chain
  bool known_ = false;  // last_q_ was checked, every pair clear
};

}  // namespace

void add_cell_validity(const kinematics::Cell& cell_in, const std::vector<PairIndex>& pairs,
                       TrajectoryOptions& options) {
  struct State {
    const kinematics::Cell& cell;
    kinematics::CellState fk_state;
    std::vector<RobotValidity> robots;
    std::vector<Capsule> cell_caps;
    CapsuleBuffer cell_buffer;
    std::vector<PairIndex> pairs;
    std::vector<double> distance_m;
    ExactBackend exact;
  };
  auto st = std::make_shared<State>(State{cell_in, cell_in.make_state(), {}, {}, {}, pairs, {}, {}});
  st->cell_caps = st->cell.make_capsule_buffer();
  st->distance_m.assign(pairs.size(), 0.0);
  st->robots.reserve(st->cell.robots().size());
  for (const auto& r : st->cell.robots()) {
    std::vector<PairIndex> mine;
    for (const PairIndex& p : pairs) {
      if (p.a >= r.first_component && p.b >= r.first_component &&
          p.a < r.first_component + r.model.num_capsules() &&
          p.b < r.first_component + r.model.num_capsules()) {
        mine.push_back({static_cast<std::uint32_t>(p.a - r.first_component),
                        static_cast<std::uint32_t>(p.b - r.first_component)});
      }
    }
    st->robots.emplace_back(r, std::move(mine));
  }
  options.robot_valid = [st](std::size_t robot, std::span<const double> q) {
    return st->robots[robot](q);
  };
  options.start_valid = [st](std::span<const double> q) {
    st->cell.capsules_W(q, st->fk_state, st->cell_caps);
    st->cell_buffer.assign(st->cell_caps);
    return every_pair_clear(st->exact, st->cell_buffer, st->pairs, st->distance_m);
  };
}

void add_shared_workspace_bias(const kinematics::Cell& cell, double bias, double reach_m,
                               TrajectoryOptions& options) {
  struct State {
    std::vector<kinematics::CellRobot> robots;
    std::vector<kinematics::FkResult> fk;
  };
  auto st = std::make_shared<State>();
  for (const auto& r : cell.robots()) {
    st->robots.push_back(r);
    st->fk.push_back(r.model.chain().make_result());
  }
  options.waypoint_bias = bias;
  options.waypoint_preferred = [st, reach_m](std::size_t robot, std::span<const double> q) {
    const auto& r = st->robots[robot];
    r.model.chain().forward(q, r.X_WB, st->fk[robot]);
    const Eigen::Vector3d flange_W = st->fk[robot].X_RF.translation();
    for (std::size_t o = 0; o < st->robots.size(); ++o) {
      if (o != robot && (flange_W - st->robots[o].X_WB.translation()).norm() < reach_m) return true;
    }
    return false;
  };
}

Trajectory generate_cell_trajectory(const kinematics::Cell& cell,
                                    const std::vector<PairIndex>& candidates,
                                    const CellMotionSettings& settings, std::uint64_t seed) {
  TrajectoryOptions o = settings.options;
  o.seed = seed;
  if (settings.shared_bias > 0.0) {
    add_shared_workspace_bias(cell, settings.shared_bias, settings.shared_reach_m, o);
  }
  if (settings.checked) add_cell_validity(cell, candidates, o);
  try {
    return generate_trajectory(motion_limits(cell, settings.acceleration_per_s), o);
  } catch (const InfeasibleMotion& e) {
    // Not an internal error: the cell (robots that overlap wherever they stand, one robot with a
    // shared-workspace bias) or the motion settings admit no motion.
    throw InputError(cell.source(), 0, "cell",
                     std::string(e.what()) + " (the cell's robots may overlap in every " +
                         "configuration, or --shared-bias / --shared-reach ask for a shared " +
                         "workspace the cell does not have)");
  }
}

}  // namespace capwatch
