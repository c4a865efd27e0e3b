#include "capwatch/watchdog/cell_watchdog.hpp"

#include "capwatch/backends/exact.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/limits.hpp"
#include "capwatch/kinematics/candidates.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

namespace capwatch {

void robot_speed_bounds(const kinematics::CellRobot& r, std::span<const Capsule> capsules,
                        std::span<const double> qdot_radps, std::span<double> out_mps) {
  const auto& chain = r.model.chain();
  const std::size_t n = chain.num_joints();
  for (const auto& j : chain.joints()) {
    if (j.type == kinematics::JointType::prismatic) {
      throw InputError(chain.source(), 0, "joint " + j.name,
                       "the bound criterion's lever-arm bound supports revolute joints only");
    }
  }
  const auto& spec = r.model.capsule_spec();
  const std::size_t moving = n + (spec.tool ? 1 : 0);  // links, then the tool beyond the flange
  // Fixed-size buffers: this runs in every cycle of the bound criterion and must not allocate.
  // Only the first `moving` entries are used, and all of them are written below, so the buffers
  // are not zeroed first (768 bytes of stores per robot and call).
  constexpr std::size_t kMaxMoving = 32;
  if (moving > kMaxMoving) {
    throw InputError(chain.source(), 0, "joints",
                     "the bound criterion supports chains of at most 31 joints and a tool");
  }
  std::array<double, kMaxMoving> lengths_buf, radii_buf, qdot_buf;
  const std::span<double> lengths(lengths_buf.data(), moving), radii(radii_buf.data(), moving),
      qdot(qdot_buf.data(), moving);
  for (std::size_t k = 0; k < moving; ++k) {
    const Capsule& c = capsules[k];
    lengths[k] = length_m(c);
    radii[k] = c.radius_m;
    qdot[k] = k < n ? std::abs(qdot_radps[k]) : 0.0;  // the tool has no joint of its own
  }
  chain_speed_bounds(lengths, radii, qdot, out_mps.first(moving));
  if (spec.base) out_mps[moving] = 0.0;  // fixed to the base
}

void cell_speed_bounds(const kinematics::Cell& cell, std::span<const Capsule> capsules,
                       std::span<const double> qdot_radps, std::span<double> out_mps) {
  for (const auto& r : cell.robots()) {
    const std::size_t caps = r.model.num_capsules();
    robot_speed_bounds(r, capsules.subspan(r.first_component, caps),
                       qdot_radps.subspan(r.first_joint, r.model.chain().num_joints()),
                       out_mps.subspan(r.first_component, caps));
  }
}

namespace {

// The index of the first joint value from `from` on that is non-finite or outside its limits;
// q.size() when there is none. The rule of first_invalid_joint, without its message: step() asks
// it of every sample and formats only a bad one.
std::size_t invalid_joint_index(const kinematics::Cell& cell, std::span<const double> q,
                                std::size_t from = 0) {
  const auto& lo = cell.value_lower();
  const auto& hi = cell.value_upper();
  for (std::size_t j = from; j < q.size(); ++j) {
    if (!(std::isfinite(q[j]) && q[j] >= lo[j] && q[j] <= hi[j])) return j;
  }
  return q.size();
}

// "r1.q2" for cell joint j, and the robot's chain joint.
std::pair<std::string, const kinematics::Joint*> joint_of(const kinematics::Cell& cell,
                                                          std::size_t j) {
  for (const auto& r : cell.robots()) {
    if (j >= r.first_joint && j < r.first_joint + r.model.chain().num_joints()) {
      const std::size_t k = j - r.first_joint;
      return {r.name + ".q" + std::to_string(k + 1), &r.model.chain().joints()[k]};
    }
  }
  return {"q" + std::to_string(j + 1), nullptr};
}

// How far joint j moved from `before` to `now`: modulo the joint's period (2 pi for a continuous
// joint, else 0: no wrap).
double joint_motion(double now, double before, double period) {
  const double d = now - before;
  return std::abs(period > 0.0 ? std::remainder(d, period) : d);
}

// How far a joint with this allowance per second (velocity limit x (1 + kJointSpeedSlack)) may
// move in dt_s under the joint speed rule.
double allowed_motion(double allowed_per_s, double dt_s) {
  return allowed_per_s * dt_s + kJointValueSlack;
}

// The index of the first joint that breaks the joint speed rule; q.size() when none does. Asked
// only when a sample's plain differences exceed an allowance (CellWatchdog::step): the message is
// formatted only for a bad one (too_fast_joint).
std::size_t too_fast_joint_index(std::span<const double> q, std::span<const double> q_prev,
                                 std::span<const double> period,
                                 std::span<const double> allowed_per_s, double dt_s) {
  for (std::size_t j = 0; j < q.size(); ++j) {
    if (joint_motion(q[j], q_prev[j], period[j]) > allowed_motion(allowed_per_s[j], dt_s)) return j;
  }
  return q.size();
}

// Six significant digits: a message, not a record (0.004 s, not 0.0040000000000000036).
std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// "r1.q2 moved 2.4 rad in 0.004 s (600 rad/s; its velocity limit is 1 rad/s)": no comma, so that
// the text can stand in a CSV cell (first_stop_pair).
std::string too_fast_joint(const kinematics::Cell& cell, std::span<const double> q_rad,
                           std::span<const double> q_prev_rad, std::span<const double> period,
                           std::span<const double> allowed_per_s, double dt_s) {
  const std::size_t j = too_fast_joint_index(q_rad, q_prev_rad, period, allowed_per_s, dt_s);
  if (j == q_rad.size()) return {};
  const double moved = joint_motion(q_rad[j], q_prev_rad[j], period[j]);
  const auto [name, joint] = joint_of(cell, j);
  const char* unit =
      joint != nullptr && joint->type == kinematics::JointType::prismatic ? " m" : " rad";
  return name + " moved " + short_number(moved) + unit + " in " + short_number(dt_s) + " s (" +
         short_number(moved / dt_s) + unit + "/s; its velocity limit is " +
         short_number(cell.velocity_limits()[j]) + unit + "/s)";
}

}  // namespace

std::string first_invalid_joint(const kinematics::Cell& cell, std::span<const double> q) {
  if (q.size() != cell.num_joints()) {
    return "expected " + std::to_string(cell.num_joints()) + " joint values, got " +
           std::to_string(q.size());
  }
  const auto& lo = cell.value_lower();
  const auto& hi = cell.value_upper();
  const std::size_t j = invalid_joint_index(cell, q);
  if (j == q.size()) return {};
  return joint_of(cell, j).first + "=" + format_double(q[j]) +
         (std::isfinite(q[j])
              ? " outside [" + format_double(lo[j]) + ", " + format_double(hi[j]) + "]"
              : "");
}

std::string unwatchable_pairs(const kinematics::Cell& cell, std::span<const PairIndex> pairs,
                              bool* watches_nothing) {
  if (watches_nothing != nullptr) *watches_nothing = true;
  if (pairs.empty()) return "no pairs to watch: the watchdog was given no pair";
  if (cell.robots().size() > 1 && kinematics::inter_robot_pairs(cell, pairs).empty()) {
    return "no pairs to watch: none of the " + std::to_string(pairs.size()) +
           " pairs joins two different robots, so no collision of the robots would stop the cell";
  }
  if (watches_nothing != nullptr) *watches_nothing = false;
  if (const auto rp = kinematics::unwatched_robot_pair(cell, pairs)) {
    return "robots " + quoted_excerpt(cell.robots()[rp->first].name) + " and " +
           quoted_excerpt(cell.robots()[rp->second].name) +
           " are not watched against each other: their reach bounds meet, but none of the " +
           std::to_string(pairs.size()) +
           " pairs joins them, so a collision of the two would not stop the cell";
  }
  return {};
}

namespace {
// Checked before any member is built: a watchdog that watches nothing would answer GO forever.
std::vector<PairIndex> watchable(const kinematics::Cell& cell, std::vector<PairIndex> pairs) {
  const std::string problem = unwatchable_pairs(cell, pairs);
  if (!problem.empty()) throw InputError("", problem);
  return pairs;
}
}  // namespace

CellWatchdog::CellWatchdog(const kinematics::Cell& cell, std::vector<PairIndex> pairs,
                           const CellWatchdogOptions& options, const Registry& registry)
    : cell_(&cell),
      pairs_(watchable(cell, std::move(pairs))),
      options_(options),
      watchdog_(options.watchdog, registry.create(options.backend, options.backend_options),
                std::make_unique<ExactBackend>(), pairs_, cell.num_components()),
      fk_state_(cell.make_state()),
      capsules_(cell.make_capsule_buffer()),
      invalid_(cell.num_components()),
      q_prev_rad_(cell.num_joints(), 0.0),
      qdot_radps_(cell.num_joints(), 0.0),
      speed_bounds_mps_(cell.num_components(), 0.0),
      joint_period_(cell.num_joints(), 0.0),
      allowed_per_s_(cell.num_joints(), 0.0) {
  for (std::size_t j = 0; j < joint_period_.size(); ++j) {
    const kinematics::Joint* joint = joint_of(cell, j).second;
    if (joint != nullptr && joint->type == kinematics::JointType::continuous) {
      joint_period_[j] = 2.0 * std::numbers::pi;
    }
    allowed_per_s_[j] = cell.velocity_limits()[j] * (1.0 + kJointSpeedSlack);
  }
  // A NaN radius fails is_valid: bad samples reach the core watchdog as its own invalid input.
  for (Capsule& c : invalid_) c.radius_m = std::numeric_limits<double>::quiet_NaN();
  // cell_speed_bounds rejects what the bound criterion cannot cover: find out now, not mid-stream.
  if (options_.watchdog.criterion == Criterion::bound) {
    cell_speed_bounds(cell, capsules_, qdot_radps_, speed_bounds_mps_);
  }
}

void CellWatchdog::reset() {
  watchdog_.reset();
  have_sample_ = false;
  previous_good_ = false;
  have_good_ = false;
}

void CellWatchdog::invalidate() {
  watchdog_.forget_history();
  previous_good_ = false;
}

std::string CellWatchdog::pair_name(int pair) const {
  return cell_->pair_name(pairs_.at(static_cast<std::size_t>(pair)));
}

const CellVerdict& CellWatchdog::step(double t_s, std::span<const double> q_rad) {
  out_.primed = false;
  // Formatted only for a bad sample: a good one leaves the detail empty.
  if (q_rad.size() == cell_->num_joints() && invalid_joint_index(*cell_, q_rad) == q_rad.size()) {
    out_.detail.clear();
  } else {
    out_.detail = first_invalid_joint(*cell_, q_rad);
  }
  if (out_.detail.empty() && !std::isfinite(t_s)) out_.detail = "t=" + format_double(t_s);
  if (out_.detail.empty() && have_sample_ && !(t_s > t_prev_s_)) {
    out_.detail = "t=" + format_double(t_s) + " not after the previous sample's " +
                  format_double(t_prev_s_);
  }
  // The joint speed rule, against the last good sample (a bad one between does not hide a jump).
  if (out_.detail.empty() && have_good_ && t_s > t_good_s_) {
    const double dt_s = t_s - t_good_s_;
    // One branch-free pass of the plain differences (it vectorises). A continuous joint's motion,
    // taken modulo 2 pi, is never larger than its plain difference, so a sample that passes here
    // passes the rule; one that does not (a wrap, or a joint too fast) takes the rule's own loop.
    const double* __restrict q = q_rad.data();
    const double* __restrict prev = q_prev_rad_.data();
    const double* __restrict allowed = allowed_per_s_.data();
    unsigned beyond = 0;
    for (std::size_t j = 0; j < q_rad.size(); ++j) {
      beyond |= static_cast<unsigned>(std::abs(q[j] - prev[j]) > allowed_motion(allowed[j], dt_s));
    }
    if (beyond != 0) {
      out_.detail = too_fast_joint(*cell_, q_rad, q_prev_rad_, joint_period_, allowed_per_s_, dt_s);
    }
  }
  const bool good = out_.detail.empty();
  if (good) cell_->capsules_W(q_rad, fk_state_, capsules_);

  if (!have_sample_) {
    out_.primed = true;
    out_.verdict = WatchdogVerdict{};  // stop
    if (good) {
      watchdog_.prime(capsules_);
      out_.verdict.reason = StopReason::no_history;
    }
  } else if (!good) {
    out_.verdict = watchdog_.step(invalid_, t_s - t_prev_s_);  // stop, invalid_input
  } else {
    const double dt_s = t_s - t_prev_s_;
    // A stale previous sample (stale_history) is treated as none, as after a bad sample: the
    // paper criterion says STOP no_history, the bound criterion takes the joint velocity limits.
    const double t_r = options_.watchdog.response_time_s;
    if (stale_history(dt_s, t_r)) {
      invalidate();
      if (options_.watchdog.criterion == Criterion::paper) {
        out_.detail = "t=" + format_double(t_s) + " is " + format_double(dt_s) +
                      " s after the previous sample, more than the response time " +
                      format_double(t_r) + " s";
      }
    }
    if (options_.watchdog.criterion == Criterion::bound) {
      const std::vector<double>& limits = cell_->velocity_limits();
      for (std::size_t j = 0; j < qdot_radps_.size(); ++j) {
        // Without a good previous sample the measured speed is unknown: use the limit.
        qdot_radps_[j] = options_.bound_from_limits || !previous_good_
                             ? limits[j]
                             : (q_rad[j] - q_prev_rad_[j]) / dt_s;
      }
      cell_speed_bounds(*cell_, capsules_, qdot_radps_, speed_bounds_mps_);
    }
    out_.verdict = watchdog_.step(capsules_, dt_s, speed_bounds_mps_);
  }
  if (good) {
    std::copy(q_rad.begin(), q_rad.end(), q_prev_rad_.begin());
    t_good_s_ = t_s;
    have_good_ = true;
  }
  // A bad time is not a time base for the next sample; a bad joint at a good time is.
  if (std::isfinite(t_s) && (!have_sample_ || t_s > t_prev_s_)) t_prev_s_ = t_s;
  have_sample_ = true;
  previous_good_ = good;
  return out_;
}

}  // namespace capwatch
