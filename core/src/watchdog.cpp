#include "capwatch/core/watchdog.hpp"

#include "capwatch/core/cpu_clones.hpp"
#include "capwatch/core/enum_names.hpp"
#include "capwatch/core/lean_batch.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>

namespace capwatch {
namespace {

constexpr std::array<std::pair<Criterion, std::string_view>, 2> kCriteria{
    {{Criterion::paper, "paper"}, {Criterion::bound, "bound"}}};
constexpr std::array<std::pair<SkipPolicy, std::string_view>, 3> kPolicies{
    {{SkipPolicy::previous, "previous"}, {SkipPolicy::fallback, "fallback"}, {SkipPolicy::stop, "stop"}}};
constexpr std::array<std::pair<StopReason, std::string_view>, 6> kReasons{{
    {StopReason::none, "none"},
    {StopReason::predicted_contact, "predicted_contact"},
    {StopReason::skipped_pair, "skipped_pair"},
    {StopReason::invalid_input, "invalid_input"},
    {StopReason::no_history, "no_history"},
    {StopReason::backend_failure, "backend_failure"},
}};

// margins_ and required_m_ hold whole blocks of kPairBlock pairs, padded as a CapsuleBuffer's
// arrays are (whole vectors of the widest CPU level), so that eq. (3)'s square-root pass and the
// search for the smallest margin run whole vectors: the padding's margins are +inf, never the
// smallest, and never written; its right sides are computed from |dv|^2 = 0 and never read.
constexpr std::size_t kPairBlock = CapsuleBuffer::kPadding;
static_assert(kPairBlock > 0 && (kPairBlock & (kPairBlock - 1)) == 0,
              "the smallest margin's running minima are halved down to one");

bool is_skip(Status s) {
  return s == Status::ill_conditioned || s == Status::parallel || s == Status::degenerate;
}

}  // namespace

std::string_view to_string(Criterion c) { return name_of(kCriteria, c); }
std::string_view to_string(SkipPolicy p) { return name_of(kPolicies, p); }
std::string_view to_string(StopReason r) { return name_of(kReasons, r); }
std::optional<Criterion> criterion_from_string(std::string_view s) {
  return value_of<Criterion>(kCriteria, s);
}
std::optional<SkipPolicy> skip_policy_from_string(std::string_view s) {
  return value_of<SkipPolicy>(kPolicies, s);
}

namespace {

// Eq. (5) for one capsule from its stored quantities: its endpoint p1, its direction d = p1 - p0,
// |d|^2 and the largest magnitude of its endpoints' coordinates. Both cases are computed and one is
// chosen, so that a loop over capsules has no branch (a sphere's quotient r / 0 is discarded).
// critical_point(), the cycle's passes over the capsules and prime() all come here.
[[gnu::always_inline]] inline void critical_point_of(const double p1[3], const double d[3],
                                                     double length_sq, double radius,
                                                     double max_abs, double out[3]) {
  const double length = std::sqrt(length_sq);
  const double noise = 64.0 * std::numeric_limits<double>::epsilon() * max_abs;
  const bool sphere = !(length > noise);
  const double scale = radius / length;
  for (int k = 0; k < 3; ++k) out[k] = sphere ? p1[k] : p1[k] + scale * d[k];
}

// The largest |coordinate| of a capsule's endpoints, the scale of eq. (5)'s noise test: in any
// order, as the maximum of non-negative finite values is exact. By value (std::max returns a
// reference, whose loads keep a loop of it from vectorising).
[[gnu::always_inline]] inline double largest_magnitude(double p0x, double p0y, double p0z,
                                                       double p1x, double p1y, double p1z) {
  const auto larger = [](double a, double b) { return a < b ? b : a; };
  return larger(larger(larger(std::abs(p0x), std::abs(p0y)), std::abs(p0z)),
                larger(larger(std::abs(p1x), std::abs(p1y)), std::abs(p1z)));
}

[[gnu::always_inline]] inline void critical_point_of(const Capsule& c, double out[3]) {
  const double d[3] = {c.p1_W.x() - c.p0_W.x(), c.p1_W.y() - c.p0_W.y(), c.p1_W.z() - c.p0_W.z()};
  const double max_abs = largest_magnitude(c.p0_W.x(), c.p0_W.y(), c.p0_W.z(), c.p1_W.x(),
                                           c.p1_W.y(), c.p1_W.z());
  critical_point_of(c.p1_W.data(), d, d[0] * d[0] + d[1] * d[1] + d[2] * d[2], c.radius_m, max_abs,
                    out);
}

// Eq. (5) of every capsule, from the capsules (prime(), and the cycles of a backend without the
// lean path) or from the lean path's buffer, whose arrays hold d and |d|^2 already.
[[gnu::always_inline]] inline void critical_points(std::span<const Capsule> capsules,
                                                   detail::PointArrays& out) {
  for (std::size_t i = 0; i < capsules.size(); ++i) {
    double p[3];
    critical_point_of(capsules[i], p);
    for (int k = 0; k < 3; ++k) out.axis(k)[i] = p[k];
  }
}

// The loop over the buffer's arrays, a function of its own (compiled per CPU level) so that its
// arrays are restrict parameters: inlined into the cycle, it does not vectorise.
CAPWATCH_CPU_CLONES
void critical_points_of_arrays(std::size_t count, const double* __restrict p0x,
                               const double* __restrict p0y, const double* __restrict p0z,
                               const double* __restrict p1x, const double* __restrict p1y,
                               const double* __restrict p1z, const double* __restrict dx,
                               const double* __restrict dy, const double* __restrict dz,
                               const double* __restrict dd, const double* __restrict radius,
                               double* __restrict cx, double* __restrict cy,
                               double* __restrict cz) {
  for (std::size_t i = 0; i < count; ++i) {
    const double max_abs = largest_magnitude(p0x[i], p0y[i], p0z[i], p1x[i], p1y[i], p1z[i]);
    const double p1[3] = {p1x[i], p1y[i], p1z[i]};
    const double d[3] = {dx[i], dy[i], dz[i]};
    double p[3];
    critical_point_of(p1, d, dd[i], radius[i], max_abs, p);
    cx[i] = p[0];
    cy[i] = p[1];
    cz[i] = p[2];
  }
}

// Over the padding too (zeros: points at the origin), so that the loop runs whole vectors.
void critical_points(const CapsuleBuffer& buffer, detail::PointArrays& out) {
  critical_points_of_arrays(out.stride, buffer.p0_W(0), buffer.p0_W(1), buffer.p0_W(2),
                            buffer.p1_W(0), buffer.p1_W(1), buffer.p1_W(2), buffer.d_W(0),
                            buffer.d_W(1), buffer.d_W(2), buffer.length_sq_m2(),
                            buffer.radius_m(), out.axis(0), out.axis(1), out.axis(2));
}

// The paper criterion's |dv|^2 of every pair, where dv is the difference of its two capsules'
// displacements (eq. (4) times dT). A pair reads six numbers of two capsules anywhere in the
// arrays; read one at a time, that loop was bound by its loads (six a pair, plus the indices). So
// each capsule's displacement is stored as one 32-byte record (x, y, z, 0), read with one aligned
// load, and four pairs' squared components are transposed in registers into x, y and z vectors.
// The operations are those of one pair at a time, in Eigen's squaredNorm order
// ((ex ex + ey ey) + ez ez, nothing fused in this file), so the bits are too; the fourth component
// is never added.
using Record4 = double __attribute__((vector_size(32)));
static_assert(sizeof(Record4) == 4 * sizeof(double));

[[gnu::always_inline]] inline void displacement_records(const detail::PointArrays& now,
                                                        const detail::PointArrays& prev,
                                                        double* __restrict records) {
  const double *nx = now.axis(0), *ny = now.axis(1), *nz = now.axis(2);
  const double *px = prev.axis(0), *py = prev.axis(1), *pz = prev.axis(2);
  for (std::size_t k = 0; k < now.n; ++k) {
    records[4 * k] = nx[k] - px[k];
    records[4 * k + 1] = ny[k] - py[k];
    records[4 * k + 2] = nz[k] - pz[k];  // records[4 k + 3] stays 0
  }
}

// out[i] = |dv|^2 of pairs[i], for count pairs, a multiple of four (the padding pairs are {0, 0}:
// |dv|^2 = 0).
[[gnu::always_inline]] inline void squared_relative_displacements(
    const Record4* __restrict records, const PairIndex* __restrict pairs, std::size_t count,
    double* __restrict out) {
  for (std::size_t i = 0; i < count; i += 4) {
    const PairIndex* p = pairs + i;
    Record4 sq[4];  // pair j's (ex^2, ey^2, ez^2, 0)
    for (int j = 0; j < 4; ++j) {
      const Record4 e = records[p[j].a] - records[p[j].b];
      sq[j] = e * e;
    }
    const Record4 xz01 = __builtin_shufflevector(sq[0], sq[1], 0, 4, 2, 6);  // x0 x1 z0 z1
    const Record4 y01 = __builtin_shufflevector(sq[0], sq[1], 1, 5, 3, 7);   // y0 y1 0 0
    const Record4 xz23 = __builtin_shufflevector(sq[2], sq[3], 0, 4, 2, 6);
    const Record4 y23 = __builtin_shufflevector(sq[2], sq[3], 1, 5, 3, 7);
    const Record4 x = __builtin_shufflevector(xz01, xz23, 0, 1, 4, 5);
    const Record4 y = __builtin_shufflevector(y01, y23, 0, 1, 4, 5);
    const Record4 z = __builtin_shufflevector(xz01, xz23, 2, 3, 6, 7);
    const Record4 sum = (x + y) + z;
    std::memcpy(out + i, &sum, sizeof sum);
  }
}

}  // namespace

Eigen::Vector3d critical_point(const Capsule& c) {
  Eigen::Vector3d p;
  critical_point_of(c, p.data());
  return p;
}

void chain_speed_bounds(std::span<const double> lengths_m, std::span<const double> radii_m,
                        std::span<const double> qdot_max_radps, std::span<double> out_mps) {
  const std::size_t n = lengths_m.size();
  if (radii_m.size() != n || out_mps.size() != n || qdot_max_radps.size() < n) {
    throw std::invalid_argument("chain_speed_bounds: mismatched sizes");
  }
  for (std::size_t k = 0; k < n; ++k) {
    double bound = 0.0;
    double lever_m = radii_m[k];  // sum_{i=j..k} length_i + radius_k, grown as j walks down
    for (std::size_t j = k + 1; j-- > 0;) {
      lever_m += lengths_m[j];
      bound += std::abs(qdot_max_radps[j]) * lever_m;
    }
    out_mps[k] = bound;
  }
}

Watchdog::Watchdog(WatchdogConfig config, std::unique_ptr<DistanceBackend> backend,
                   std::unique_ptr<DistanceBackend> fallback, std::vector<PairIndex> pairs,
                   std::size_t num_capsules)
    : config_(config),
      backend_(std::move(backend)),
      fallback_(std::move(fallback)),
      pairs_(std::move(pairs)),
      num_capsules_(num_capsules),
      distance_m_(pairs_.size(), DistanceResult::kNaN),
      status_(pairs_.size(), Status::failed),
      margins_(CapsuleBuffer::padded_size(pairs_.size()),
               std::numeric_limits<double>::infinity()),
      required_m_(CapsuleBuffer::padded_size(pairs_.size()), 0.0),
      used_m_(pairs_.size(), DistanceResult::kNaN),
      state_(pairs_.size()),
      answered_m_(pairs_.size(), DistanceResult::kNaN),
      crit_prev_W_(num_capsules),
      crit_now_W_(num_capsules),
      crit_step_W_(4 * num_capsules, 0.0) {
  static_assert(kPairBlock % 4 == 0, "the |dv|^2 pass takes four pairs at a time");
  forget_margins();  // the pairs' margins NaN, the padding's +inf
  padded_pairs_ = pairs_;
  padded_pairs_.resize(required_m_.size(), PairIndex{0, 0});  // |dv|^2 = 0: the padding's S
  if (!backend_) throw std::invalid_argument("Watchdog: no backend");
  for (const PairIndex& p : pairs_) {
    if (p.a >= num_capsules_ || p.b >= num_capsules_) {
      throw std::invalid_argument("Watchdog: pair index out of range");
    }
  }
  // Finite too: an infinite t_r makes a still pair's velocity term inf * 0 = NaN, a margin that
  // never decides, and so a GO that no distance justifies.
  if (!(config_.response_time_s >= 0.0) || !(config_.safety_m >= 0.0) ||
      !std::isfinite(config_.response_time_s) || !std::isfinite(config_.safety_m)) {
    throw std::invalid_argument(
        "Watchdog: response time and safety reserve must be finite and >= 0");
  }
  by_distance_ = backend_->capabilities().separation_distance;
  lean_ = lean_batch_suffices(backend_->capabilities());
  if (lean_) {
    buffer_.resize(num_capsules_);  // sized once: assign() in step() then never allocates
  } else {
    results_.resize(pairs_.size());
  }
}

void Watchdog::reset() {
  have_history_ = false;
  all_answered_ = false;
  for (PairState& s : state_) s = PairState{};
}

void Watchdog::forget_history() {
  have_history_ = false;
  // The skip policy `previous` reuses a pair's last distance for one skipped cycle, lowered under
  // the bound criterion by what the pair can close in its age. Across invalid or stale samples
  // that distance is older than any age counts (an invalid cycle has no speeds to age it by): a
  // reuse of it answered GO at a distance seconds old. So it is forgotten; the streaks stay.
  if (all_answered_) {  // the states are the last all-answered cycle's distances: written out
    for (PairState& s : state_) s = PairState{};
    all_answered_ = false;
    return;
  }
  for (PairState& s : state_) s.last_distance_m = DistanceResult::kNaN;
}

bool Watchdog::valid_input(std::span<const Capsule> capsules) const {
  if (capsules.size() != num_capsules_) return false;
  return std::all_of(capsules.begin(), capsules.end(), [](const Capsule& c) { return is_valid(c); });
}

void Watchdog::prime(std::span<const Capsule> capsules) {
  have_history_ = valid_input(capsules);
  if (!have_history_) return;
  critical_points(capsules, crit_prev_W_);
}

// Kept whole: every per-pair decision of the hot path in one function, in passes over the pairs
// (velocity terms, distances, the skip state of each pair, the margins of eq. (3)) so that the
// common cycle, in which every pair has an answer, runs through short loops without branches.
// Allocation-free.
//
// Compiled three times, for x86-64-v4 (AVX-512), x86-64-v3 (AVX2) and the baseline, and the loader
// picks the one the CPU runs (cpu_clones.hpp): the passes' square roots and quotients then go
// through vectors as wide as the CPU has. Every clone computes the same bits: the operations are
// IEEE ones rounded alike at any width (+, -, *, /, sqrt; the minimum is the x86 min, which is
// a < b ? a : b), nothing is fused (-ffp-contract=off for this file) or reordered (no fast-math).
CAPWATCH_CPU_CLONES
WatchdogVerdict Watchdog::step(std::span<const Capsule> capsules, double dt_s,
                               std::span<const double> speed_bounds_mps) {
  WatchdogVerdict v;  // stop, invalid_input
  const bool paper = config_.criterion == Criterion::paper;
  const bool bounds_ok =
      paper || (speed_bounds_mps.size() == num_capsules_ &&
                std::all_of(speed_bounds_mps.begin(), speed_bounds_mps.end(),
                            [](double s) { return s >= 0.0 && std::isfinite(s); }));
  // The lean path stores the capsules in its buffer first, which checks each one (is_valid) once.
  const bool capsules_ok = lean_ && capsules.size() == num_capsules_
                               ? (buffer_.assign(capsules), buffer_.all_valid())
                               : valid_input(capsules);
  if (!capsules_ok || !(dt_s > 0.0) || !std::isfinite(dt_s) || !bounds_ok) {
    forget_margins();
    forget_history();  // the next cycle must not difference against, or reuse across, a bad sample
    return v;
  }
  if (lean_) {
    critical_points(buffer_, crit_now_W_);  // from the quantities the buffer has computed already
  } else {
    critical_points(capsules, crit_now_W_);
  }
  if (paper && !have_history_) {
    forget_margins();
    std::swap(crit_prev_W_, crit_now_W_);
    have_history_ = true;
    v.reason = StopReason::no_history;
    return v;
  }

  const double twice_response_s = 2.0 * config_.response_time_s;
  const double safety_m = config_.safety_m;
  // The right side of eq. (3) of every pair, S + velocity term, in passes of their own ahead of the
  // per-pair decisions: the square roots and quotients of consecutive pairs then go through the
  // vector units together (the same operations as one pair at a time, so the same values).
  if (paper) {  // each capsule's displacement once, rather than once per pair it is in
    displacement_records(crit_now_W_, crit_prev_W_, crit_step_W_.data());
    squared_relative_displacements(reinterpret_cast<const Record4*>(crit_step_W_.data()),
                                   padded_pairs_.data(), padded_pairs_.size(), required_m_.data());
    // S + 2 t_r |dv| / dT, with |dv| = sqrt(|dv|^2) as Eigen's norm() forms it; the padding too.
    for (std::size_t b = 0; b < required_m_.size(); b += kPairBlock) {
      double* r = required_m_.data() + b;
      for (std::size_t k = 0; k < kPairBlock; ++k) {
        r[k] = safety_m + twice_response_s * std::sqrt(r[k]) / dt_s;
      }
    }
  } else {
    for (std::size_t i = 0; i < pairs_.size(); ++i) {
      required_m_[i] = safety_m + (speed_bounds_mps[pairs_[i].a] + speed_bounds_mps[pairs_[i].b]) *
                                      (config_.response_time_s + dt_s);
    }
  }

  const bool by_distance = by_distance_;
  double condition_max = WatchdogVerdict::kNaN;
  bool all_ok = false;  // every pair has an answer (status ok)
  if (lean_) {
    // The last all-answered cycle's distances are the pairs' states (all_answered_): kept aside.
    if (all_answered_) std::swap(distance_m_, answered_m_);
    backend_->signed_distance_batch(buffer_, pairs_, distance_m_);
    // No answer (NaN) is a failure: only the paper solver declines pairs with a skip status.
    unsigned answered = 1;
    for (std::size_t i = 0; i < pairs_.size(); ++i) {
      const bool ok = !std::isnan(distance_m_[i]);
      status_[i] = ok ? Status::ok : Status::failed;
      answered &= static_cast<unsigned>(ok);
    }
    all_ok = answered != 0;
  } else if (by_distance) {
    backend_->distance_batch(capsules, pairs_, results_);
    for (std::size_t i = 0; i < pairs_.size(); ++i) {
      const DistanceResult& r = results_[i];
      status_[i] = r.status;
      distance_m_[i] = r.ok() ? r.distance_m : DistanceResult::kNaN;
      if (!std::isnan(r.condition)) condition_max = std::fmax(condition_max, r.condition);
    }
  }

  StopReason forced = StopReason::none;  // a stop that is not eq. (3)'s
  int forced_pair = -1;
  auto force = [&](StopReason r, std::size_t i) {
    if (forced == StopReason::none) {
      forced = r;
      forced_pair = static_cast<int>(i);
    }
  };
  std::uint32_t skipped = 0, escalated = 0, longest = 0;
  int first_boolean_hit = -1;
  // The distance eq. (3) uses for each pair (NaN when none): the answer itself when every pair
  // has one, else what the skip policy makes of each pair's state.
  const double* used_m = distance_m_.data();

  if (!by_distance) {
    // A boolean backend (no separation distance): eq. (3) as an inflated intersection test.
    forget_margins();
    for (std::size_t i = 0; i < pairs_.size(); ++i) {
      if (backend_->intersects(capsules[pairs_[i].a], capsules[pairs_[i].b], required_m_[i])) {
        first_boolean_hit = static_cast<int>(i);
        break;
      }
    }
  } else if (all_ok) {
    // Every pair answered: each pair's state restarts at its distance, which distance_m_ keeps.
    all_answered_ = true;
  } else {
    if (all_answered_) {  // the states the last all-answered cycle left in answered_m_, written out
      for (std::size_t i = 0; i < pairs_.size(); ++i) {
        state_[i] = PairState::answered(answered_m_[i]);
      }
      all_answered_ = false;
    }
    used_m = used_m_.data();
    for (std::size_t i = 0; i < pairs_.size(); ++i) {
      const Status status = status_[i];
      PairState& s = state_[i];
      double used = WatchdogVerdict::kNaN;
      if (status == Status::ok) {
        s = PairState::answered(distance_m_[i]);
        used = distance_m_[i];
      } else if (is_skip(status)) {
        ++skipped;
        ++s.streak;
        s.age_s += dt_s;
        // An escalation is what previous and fallback do on a repeated skip (recompute with the
        // fallback, or stop without one); stop stops at the first skip and escalates nothing.
        if (s.streak > 1 && config_.skip_policy != SkipPolicy::stop) ++escalated;
        const bool reuse = config_.skip_policy == SkipPolicy::previous && s.streak == 1 &&
                           !std::isnan(s.last_distance_m);
        if (config_.skip_policy == SkipPolicy::stop) {
          force(StopReason::skipped_pair, i);
        } else if (reuse) {
          // The paper: approximate by the previous timestamp. Under the bound criterion the reused
          // distance is first lowered by what the pair can have closed since it was valid.
          used = s.last_distance_m;
          if (!paper) {
            used -= (speed_bounds_mps[pairs_[i].a] + speed_bounds_mps[pairs_[i].b]) * s.age_s;
          }
        } else if (fallback_) {
          const DistanceResult r = fallback_->distance(capsules[pairs_[i].a], capsules[pairs_[i].b]);
          status_[i] = r.status;
          distance_m_[i] = r.ok() ? r.distance_m : DistanceResult::kNaN;
          if (r.ok()) {
            used = r.distance_m;
            s.last_distance_m = r.distance_m;  // a valid distance, but the streak stays counted
            s.age_s = 0.0;
          } else {
            force(StopReason::backend_failure, i);
          }
        } else {
          force(StopReason::skipped_pair, i);
        }
      } else {
        force(StopReason::backend_failure, i);
      }
      longest = std::max(longest, s.streak);
      used_m_[i] = used;
    }
  }

  // Eq. (3): the margin of every pair (NaN without a distance) and the smallest, first among equals.
  double best_margin = std::numeric_limits<double>::infinity();
  int best_pair = -1;
  double best_distance = WatchdogVerdict::kNaN;
  if (by_distance) {
    for (std::size_t i = 0; i < pairs_.size(); ++i) margins_[i] = used_m[i] - required_m_[i];
    // The smallest margin (NaN never wins: m < x ? m : x keeps x), over whole blocks (the padding
    // is +inf) in kPairBlock running minima, then halving: the minimum of values is the same in
    // any order, and which of two equal zeros is the first the search below decides.
    std::array<double, kPairBlock> lane;
    lane.fill(best_margin);
    for (std::size_t b = 0; b < margins_.size(); b += kPairBlock) {
      const double* m = margins_.data() + b;
      for (std::size_t k = 0; k < kPairBlock; ++k) lane[k] = m[k] < lane[k] ? m[k] : lane[k];
    }
    for (std::size_t w = kPairBlock / 2; w > 0; w /= 2) {
      for (std::size_t k = 0; k < w; ++k) lane[k] = lane[k + w] < lane[k] ? lane[k + w] : lane[k];
    }
    const double smallest = lane[0];
    if (smallest < best_margin) {
      // The first pair with the smallest margin: the one a walk in pair order keeps.
      best_pair = static_cast<int>(std::find(margins_.begin(), margins_.end(), smallest) -
                                   margins_.begin());  // a pair: the padding is +inf
      best_margin = margins_[static_cast<std::size_t>(best_pair)];
      best_distance = used_m[best_pair];
    }
  }

  v.skipped = skipped;
  v.escalated = escalated;
  v.longest_streak = longest;
  v.condition_max = condition_max;
  if (!by_distance) {
    best_pair = first_boolean_hit;
    if (first_boolean_hit >= 0) best_margin = -std::numeric_limits<double>::infinity();
  }
  if (best_margin < 0.0) {
    v.reason = StopReason::predicted_contact;
    v.deciding_pair = best_pair;
  } else if (forced != StopReason::none) {
    v.reason = forced;
    v.deciding_pair = forced_pair;
  } else {
    v.stop = false;
    v.reason = StopReason::none;
    v.deciding_pair = best_pair;
  }
  if (v.deciding_pair >= 0) {
    const PairIndex& p = pairs_[static_cast<std::size_t>(v.deciding_pair)];
    if (v.deciding_pair == best_pair && by_distance) {
      v.distance_m = best_distance;
      v.margin_m = best_margin;
    }
    if (have_history_) {
      v.velocity_a_mps = (crit_now_W_.point(p.a) - crit_prev_W_.point(p.a)) / dt_s;
      v.velocity_b_mps = (crit_now_W_.point(p.b) - crit_prev_W_.point(p.b)) / dt_s;
    }
  }
  std::swap(crit_prev_W_, crit_now_W_);
  have_history_ = true;
  return v;
}

}  // namespace capwatch
