#include "capwatch/watchdog/ground_truth.hpp"

#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/config_batch.hpp"
#include "capwatch/watchdog/cell_watchdog.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

namespace capwatch {
namespace {

// A pair the screen places more than this far apart is clear without asking the oracle.
constexpr double kScreenClear_m = 1e-6;
// Slack of a lower bound carried forward from a screened point: exact's error (<= 1e-12 m, tested)
// and the rounding of the bound itself, with room to spare.
constexpr double kBoundSlack_m = 1e-9;

bool all_finite(std::span<const double> q) {
  return std::all_of(q.begin(), q.end(), [](double v) { return std::isfinite(v); });
}

// Ground truth at several instants at once: `exact` screens every pair of every configuration in
// one configuration batch, `reference` decides the pairs the screen does not place clear.
class ContactOracle {
 public:
  ContactOracle(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs)
      : num_joints_(cell.num_joints()),
        batch_(cell, pairs),
        q_(batch_.max_configurations() * num_joints_, 0.0),
        finite_(batch_.max_configurations(), 0),
        screen_m_(batch_.max_configurations() * pairs.size()) {}

  std::size_t max_configurations() const { return batch_.max_configurations(); }

  /// The first of the configurations in q (configuration-major, at most max_configurations()) in
  /// contact, or -1. A configuration with a non-finite joint value is never in contact.
  int first_in_contact(std::span<const double> q) {
    const std::size_t count = q.size() / num_joints_;
    for (std::size_t c = 0; c < count; ++c) {
      const auto qc = q.subspan(c * num_joints_, num_joints_);
      finite_[c] = all_finite(qc) ? 1 : 0;
      // A passed-over configuration still needs capsules in the domain: the home pose.
      std::copy(qc.begin(), qc.end(), q_.begin() + static_cast<std::ptrdiff_t>(c * num_joints_));
      if (!finite_[c]) {
        std::fill_n(q_.begin() + static_cast<std::ptrdiff_t>(c * num_joints_), num_joints_, 0.0);
      }
    }
    batch_.set_configurations(std::span<const double>(q_).first(count * num_joints_));
    const auto pairs = batch_.pairs();
    const std::span<double> screen = std::span<double>(screen_m_).first(count * pairs.size());
    batch_.signed_distances(screen_, screen);
    for (std::size_t c = 0; c < count; ++c) {
      if (!finite_[c]) continue;
      for (std::size_t k = 0; k < pairs.size(); ++k) {
        const double s = screen[c * pairs.size() + k];
        if (!std::isnan(s) && s > kScreenClear_m) continue;
        const Capsule& a = batch_.capsule(c, pairs[k].a);
        const Capsule& b = batch_.capsule(c, pairs[k].b);
        const DistanceResult r = oracle_.distance(a, b);
        // No answer is no judgement: only a capsule outside the domain has none, at a point between
        // two judged samples of a model whose limits let a capsule leave it (first_unjudged_sample
        // ends the ground truth at such a sample). Never taken as clear.
        if (!r.ok()) {
          throw InputError("ground truth", "no distance for a configuration between two samples (a "
                                           "capsule outside the capsule domain): cannot judge the "
                                           "run");
        }
        if (r.distance_m < 0.0) return static_cast<int>(c);
      }
    }
    return -1;
  }

  /// One configuration (q of cell.num_joints() values) in contact.
  bool in_contact(std::span<const double> q) { return first_in_contact(q) == 0; }

  /// Screen distances of configuration c of the last batch (one per pair; NaN = unknown), or none
  /// when its joint values were not finite.
  std::span<const double> screen(std::size_t c) const {
    if (!finite_[c]) return {};
    return std::span<const double>(screen_m_).subspan(c * batch_.pairs().size(),
                                                      batch_.pairs().size());
  }

 private:
  std::size_t num_joints_;
  kinematics::ConfigurationBatch batch_;
  std::vector<double> q_;
  std::vector<unsigned char> finite_;
  std::vector<double> screen_m_;
  ExactBackend screen_;
  ReferenceBackend oracle_;
};

// The first time in (lo, hi] at which `contact_at` holds, to 1e-9 s, by bisection; clear at lo,
// contact at hi.
template <class ContactAt>
double bisect_contact(ContactAt&& contact_at, double lo, double hi) {
  while (hi - lo > 1e-9) {
    const double mid = 0.5 * (lo + hi);
    // Times of 2^23 s and more (epoch timestamps) are spaced wider than 1e-9 s: once no double
    // lies between lo and hi, the bracket is as narrow as it gets.
    if (!(mid > lo && mid < hi)) break;
    (contact_at(mid) ? hi : lo) = mid;
  }
  return hi;
}

// The first time in [t0, t1] at which the joints `joints_at(t, q)` gives are in contact, on a grid
// of `step` (t1 itself always a grid point) refined by bisection; nullopt when none. t0 is taken as
// clear. The grid points are screened max_configurations() at a time, in one configuration batch:
// the first one in contact is the one a walk of single points would find, and the bisection
// starts from the grid point before it as that walk's would.
template <class JointsAt>
std::optional<double> first_contact_on(ContactOracle& oracle, JointsAt&& joints_at, double t0,
                                       double t1, double step) {
  if (!(t1 > t0)) return std::nullopt;
  const auto n = static_cast<long>(std::ceil((t1 - t0) / step));
  const std::size_t lanes = oracle.max_configurations();
  std::vector<double> q, batch_q, batch_t;
  batch_t.reserve(lanes);
  auto grid = [&](long k) {
    return k == n ? t1 : t0 + (t1 - t0) * static_cast<double>(k) / static_cast<double>(n);
  };
  for (long first = 1; first <= n; first += static_cast<long>(lanes)) {
    const long last = std::min<long>(n, first + static_cast<long>(lanes) - 1);
    batch_t.clear();
    batch_q.clear();
    for (long k = first; k <= last; ++k) {
      batch_t.push_back(grid(k));
      joints_at(batch_t.back(), q);
      batch_q.insert(batch_q.end(), q.begin(), q.end());
    }
    const int hit = oracle.first_in_contact(batch_q);
    if (hit < 0) continue;
    const long k = first + hit;
    return bisect_contact(
        [&](double t) {
          joints_at(t, q);
          return oracle.in_contact(q);
        },
        k == 1 ? t0 : grid(k - 1), batch_t[static_cast<std::size_t>(hit)]);
  }
  return std::nullopt;
}

// Lower bounds on every pair's signed distance, carried from the last screened grid point along
// the trajectory: with joints interpolated linearly between samples, no point of a capsule moves
// faster than its chain speed bound (cell_speed_bounds with |dq|/dt of the interval), so a pair
// closes at most (s_a + s_b) dt. A grid point at which every bound is above the screen's
// threshold would be screened clear, and is passed over: the first grid point in contact is the
// same as when every point is screened. Cells with prismatic joints have no such bound here.
//
// Within one sample interval every pair closes at a constant rate, so the bounds are not moved at
// every grid point: the time since they were last brought up to date is, and is compared with the
// horizon, the earliest time at which any pair's bound could reach the threshold. The bounds
// themselves are brought up to date only where the rates change (a new interval) or a screened
// point replaces them.
class ClearanceBounds {
 public:
  ClearanceBounds(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs)
      : cell_(cell), pairs_(pairs), lower_m_(pairs.size(), -kInf), closing_mps_(pairs.size(), 0.0) {
    for (const auto& r : cell.robots()) {
      for (const auto& j : r.model.chain().joints()) {
        usable_ = usable_ && j.type != kinematics::JointType::prismatic;
      }
    }
    capsules_ = cell.make_capsule_buffer();
    kinematics::CellState state = cell.make_state();
    cell.capsules_W(std::vector<double>(cell.num_joints(), 0.0), state, capsules_);  // rigid lengths
    qdot_.assign(cell.num_joints(), 0.0);
    speed_mps_.assign(cell.num_components(), 0.0);
    if (usable_) {
      try {  // chains the lever-arm bound does not cover are screened at every point
        cell_speed_bounds(cell_, capsules_, qdot_, speed_mps_);
      } catch (const InputError&) {
        usable_ = false;
      }
    }
  }

  /// The joint speeds of the interval from q0 to q1 (dt_s apart); false when not finite.
  void set_interval(std::span<const double> q0, std::span<const double> q1, double dt_s) {
    settle();
    interval_ok_ = usable_ && dt_s > 0.0 && all_finite(q0) && all_finite(q1);
    if (!interval_ok_) return;
    for (std::size_t j = 0; j < qdot_.size(); ++j) qdot_[j] = std::abs(q1[j] - q0[j]) / dt_s;
    cell_speed_bounds(cell_, capsules_, qdot_, speed_mps_);
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      closing_mps_[k] = speed_mps_[pairs_[k].a] + speed_mps_[pairs_[k].b];
    }
    find_horizon();
  }
  /// Moves the bounds dt_s forward within the current interval.
  void advance(double dt_s) {
    if (!interval_ok_) return forget();
    elapsed_s_ += dt_s;
  }
  /// Every pair is provably farther than the screen's threshold.
  bool clear() const { return elapsed_s_ < horizon_s_; }
  /// A screened point: its distances (empty: unknown) become the bounds.
  void screened(std::span<const double> distance_m) {
    if (distance_m.empty()) return forget();
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      lower_m_[k] = std::isnan(distance_m[k]) ? -kInf : distance_m[k] - kBoundSlack_m;
    }
    elapsed_s_ = 0.0;
    find_horizon();
  }
  void forget() {
    std::fill(lower_m_.begin(), lower_m_.end(), -kInf);
    elapsed_s_ = 0.0;
    horizon_s_ = -kInf;
  }

 private:
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  static constexpr double kThreshold_m = kScreenClear_m + kBoundSlack_m;

  // Moves every bound by the time elapsed at the current rates.
  void settle() {
    if (elapsed_s_ == 0.0) return;
    for (std::size_t k = 0; k < pairs_.size(); ++k) lower_m_[k] -= closing_mps_[k] * elapsed_s_;
    elapsed_s_ = 0.0;
  }
  // The earliest time from now at which a bound closing at its rate could be at the threshold:
  // -inf when one already is, or its bound or rate is unknown (NaN, e.g. an infinite speed times a
  // zero lever), +inf when none closes.
  void find_horizon() {
    double horizon = kInf;
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      const double room = lower_m_[k] - kThreshold_m;
      const double rate = closing_mps_[k];
      if (!(room > 0.0) || !(rate >= 0.0)) {
        horizon = -kInf;
        break;
      }
      if (rate > 0.0) horizon = std::min(horizon, room / rate);
    }
    horizon_s_ = horizon;
  }

  const kinematics::Cell& cell_;
  const std::vector<PairIndex>& pairs_;
  std::vector<double> lower_m_;
  std::vector<double> closing_mps_;  // s_a + s_b of the current interval
  std::vector<Capsule> capsules_;
  std::vector<double> qdot_, speed_mps_;
  double elapsed_s_ = 0.0;   // since the bounds were last brought up to date
  double horizon_s_ = -kInf;  // clear while elapsed_s_ is below this
  bool usable_ = true;
  bool interval_ok_ = false;
};

}  // namespace

struct BrakingGroundTruth::Impl {
  const kinematics::Cell& cell;
  const Trajectory& trajectory;
  BrakingModel model;
  double step_s = 0.0;
  std::vector<double> deceleration;  // rad/s^2 per cell joint (0: stops at once)
  ContactOracle oracle;
  std::map<double, BrakingPath> memo;
  std::vector<double> q;

  Impl(const kinematics::Cell& c, const std::vector<PairIndex>& pairs, const Trajectory& traj,
       const BrakingModel& m, int substeps)
      : cell(c), trajectory(traj), model(m), oracle(c, pairs) {
    const auto& ts = traj.t_s;
    const double period = ts.size() > 1 ? (ts.back() - ts.front()) / static_cast<double>(ts.size() - 1)
                                        : 1.0;
    step_s = period / static_cast<double>(substeps);
    for (double v : c.velocity_limits()) deceleration.push_back(m.deceleration_per_s * v);
  }

  // Where braking starts (t_stop + t_r, held at the trajectory's end), the joints there and their
  // velocities (the slope of the sample interval holding that time; 0 past the end).
  double brake_start(double stop_t, std::vector<double>& q0, std::vector<double>& v) const {
    const auto& ts = trajectory.t_s;
    const double tb = stop_t + model.response_time_s;
    interpolate(trajectory, tb, q0);
    v.assign(q0.size(), 0.0);
    if (tb < ts.back()) {
      const auto it = std::upper_bound(ts.begin(), ts.end(), tb);
      const std::size_t i = static_cast<std::size_t>(std::max<std::ptrdiff_t>(it - ts.begin(), 1)) - 1;
      const double dt = ts[i + 1] - ts[i];
      for (std::size_t j = 0; j < v.size(); ++j) {
        v[j] = (trajectory.q_rad[i + 1][j] - trajectory.q_rad[i][j]) / dt;
      }
    }
    return tb;
  }

  double rest_after(double tb, const std::vector<double>& v) const {
    double rest = tb;
    for (std::size_t j = 0; j < v.size(); ++j) {
      if (deceleration[j] > 0.0 && std::isfinite(v[j])) {
        rest = std::max(rest, tb + std::abs(v[j]) / deceleration[j]);
      }
    }
    return rest;
  }

  void joints(double stop_t, double t, std::vector<double>& out) const {
    std::vector<double> q0, v;
    const double tb = brake_start(stop_t, q0, v);
    if (t <= tb) {
      interpolate(trajectory, std::max(t, stop_t), out);
      return;
    }
    out = q0;
    for (std::size_t j = 0; j < out.size(); ++j) {
      if (!(deceleration[j] > 0.0) || !std::isfinite(v[j])) continue;
      const double tau = std::min(t - tb, std::abs(v[j]) / deceleration[j]);
      out[j] += v[j] * tau - 0.5 * std::copysign(deceleration[j], v[j]) * tau * tau;
    }
  }
};

BrakingGroundTruth::BrakingGroundTruth(const kinematics::Cell& cell,
                                       const std::vector<PairIndex>& pairs,
                                       const Trajectory& trajectory, const BrakingModel& model,
                                       int substeps) {
  if (substeps < 1) throw std::invalid_argument("BrakingGroundTruth: substeps < 1");
  impl_ = std::make_unique<Impl>(cell, pairs, trajectory, model, substeps);
}

BrakingGroundTruth::~BrakingGroundTruth() = default;

void BrakingGroundTruth::braked_joints(double stop_t_s, double t_s, std::vector<double>& q_out) const {
  impl_->joints(stop_t_s, t_s, q_out);
}

const BrakingPath& BrakingGroundTruth::after_stop(double stop_t_s) {
  Impl& m = *impl_;
  const auto found = m.memo.find(stop_t_s);
  if (found != m.memo.end()) return found->second;
  std::vector<double> q0, v;
  const double tb = m.brake_start(stop_t_s, q0, v);
  BrakingPath path;
  path.rest_t_s = m.rest_after(tb, v);
  auto joints_at = [&](double t, std::vector<double>& q) { m.joints(stop_t_s, t, q); };
  joints_at(stop_t_s, m.q);
  if (m.oracle.in_contact(m.q)) {
    path.contact_t_s = stop_t_s;
  } else {
    path.contact_t_s = first_contact_on(m.oracle, joints_at, stop_t_s, path.rest_t_s, m.step_s);
  }
  return m.memo.emplace(stop_t_s, path).first->second;
}

std::optional<UnjudgedSample> first_unjudged_sample(const kinematics::Cell& cell,
                                                    const Trajectory& trajectory) {
  // Inside the limits, the capsules of a model whose reach the domain bounds are valid: only
  // other models need the forward kinematics of every sample (and its state and buffer).
  std::optional<kinematics::CellState> state;
  std::vector<Capsule> capsules;
  if (!cell.capsules_stay_in_domain()) {
    state = cell.make_state();
    capsules = cell.make_capsule_buffer();
  }
  for (std::size_t i = 0; i < trajectory.q_rad.size(); ++i) {
    std::string detail = first_invalid_joint(cell, trajectory.q_rad[i]);
    if (detail.empty() && state) {
      cell.capsules_W(trajectory.q_rad[i], *state, capsules);
      for (std::size_t c = 0; c < capsules.size(); ++c) {
        if (!is_valid(capsules[c])) {
          detail = cell.component_names()[c] + " outside the capsule domain";
          break;
        }
      }
    }
    if (!detail.empty()) return UnjudgedSample{i, std::move(detail)};
  }
  return std::nullopt;
}

std::optional<double> first_contact_time(const kinematics::Cell& cell,
                                         const std::vector<PairIndex>& pairs,
                                         const Trajectory& trajectory, int substeps) {
  if (substeps < 1) throw std::invalid_argument("first_contact_time: substeps < 1");
  // Only the samples before the first unjudged one, and the intervals between them, are walked:
  // on a copy that ends there, so that interpolating at its last sample's time is that sample
  // (in the whole trajectory, the interval towards the unjudged sample with weight 0: NaN).
  if (const std::optional<UnjudgedSample> unjudged = first_unjudged_sample(cell, trajectory)) {
    const auto k = static_cast<std::ptrdiff_t>(unjudged->index);
    const Trajectory judged{trajectory.robot_names, trajectory.joints_per_robot,
                            {trajectory.t_s.begin(), trajectory.t_s.begin() + k},
                            {trajectory.q_rad.begin(), trajectory.q_rad.begin() + k}};
    return first_contact_time(cell, pairs, judged, substeps);
  }
  const auto& ts = trajectory.t_s;
  if (ts.empty()) return std::nullopt;
  ContactOracle oracle(cell, pairs);
  ClearanceBounds bounds(cell, pairs);
  const std::size_t n = cell.num_joints();
  std::vector<double> q;
  auto contact_at = [&](double t) {
    interpolate(trajectory, t, q);
    return oracle.first_in_contact(q) == 0;
  };
  if (contact_at(ts.front())) return ts.front();
  bounds.screened(oracle.screen(0));
  // The grid points in time order. A point the bounds prove clear is passed over; otherwise it and
  // the next points up to max_configurations() are screened in one batch. The first one in contact
  // ends the walk, and bisection refines between it and the grid point before.
  double previous = ts.front();
  std::vector<double> batch_t;
  std::vector<double> batch_q;
  batch_t.reserve(oracle.max_configurations());
  batch_q.reserve(oracle.max_configurations() * n);
  auto flush = [&]() -> std::optional<double> {
    if (batch_t.empty()) return std::nullopt;
    const int hit = oracle.first_in_contact(batch_q);
    if (hit < 0) {
      previous = batch_t.back();
      bounds.screened(oracle.screen(batch_t.size() - 1));
      batch_t.clear();
      batch_q.clear();
      return std::nullopt;
    }
    return bisect_contact(contact_at,
                          hit == 0 ? previous : batch_t[static_cast<std::size_t>(hit) - 1],
                          batch_t[static_cast<std::size_t>(hit)]);
  };
  double last_t = ts.front();  // the grid point before the current one
  for (std::size_t i = 0; i + 1 < ts.size(); ++i) {
    bounds.set_interval(trajectory.q_rad[i], trajectory.q_rad[i + 1], ts[i + 1] - ts[i]);
    for (int k = 1; k <= substeps; ++k) {
      // The last sub-point is the next sample itself, exactly.
      const double t = k == substeps ? ts[i + 1]
                                     : ts[i] + (ts[i + 1] - ts[i]) * k / static_cast<double>(substeps);
      bounds.advance(t - last_t);
      last_t = t;
      if (batch_t.empty() && bounds.clear()) {
        previous = t;
        continue;
      }
      interpolate(trajectory, t, q);
      batch_t.push_back(t);
      batch_q.insert(batch_q.end(), q.begin(), q.end());
      if (batch_t.size() == oracle.max_configurations()) {
        if (const auto hit = flush()) return hit;
      }
    }
  }
  return flush();
}

TrajectoryTruth::TrajectoryTruth(const kinematics::Cell& cell, const std::vector<PairIndex>& judged,
                                 const Trajectory& trajectory, int substeps,
                                 const std::optional<BrakingModel>& braking_model)
    : first_contact_t_s(first_contact_time(cell, judged, trajectory, substeps)) {
  if (braking_model) braking.emplace(cell, judged, trajectory, *braking_model, substeps);
}

}  // namespace capwatch
