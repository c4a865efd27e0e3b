#include "capwatch/experiments/replay.hpp"

#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/experiments/format.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/kinematics/cell.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace capwatch {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The first joint value that is non-finite or outside its limits, as "r1.q3=nan"; empty when none.
std::string first_invalid_joint(const kinematics::Cell& cell, std::span<const double> q) {
  const auto& lo = cell.lower_limits();
  const auto& hi = cell.upper_limits();
  for (std::size_t j = 0; j < q.size(); ++j) {
    if (std::isfinite(q[j]) && q[j] >= lo[j] && q[j] <= hi[j]) continue;
    for (const auto& r : cell.robots()) {
      if (j >= r.first_joint && j < r.first_joint + r.model.chain().num_joints()) {
        const std::string joint = r.name + ".q" + std::to_string(j - r.first_joint + 1);
        return joint + "=" + format_double(q[j]) +
               (std::isfinite(q[j]) ? " outside [" + format_double(lo[j]) + ", " +
                                          format_double(hi[j]) + "]"
                                    : "");
      }
    }
  }
  return {};
}

bool all_finite(std::span<const double> q) {
  return std::all_of(q.begin(), q.end(), [](double v) { return std::isfinite(v); });
}

// Ground truth at one instant: `reference` decides. `exact` screens first: its agreement with
// `reference` is tested to 1e-12 m, so a pair it places more than 1 um clear of contact cannot be in
// contact for the oracle.
class ContactOracle {
 public:
  ContactOracle(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs)
      : cell_(cell), pairs_(pairs), caps_(cell_.make_capsule_buffer()) {}

  bool in_contact(std::span<const double> q) {
    cell_.capsules_W(q, caps_);
    for (const PairIndex& p : pairs_) {
      const DistanceResult s = screen_.distance(caps_[p.a], caps_[p.b]);
      if (s.ok() && s.distance_m > 1e-6) continue;
      if (oracle_.distance(caps_[p.a], caps_[p.b]).distance_m < 0.0) return true;
    }
    return false;
  }

 private:
  kinematics::Cell cell_;  // a copy: capsules_W writes into the cell's own buffers
  const std::vector<PairIndex>& pairs_;
  std::vector<Capsule> caps_;
  ExactBackend screen_;
  ReferenceBackend oracle_;
};

}  // namespace

std::optional<double> first_contact_time(const kinematics::Cell& cell,
                                         const std::vector<PairIndex>& pairs,
                                         const Trajectory& trajectory, int substeps) {
  if (substeps < 1) throw std::invalid_argument("first_contact_time: substeps < 1");
  const auto& ts = trajectory.t_s;
  if (ts.empty()) return std::nullopt;
  ContactOracle oracle(cell, pairs);
  std::vector<double> q;
  auto contact_at = [&](double t) {
    interpolate(trajectory, t, q);
    return all_finite(q) && oracle.in_contact(q);
  };
  if (contact_at(ts.front())) return ts.front();
  double previous = ts.front();
  for (std::size_t i = 0; i + 1 < ts.size(); ++i) {
    for (int k = 1; k <= substeps; ++k) {
      // The last sub-point is the next sample itself, exactly.
      const double t = k == substeps ? ts[i + 1]
                                     : ts[i] + (ts[i + 1] - ts[i]) * k / static_cast<double>(substeps);
      if (!contact_at(t)) {
        previous = t;
        continue;
      }
      double lo = previous, hi = t;  // clear at lo, contact at hi
      while (hi - lo > 1e-9) {
        const double mid = 0.5 * (lo + hi);
        (contact_at(mid) ? hi : lo) = mid;
      }
      return hi;
    }
  }
  return std::nullopt;
}

std::vector<PairIndex> load_candidates(const kinematics::Cell& cell, const std::string& path) {
  if (!path.empty()) return kinematics::read_candidate_pairs(path, cell.component_names());
  const auto all = kinematics::all_pairs(cell.num_components());
  const auto apart = kinematics::without_always_overlapping(cell, kinematics::without_adjacent(cell, all));
  return kinematics::without_unreachable(cell, apart, 0.0);
}

void cell_speed_bounds(const kinematics::Cell& cell, std::span<const Capsule> capsules,
                       std::span<const double> qdot_radps, std::span<double> out_mps) {
  for (const auto& r : cell.robots()) {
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
    constexpr std::size_t kMaxMoving = 32;
    if (moving > kMaxMoving) {
      throw InputError(chain.source(), 0, "joints",
                       "the bound criterion supports chains of at most 31 joints and a tool");
    }
    std::array<double, kMaxMoving> lengths_buf{}, radii_buf{}, qdot_buf{};
    const std::span<double> lengths(lengths_buf.data(), moving), radii(radii_buf.data(), moving),
        qdot(qdot_buf.data(), moving);
    for (std::size_t k = 0; k < moving; ++k) {
      const Capsule& c = capsules[r.first_component + k];
      lengths[k] = length_m(c);
      radii[k] = c.radius_m;
      if (k < n) qdot[k] = std::abs(qdot_radps[r.first_joint + k]);
    }
    chain_speed_bounds(lengths, radii, qdot, out_mps.subspan(r.first_component, moving));
    if (spec.base) out_mps[r.first_component + moving] = 0.0;  // fixed to the base
  }
}

std::vector<RobotMotionLimits> motion_limits(const kinematics::Cell& cell, double acceleration_per_s) {
  std::vector<RobotMotionLimits> out;
  for (const auto& r : cell.robots()) {
    RobotMotionLimits m;
    m.name = r.name;
    for (const auto& j : r.model.chain().joints()) {
      m.lower_rad.push_back(j.lower);
      m.upper_rad.push_back(j.upper);
      m.velocity_radps.push_back(j.velocity);
      m.acceleration_radps2.push_back(acceleration_per_s * j.velocity);
    }
    out.push_back(std::move(m));
  }
  return out;
}

std::vector<PairIndex> inter_robot_pairs(const kinematics::Cell& cell,
                                         std::span<const PairIndex> pairs) {
  std::vector<PairIndex> out;
  for (const PairIndex& p : pairs) {
    if (cell.robot_of(p.a) != cell.robot_of(p.b)) out.push_back(p);
  }
  return out;
}

void add_cell_validity(const kinematics::Cell& cell_in, const std::vector<PairIndex>& pairs,
                       TrajectoryOptions& options) {
  struct State {
    kinematics::Cell cell;
    std::vector<std::vector<PairIndex>> self_pairs;  // per robot, robot-local capsule indices
    std::vector<kinematics::FkResult> fk;
    std::vector<std::vector<Capsule>> robot_caps;
    std::vector<Capsule> cell_caps;
    std::vector<PairIndex> pairs;
    ExactBackend exact;
  };
  auto st = std::make_shared<State>(State{cell_in, {}, {}, {}, {}, pairs, {}});
  st->cell_caps = st->cell.make_capsule_buffer();
  for (const auto& r : st->cell.robots()) {
    st->fk.push_back(r.model.chain().make_result());
    st->robot_caps.emplace_back(r.model.num_capsules());
    std::vector<PairIndex> mine;
    for (const PairIndex& p : pairs) {
      if (p.a >= r.first_component && p.b >= r.first_component &&
          p.a < r.first_component + r.model.num_capsules() &&
          p.b < r.first_component + r.model.num_capsules()) {
        mine.push_back({static_cast<std::uint32_t>(p.a - r.first_component),
                        static_cast<std::uint32_t>(p.b - r.first_component)});
      }
    }
    st->self_pairs.push_back(std::move(mine));
  }
  options.robot_valid = [st](std::size_t robot, std::span<const double> q) {
    const auto& r = st->cell.robots()[robot];
    r.model.chain().forward(q, r.X_WB, st->fk[robot]);
    r.model.capsules(st->fk[robot], st->robot_caps[robot]);
    const auto& caps = st->robot_caps[robot];
    for (const PairIndex& p : st->self_pairs[robot]) {
      if (!(st->exact.distance(caps[p.a], caps[p.b]).distance_m > 0.0)) return false;
    }
    return true;
  };
  options.start_valid = [st](std::span<const double> q) {
    st->cell.capsules_W(q, st->cell_caps);
    for (const PairIndex& p : st->pairs) {
      if (!(st->exact.distance(st->cell_caps[p.a], st->cell_caps[p.b]).distance_m > 0.0)) {
        return false;
      }
    }
    return true;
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

std::vector<std::string> robot_names(const kinematics::Cell& cell) {
  std::vector<std::string> out;
  for (const auto& r : cell.robots()) out.push_back(r.name);
  return out;
}

std::vector<std::size_t> joints_per_robot(const kinematics::Cell& cell) {
  std::vector<std::size_t> out;
  for (const auto& r : cell.robots()) out.push_back(r.model.chain().num_joints());
  return out;
}

ReplayResult replay(const kinematics::Cell& cell_in, const std::vector<PairIndex>& pairs,
                    const Trajectory& trajectory, const ReplayOptions& options,
                    const Registry& registry,
                    const std::optional<std::optional<double>>& first_contact_t_s) {
  kinematics::Cell cell = cell_in;
  const std::size_t n = cell.num_components();
  Watchdog watchdog(options.watchdog, registry.create(options.backend, options.backend_options),
                    std::make_unique<ExactBackend>(), pairs, n);
  const bool bound = options.watchdog.criterion == Criterion::bound;
  std::vector<Capsule> caps = cell.make_capsule_buffer();
  std::vector<Capsule> invalid(n);
  for (Capsule& c : invalid) c.radius_m = kNaN;  // fails is_valid: the watchdog's own fail-safe
  std::vector<double> bounds(n, 0.0), qdot(cell.num_joints(), 0.0);

  ReplayResult result;
  ReplaySummary& s = result.summary;
  const auto& ts = trajectory.t_s;
  bool previous_valid = false;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    const std::vector<double>& q = trajectory.q_rad[i];
    const std::string bad = first_invalid_joint(cell, q);
    if (bad.empty()) cell.capsules_W(q, caps);
    if (i == 0) {
      if (bad.empty()) watchdog.prime(caps);
      previous_valid = bad.empty();
      continue;
    }
    const double dt = ts[i] - ts[i - 1];
    CycleRecord rec;
    rec.t_s = ts[i];
    if (!bad.empty()) {
      rec.verdict = watchdog.step(invalid, dt);
      rec.detail = bad;
    } else {
      if (bound) {
        const auto& prev = trajectory.q_rad[i - 1];
        for (std::size_t j = 0; j < qdot.size(); ++j) {
          // Without a valid previous sample the measured speed is unknown: use the limit.
          qdot[j] = options.bound_from_limits || !previous_valid ? cell.velocity_limits()[j]
                                                                 : (q[j] - prev[j]) / dt;
        }
        cell_speed_bounds(cell, caps, qdot, bounds);
      }
      rec.verdict = watchdog.step(caps, dt, bounds);
    }
    previous_valid = bad.empty();

    const WatchdogVerdict& v = rec.verdict;
    ++s.cycles;
    s.skipped_pair_cycles += v.skipped;
    s.escalated_pair_cycles += v.escalated;
    s.longest_skip_streak = std::max(s.longest_skip_streak, v.longest_streak);
    if (!std::isnan(v.condition_max)) s.condition_max = std::fmax(s.condition_max, v.condition_max);
    if (v.stop) {
      ++s.stop_cycles;
      if (!s.first_stop_t_s) {
        s.first_stop_t_s = rec.t_s;
        s.first_stop_reason = std::string(to_string(v.reason));
        if (v.deciding_pair >= 0) {
          const PairIndex& p = pairs[static_cast<std::size_t>(v.deciding_pair)];
          s.first_stop_pair = cell.component_names()[p.a] + "-" + cell.component_names()[p.b];
        } else {
          s.first_stop_pair = rec.detail;
        }
      }
    }
    result.cycles.push_back(std::move(rec));
  }

  s.first_contact_t_s = first_contact_t_s
                            ? *first_contact_t_s
                            : first_contact_time(cell, pairs, trajectory, options.ground_truth_substeps);
  const double t_r = options.watchdog.response_time_s;
  const double window = std::isnan(options.false_stop_window_s) ? 2.0 * t_r
                                                                 : options.false_stop_window_s;
  if (s.first_contact_t_s && s.first_stop_t_s) s.lead_time_s = *s.first_contact_t_s - *s.first_stop_t_s;
  // The robots keep moving for t_r after a stop: in time means at least t_r before the contact.
  s.stopped_in_time = !s.first_contact_t_s || (s.first_stop_t_s && s.lead_time_s >= t_r);
  s.false_stop = s.first_stop_t_s &&
                 (!s.first_contact_t_s || *s.first_contact_t_s > *s.first_stop_t_s + window);
  if (s.first_contact_t_s) {
    const double tc = *s.first_contact_t_s;
    s.warned_in_time = std::any_of(result.cycles.begin(), result.cycles.end(), [&](const CycleRecord& c) {
      return c.verdict.stop && c.t_s >= tc - 2.0 * t_r && c.t_s <= tc - t_r;
    });
  }
  return result;
}

}  // namespace capwatch
