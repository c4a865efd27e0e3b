#include "capwatch/watchdog/ground_truth.hpp"

#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/reference.hpp"

#include <algorithm>
#include <map>
#include <cmath>
#include <stdexcept>

namespace capwatch {
namespace {

bool all_finite(std::span<const double> q) {
  return std::all_of(q.begin(), q.end(), [](double v) { return std::isfinite(v); });
}

// Ground truth at one instant: `reference` decides, `exact` screens.
class ContactOracle {
 public:
  ContactOracle(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs)
      : cell_(cell), pairs_(pairs), state_(cell.make_state()), caps_(cell.make_capsule_buffer()) {}

  bool in_contact(std::span<const double> q) {
    cell_.capsules_W(q, state_, caps_);
    for (const PairIndex& p : pairs_) {
      const DistanceResult s = screen_.distance(caps_[p.a], caps_[p.b]);
      if (s.ok() && s.distance_m > 1e-6) continue;
      if (oracle_.distance(caps_[p.a], caps_[p.b]).distance_m < 0.0) return true;
    }
    return false;
  }

 private:
  const kinematics::Cell& cell_;
  const std::vector<PairIndex>& pairs_;
  kinematics::CellState state_;
  std::vector<Capsule> caps_;
  ExactBackend screen_;
  ReferenceBackend oracle_;
};

// The first time in [t0, t1] at which `contact_at` holds, on a grid of `step` (t1 itself always a
// grid point) refined by bisection to 1e-9 s; nullopt when none. t0 is taken as clear.
template <class ContactAt>
std::optional<double> first_contact_on(ContactAt&& contact_at, double t0, double t1, double step) {
  if (!(t1 > t0)) return std::nullopt;
  const auto n = static_cast<long>(std::ceil((t1 - t0) / step));
  double previous = t0;
  for (long k = 1; k <= n; ++k) {
    const double t = k == n ? t1 : t0 + (t1 - t0) * static_cast<double>(k) / static_cast<double>(n);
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
  return std::nullopt;
}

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
  auto contact_at = [&](double t) {
    m.joints(stop_t_s, t, m.q);
    return all_finite(m.q) && m.oracle.in_contact(m.q);
  };
  if (contact_at(stop_t_s)) {
    path.contact_t_s = stop_t_s;
  } else {
    path.contact_t_s = first_contact_on(contact_at, stop_t_s, path.rest_t_s, m.step_s);
  }
  return m.memo.emplace(stop_t_s, path).first->second;
}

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

}  // namespace capwatch
