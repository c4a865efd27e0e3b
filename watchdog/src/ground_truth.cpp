#include "capwatch/watchdog/ground_truth.hpp"

#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/config_batch.hpp"
#include "capwatch/watchdog/cell_watchdog.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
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
        if (oracle_.distance(batch_.capsule(c, pairs[k].a), batch_.capsule(c, pairs[k].b))
                .distance_m < 0.0) {
          return static_cast<int>(c);
        }
      }
    }
    return -1;
  }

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

// Lower bounds on every pair's signed distance, carried from the last screened grid point along
// the trajectory: with joints interpolated linearly between samples, no point of a capsule moves
// faster than its chain speed bound (cell_speed_bounds with |dq|/dt of the interval), so a pair
// closes at most (s_a + s_b) dt. A grid point at which every bound is above the screen's
// threshold would be screened clear, and is passed over: the first grid point in contact is the
// same as when every point is screened. Cells with prismatic joints have no such bound here.
class ClearanceBounds {
 public:
  ClearanceBounds(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs)
      : cell_(cell), pairs_(pairs), lower_m_(pairs.size(), -kInf) {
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
    interval_ok_ = usable_ && dt_s > 0.0 && all_finite(q0) && all_finite(q1);
    if (!interval_ok_) return;
    for (std::size_t j = 0; j < qdot_.size(); ++j) qdot_[j] = std::abs(q1[j] - q0[j]) / dt_s;
    cell_speed_bounds(cell_, capsules_, qdot_, speed_mps_);
  }
  /// Moves the bounds dt_s forward within the current interval.
  void advance(double dt_s) {
    if (!interval_ok_) return forget();
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      lower_m_[k] -= (speed_mps_[pairs_[k].a] + speed_mps_[pairs_[k].b]) * dt_s;
    }
  }
  /// Every pair is provably farther than the screen's threshold.
  bool clear() const {
    return std::all_of(lower_m_.begin(), lower_m_.end(),
                       [](double d) { return d > kScreenClear_m + kBoundSlack_m; });
  }
  /// A screened point: its distances (empty: unknown) become the bounds.
  void screened(std::span<const double> distance_m) {
    if (distance_m.empty()) return forget();
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      lower_m_[k] = std::isnan(distance_m[k]) ? -kInf : distance_m[k] - kBoundSlack_m;
    }
  }
  void forget() { std::fill(lower_m_.begin(), lower_m_.end(), -kInf); }

 private:
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  const kinematics::Cell& cell_;
  const std::vector<PairIndex>& pairs_;
  std::vector<double> lower_m_;
  std::vector<Capsule> capsules_;
  std::vector<double> qdot_, speed_mps_;
  bool usable_ = true;
  bool interval_ok_ = false;
};

}  // namespace

std::optional<double> first_contact_time(const kinematics::Cell& cell,
                                         const std::vector<PairIndex>& pairs,
                                         const Trajectory& trajectory, int substeps) {
  if (substeps < 1) throw std::invalid_argument("first_contact_time: substeps < 1");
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
    double lo = hit == 0 ? previous : batch_t[static_cast<std::size_t>(hit) - 1];
    double hi = batch_t[static_cast<std::size_t>(hit)];  // clear at lo, contact at hi
    while (hi - lo > 1e-9) {
      const double mid = 0.5 * (lo + hi);
      (contact_at(mid) ? hi : lo) = mid;
    }
    return hi;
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

}  // namespace capwatch
