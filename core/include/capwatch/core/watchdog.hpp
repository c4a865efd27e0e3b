#pragma once
// The watchdog cycle of the paper, eq. (3)-(5), on capsules and candidate pairs (it knows no robot).

#include "capwatch/core/backend.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace capwatch {

/// Which velocity term eq. (3) uses.
enum class Criterion {
  /// The paper: 2 t_r * |v_n - v_m| with v from the critical points of eq. (5) over one period.
  paper,
  /// (s_n + s_m) (t_r + dT): a bound on the relative speed of any two points of the two capsules
  /// (per-capsule speed bounds s, see chain_speed_bounds) over the time until the robots have
  /// stopped if the next cycle says stop. It covers rotation and every point of both capsules, where
  /// the paper's term sees only the motion of two critical points.
  bound,
};

/// What to do with a pair whose solver reports ill_conditioned, parallel or degenerate.
enum class SkipPolicy {
  previous,  ///< the paper: reuse the pair's last valid distance (one cycle at most, see below)
  fallback,  ///< recompute the pair with the fallback backend (exact)
  stop,      ///< stop
};

std::string_view to_string(Criterion c);
std::string_view to_string(SkipPolicy p);
std::optional<Criterion> criterion_from_string(std::string_view s);
std::optional<SkipPolicy> skip_policy_from_string(std::string_view s);

struct WatchdogConfig {
  double response_time_s = 0.5;  ///< t_r of eq. (3); the paper measured 0.5 s
  double safety_m = 0.0;         ///< S of eq. (3), the safety reserve
  Criterion criterion = Criterion::paper;
  SkipPolicy skip_policy = SkipPolicy::previous;
};

/// Why a cycle ended in stop (or `none` for go).
enum class StopReason {
  none,               ///< go
  predicted_contact,  ///< eq. (3) fired for the deciding pair
  skipped_pair,       ///< skip policy `stop`, or a skipped pair with no way to get a distance
  invalid_input,      ///< a capsule outside the domain (is_valid), a wrong count or a bad period
  no_history,         ///< the paper criterion needs the previous cycle and there is none
  backend_failure,    ///< the backend (and fallback) returned failed/unsupported
};
std::string_view to_string(StopReason r);

/// The outcome of one cycle. Default-constructed it says stop: nothing is "go" by omission.
struct WatchdogVerdict {
  static constexpr double kNaN = DistanceResult::kNaN;
  bool stop = true;
  StopReason reason = StopReason::invalid_input;
  /// Index into the candidate pairs of the pair that decided (the smallest margin, or the pair that
  /// forced the stop); -1 when none did.
  int deciding_pair = -1;
  double distance_m = kNaN;  ///< signed surface distance of the deciding pair (as used)
  double margin_m = kNaN;    ///< left side minus right side of eq. (3); < 0 means stop
  /// Eq. (4) velocities at the eq. (5) critical points of the deciding pair's capsules (m/s).
  Eigen::Vector3d velocity_a_mps = Eigen::Vector3d::Constant(kNaN);
  Eigen::Vector3d velocity_b_mps = Eigen::Vector3d::Constant(kNaN);
  std::uint32_t skipped = 0;     ///< pairs whose solver declined this cycle
  /// Of those, pairs skipped for more than one consecutive cycle under `previous` or `fallback`
  /// (recomputed with the fallback, or a stop without one); 0 under `stop`, which stops at the
  /// first skip and escalates nothing.
  std::uint32_t escalated = 0;
  std::uint32_t longest_streak = 0;  ///< longest current skip streak among the pairs (cycles)
  double condition_max = kNaN;   ///< largest kappa_inf over the pairs (paper backend), else NaN
};

/// Eq. (5): P_crit = P_{n+1} + r_n (P_{n+1} - P_n) / |P_{n+1} - P_n|. A link whose length is below
/// the rounding noise of its coordinates (a sphere) has no direction: its critical point is its
/// centre P_{n+1} (eq. 5 would divide by zero).
Eigen::Vector3d critical_point(const Capsule& c);

/// Speed bounds for the capsules of one serial chain of revolute joints in which capsule k spans
/// joint origin k to joint origin k+1 and joint j sits at origin j (the convention of capwatch's
/// capsule chains). For any point p of capsule k, |v(p)| <= sum_{j<=k} |qdot_j| |p - o_j| and
/// |p - o_j| <= sum_{i=j..k} length_i + radius_k by the triangle inequality along the chain, whatever
/// the configuration. With joint velocity limits as qdot this bounds every future speed.
/// lengths_m, radii_m and out_mps have one entry per capsule; qdot_max_radps one per joint.
void chain_speed_bounds(std::span<const double> lengths_m, std::span<const double> radii_m,
                        std::span<const double> qdot_max_radps, std::span<double> out_mps);

namespace detail {
/// A point per capsule as three arrays (x of every capsule, then y, then z), each padded like a
/// CapsuleBuffer's arrays (CapsuleBuffer::padded_size), so that the cycle's passes over the
/// capsules run through whole vectors, from a buffer's arrays of the same length.
struct PointArrays {
  std::size_t n = 0;       ///< capsules
  std::size_t stride = 0;  ///< entries per axis: n rounded up to CapsuleBuffer::kPadding
  std::vector<double> xyz;
  explicit PointArrays(std::size_t count)
      : n(count), stride(CapsuleBuffer::padded_size(count)), xyz(3 * stride, 0.0) {}
  double* axis(int k) { return xyz.data() + static_cast<std::size_t>(k) * stride; }
  const double* axis(int k) const { return xyz.data() + static_cast<std::size_t>(k) * stride; }
  Eigen::Vector3d point(std::size_t i) const {
    return {xyz[i], xyz[stride + i], xyz[2 * stride + i]};
  }
};
}  // namespace detail

/// One watchdog: the candidate pairs, the backend, the settings and the per-pair skip state.
/// step() allocates nothing: every buffer is sized at construction.
///
/// A cycle asks the backend once for every pair. A backend with a separation distance and no
/// per-pair diagnostics answers through the lean batch (DistanceBackend::signed_distance_batch over
/// one CapsuleBuffer, refilled in place each cycle): no virtual call and no DistanceResult per pair.
/// Eq. (3) needs only the signed distances, for its velocity term comes from the critical points of
/// eq. (5), which are per capsule. A pair the lean batch leaves without an answer (NaN) counts as
/// failed (STOP backend_failure), as a failed result did before. Only the paper solver
/// (paper_diagnostics) declines pairs with a skip status (ill_conditioned, parallel, degenerate)
/// and reports kappa for every pair, so it answers through distance_batch's full results.
class Watchdog {
 public:
  /// num_capsules: size of the capsule arrays passed to step(); pairs index into them.
  /// fallback: the backend for SkipPolicy::fallback and for escalations under `previous`
  /// (may be null: a skipped pair that needs it then stops).
  Watchdog(WatchdogConfig config, std::unique_ptr<DistanceBackend> backend,
           std::unique_ptr<DistanceBackend> fallback, std::vector<PairIndex> pairs,
           std::size_t num_capsules);

  /// Forgets the previous cycle and every skip streak.
  void reset();
  /// Forgets the previous cycle (a bad or stale sample came between): the paper criterion's next
  /// cycle has no history, and no pair's last distance is reused across the gap (a first skip
  /// after it recomputes with the fallback, or stops); skip streaks go on. An invalid input to
  /// step() does the same.
  void forget_history();

  /// Records capsules as the previous cycle without a verdict (the first sample of a recording).
  /// Non-finite input leaves the watchdog without history.
  void prime(std::span<const Capsule> capsules);

  /// One cycle: capsules at tau (world frame), dt_s since the previous cycle. Criterion::bound also
  /// needs one speed bound per capsule (m/s, >= 0); missing or invalid bounds are invalid input.
  WatchdogVerdict step(std::span<const Capsule> capsules, double dt_s,
                       std::span<const double> speed_bounds_mps = {});

  /// Per-pair signed distances of the last step (after the skip policy, m; NaN where the pair had
  /// none), and each pair's status (ok, a skip status, failed), for diagnostics and experiments.
  std::span<const double> last_distances_m() const { return distance_m_; }
  std::span<const Status> last_statuses() const { return status_; }
  /// True when cycles go through the lean batch (see the class comment).
  bool lean() const { return lean_; }
  /// The paper solver's condition number kappa of a pair in the last step (NaN for a backend
  /// without paper diagnostics, or where the pair had none).
  double last_condition(std::size_t pair) const {
    return results_.empty() ? DistanceResult::kNaN : results_[pair].condition;
  }
  /// Per-pair margins of eq. (3) of the last step (distance used minus distance required, m; < 0
  /// predicts contact); NaN for a pair without a distance that cycle (skipped and not recovered, a
  /// boolean backend, an invalid or unprimed cycle). For viewing and diagnostics: the verdict is
  /// decided in step() alone.
  std::span<const double> last_margins() const {
    return std::span<const double>(margins_).first(pairs_.size());
  }
  std::span<const PairIndex> pairs() const { return pairs_; }
  const WatchdogConfig& config() const { return config_; }

 private:
  struct PairState {
    double last_distance_m = DistanceResult::kNaN;  // last valid signed distance
    double age_s = 0.0;                              // time since it was valid
    std::uint32_t streak = 0;                        // consecutive skipped cycles
    /// The state of a pair answered this cycle with distance_m: valid now, no streak.
    static PairState answered(double distance_m) { return {distance_m, 0.0, 0}; }
  };

  bool valid_input(std::span<const Capsule> capsules) const;
  /// A cycle without distances (invalid input, the priming cycle, a boolean backend): every margin
  /// NaN, as last_margins() promises.
  void forget_margins() {
    std::fill_n(margins_.begin(), pairs_.size(), DistanceResult::kNaN);
  }

  WatchdogConfig config_;
  std::unique_ptr<DistanceBackend> backend_;
  std::unique_ptr<DistanceBackend> fallback_;
  std::vector<PairIndex> pairs_;
  std::vector<PairIndex> padded_pairs_;  // pairs_, then {0, 0} up to required_m_.size()
  std::size_t num_capsules_;
  bool by_distance_ = true;  // capabilities().separation_distance, asked once
  bool lean_ = false;
  CapsuleBuffer buffer_;                // the cycle's capsules (lean path)
  std::vector<DistanceResult> results_;  // the cycle's full results (paper_diagnostics path)
  std::vector<double> distance_m_;       // per pair: the signed distance, NaN when none
  std::vector<Status> status_;           // per pair: ok, a skip status or failed
  // margins_ and required_m_ are padded to whole blocks (watchdog.cpp): the padding's margins are
  // +inf, never written.
  std::vector<double> margins_;          // per pair: the margin of eq. (3), NaN when none
  std::vector<double> required_m_;       // per pair: eq. (3)'s right side, S + velocity term
  std::vector<double> used_m_;           // per pair: the distance eq. (3) uses, NaN when none
  std::vector<PairState> state_;
  // After a cycle in which every pair answered, state_ is not written: every pair's state is then
  // PairState::answered of that cycle's distance, which distance_m_ keeps, and which the next lean
  // cycle swaps into answered_m_ before its batch overwrites distance_m_. A cycle with a pair
  // unanswered writes state_ from answered_m_ first.
  bool all_answered_ = false;
  std::vector<double> answered_m_;
  detail::PointArrays crit_prev_W_, crit_now_W_;  ///< eq. (5)'s critical point of every capsule
  /// crit_now_W_ - crit_prev_W_ of every capsule (the paper criterion's displacement) as a
  /// 32-byte record (x, y, z, 0): one aligned load per capsule of a pair (watchdog.cpp).
  std::vector<double, detail::AlignedAllocator<double, 32>> crit_step_W_;
  bool have_history_ = false;
};

}  // namespace capwatch
