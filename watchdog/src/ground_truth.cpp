#include "capwatch/watchdog/ground_truth.hpp"

#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/reference.hpp"

#include <algorithm>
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

}  // namespace capwatch
