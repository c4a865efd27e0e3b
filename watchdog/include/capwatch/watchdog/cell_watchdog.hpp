#pragma once
// The one watchdog runtime of a cell: a sample of every robot's joints at a sensor time in, a verdict
// out. This class is the only place where capwatch decides the cell cycle (joints -> FK -> capsules
// -> speed bounds -> eq. (3)), how joint speeds are measured and what a bad sample does. `replay`,
// `evaluate`, the experiment sweeps, the online service, the cycle benchmark and the allocation test
// all run it.

#include "capwatch/core/registry.hpp"
#include "capwatch/core/watchdog.hpp"
#include "capwatch/kinematics/cell.hpp"

#include <memory>
#include <span>
#include <string>
#include <vector>

namespace capwatch {

/// Everything that describes one watchdog of a cell.
struct CellWatchdogOptions {
  std::string backend = "exact";
  BackendOptions backend_options;
  WatchdogConfig watchdog;  ///< t_r, S, criterion, skip policy
  /// Criterion::bound: per-joint speeds from the joint velocity limits instead of the measured
  /// |q(tau) - q(tau-1)| / dT (docs/watchdog.md, "The bound criterion").
  bool bound_from_limits = false;
};

/// The cell cycle's stale-history rule: a sample dt_s after the previous one has no history to
/// difference against when dt_s exceeds the response time t_r: over a longer gap the velocity of
/// eq. (4) would average a fast approach away. It holds for every t_r, 0 included (every sample is
/// then stale, so the watchdog always says STOP: t_r = 0 had been exempt, and watched up to the
/// contact itself, while t_r = 1e-300 stopped every cycle). CellWatchdog::step applies it;
/// evaluate and the experiment runner refuse a period it would make stale at every cycle.
inline bool stale_history(double dt_s, double response_time_s) { return dt_s > response_time_s; }

/// The cell cycle's joint speed rule: a joint that moved more than its velocity limit allows since
/// the last good sample, dt_s before, makes the sample bad (STOP invalid_input): no robot within
/// its limits gets there, so it is a sensor fault or a teleport, and the bound criterion, which
/// assumes the limits, would answer GO across it. Allowed: |dq| <= v dt (1 + kJointSpeedSlack) +
/// kJointValueSlack, the difference taken modulo 2 pi for a continuous joint (whose wrap-around
/// is no motion). The slacks keep the rule to gross faults: the relative one covers sample times
/// that jitter by 1 % of the period, the absolute one joint values written with few digits (a
/// quantum of 1e-4 rad in both samples, ten times over). A sample cannot prove the speeds between
/// samples; the rule catches what no motion within the limits explains.
inline constexpr double kJointSpeedSlack = 0.01;
inline constexpr double kJointValueSlack = 1e-3;  // rad, or m for a prismatic joint

/// The outcome of one sample.
struct CellVerdict {
  WatchdogVerdict verdict;
  /// The sample was the first one (after construction or reset()): it primed the watchdog and the
  /// verdict is STOP no_history (or invalid_input for a bad first sample). After a gap longer than
  /// the response time the history restarts too, but primed stays false: the paper criterion's
  /// verdict is STOP no_history with the gap in `detail`, the bound criterion's is judged with the
  /// velocity limits.
  bool primed = false;
  /// For invalid input: the first offending joint ("r1.q3=nan", "r2.q1=3 outside [-2.9, 2.9]",
  /// or one that moved faster than its velocity limit since the last good sample: the joint speed
  /// rule, kJointSpeedSlack);
  /// for a sample more than the response time after the previous one (paper criterion: STOP
  /// no_history, the history restarts there), the gap.
  std::string detail;
};

/// Per-capsule speed bounds (m/s) for the bound criterion: for each robot, chain_speed_bounds over
/// its link capsules (and tool) with per-joint speeds |qdot_radps| (cell joint order); static base
/// capsules get 0. Throws InputError for a prismatic joint (the lever-arm bound is for revolute
/// joints). Allocates nothing.
void cell_speed_bounds(const kinematics::Cell& cell, std::span<const Capsule> capsules,
                       std::span<const double> qdot_radps, std::span<double> out_mps);

/// One robot's part of cell_speed_bounds: `capsules`, `qdot_radps` and `out_mps` are that robot's
/// (robot order, r.model.num_capsules() capsules and speeds, its joints' speeds). With joint
/// increments |dq| (rad) in place of speeds, out_mps bounds (m) how far any point of each capsule
/// moves along the straight joint-space path over those increments.
void robot_speed_bounds(const kinematics::CellRobot& robot, std::span<const Capsule> capsules,
                        std::span<const double> qdot_radps, std::span<double> out_mps);

/// The first joint value that is non-finite or outside its limits, as "r1.q3=nan"; empty when every
/// value is valid. Allocates only when it finds one.
std::string first_invalid_joint(const kinematics::Cell& cell, std::span<const double> q_rad);

/// Why a watchdog on `pairs` of `cell` would not watch the cell, as a message; empty when it is
/// watchable. Unwatchable: no pair at all, or (in a cell of two or more robots) no pair of two
/// different robots, for then no collision of the robots could ever stop the cell and every cycle
/// would answer GO (the message starts "no pairs to watch: ", and *watches_nothing is set true); or
/// two robots whose reach bounds meet but which no pair joins (kinematics::unwatched_robot_pair:
/// the message names them, *watches_nothing is false), whose collision would be answered GO.
std::string unwatchable_pairs(const kinematics::Cell& cell, std::span<const PairIndex> pairs,
                              bool* watches_nothing = nullptr);

/// One watchdog on a cell. The rules, decided here once:
/// - The watched pairs must be watchable (unwatchable_pairs): otherwise construction throws.
/// - A sample is bad when any joint is non-finite or outside its limits (or the count is wrong):
///   the verdict is STOP invalid_input with the offending joint in `detail`, and the sample is not
///   differenced against: the next good sample has no measured speed.
/// - Joint speeds (bound criterion): |q(tau) - q(tau-1)| / (t(tau) - t(tau-1)) when the previous
///   sample was good, else (and with bound_from_limits) the joint velocity limits.
/// - Sensor times must increase; a non-increasing time is invalid input.
/// - The first sample primes eq. (4)'s history and answers STOP no_history.
/// Not thread safe; one per thread. step() allocates nothing for a good sample.
class CellWatchdog {
 public:
  /// Throws InputError for unwatchable pairs (the message of unwatchable_pairs), an unknown
  /// backend, a pair index outside the cell, or the bound criterion
  /// on a cell with prismatic joints. The fallback backend (skip policies) is `exact`. The cell must
  /// outlive the watchdog (it is immutable and may be shared by the watchdogs of many threads).
  CellWatchdog(const kinematics::Cell& cell, std::vector<PairIndex> pairs,
               const CellWatchdogOptions& options, const Registry& registry);

  /// Forgets every previous sample and skip streak: the next sample primes.
  void reset();
  /// The next good sample must not difference against the last one (a fault between them: a
  /// dropped line, a stale robot); the same as receiving a bad sample, without a verdict.
  void invalidate();
  /// One sample of the cell joint vector q_rad (every robot's joints, cell order) at sensor time t_s.
  const CellVerdict& step(double t_s, std::span<const double> q_rad);

  const kinematics::Cell& cell() const { return *cell_; }
  const std::vector<PairIndex>& pairs() const { return pairs_; }
  const CellWatchdogOptions& options() const { return options_; }
  /// The capsules of the last good sample (world frame).
  std::span<const Capsule> capsules_W() const { return capsules_; }
  /// Per-pair signed distances of the last step (after the skip policy; NaN where none).
  std::span<const double> last_distances_m() const { return watchdog_.last_distances_m(); }
  /// The paper solver's kappa of a pair in the last step (Watchdog::last_condition).
  double last_condition(std::size_t pair) const { return watchdog_.last_condition(pair); }
  /// Per-pair margins of eq. (3) of the last step (Watchdog::last_margins; NaN without a distance).
  std::span<const double> last_margins() const { return watchdog_.last_margins(); }
  /// "r1.link3-r2.link4" for an index into pairs().
  std::string pair_name(int pair) const;

 private:
  const kinematics::Cell* cell_;
  std::vector<PairIndex> pairs_;
  CellWatchdogOptions options_;
  Watchdog watchdog_;
  kinematics::CellState fk_state_;
  std::vector<Capsule> capsules_, invalid_;
  std::vector<double> q_prev_rad_, qdot_radps_, speed_bounds_mps_;
  double t_prev_s_ = 0.0;
  bool have_sample_ = false;    // a previous sample (good or bad) gives dT
  bool previous_good_ = false;  // ... and it can be differenced against
  std::vector<double> joint_period_;  // 2 pi for a continuous joint (its wrap is no motion), else 0
  // The joint speed rule's allowance per second of each joint: velocity limit x (1 +
  // kJointSpeedSlack), computed once.
  std::vector<double> allowed_per_s_;
  double t_good_s_ = 0.0;       // the time of the last good sample, whose joints q_prev_rad_ holds
  bool have_good_ = false;      // (since construction or reset())
  CellVerdict out_;
};

}  // namespace capwatch
