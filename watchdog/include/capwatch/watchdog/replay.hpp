#pragma once
// Replaying a trajectory of a cell through the cell watchdog, judged against the ground truth.

#include "capwatch/core/registry.hpp"
#include "capwatch/watchdog/cell_watchdog.hpp"
#include "capwatch/watchdog/ground_truth.hpp"
#include "capwatch/watchdog/outcome.hpp"
#include "capwatch/watchdog/trajectory.hpp"

#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace capwatch {

/// The watchdog (backend, t_r, S, criterion, skip policy, bound speeds) and how it is judged.
struct ReplayOptions : CellWatchdogOptions {
  /// A stop is false when no contact follows within this window after it; NaN means 2 t_r.
  double false_stop_window_s = DistanceResult::kNaN;
  /// Ground truth is evaluated on a grid this many times finer than the trajectory's samples.
  int ground_truth_substeps = 8;
  /// The braking model of the ground truth (ground_truth.hpp) with this deceleration factor, judged
  /// beside the response-time rule; nullopt: not evaluated (the braking fields keep their defaults).
  std::optional<double> braking_deceleration_per_s;

  /// The braking model these options judge by (t_r and the deceleration factor), nullopt without.
  std::optional<BrakingModel> braking_model() const {
    if (!braking_deceleration_per_s) return std::nullopt;
    return BrakingModel{watchdog.response_time_s, *braking_deceleration_per_s};
  }
};

/// One cycle of a replay (the first sample primes the watchdog and has no record).
struct CycleRecord {
  double t_s = 0.0;
  WatchdogVerdict verdict;
  std::string detail;  ///< for invalid input: the first offending joint ("r1.q3=nan")
};

struct ReplaySummary {
  std::optional<double> first_stop_t_s;
  std::optional<double> first_contact_t_s;
  double lead_time_s = DistanceResult::kNaN;  ///< contact - first stop (NaN without both)
  Outcome outcome = Outcome::no_contact;      ///< the one classification (outcome.hpp)
  /// Where the ground truth ends when it cannot judge every sample (RunTimes::judged_until_t_s),
  /// and the first sample it cannot judge ("r1.q1=nan at t=0.404"); nullopt and empty otherwise.
  std::optional<double> judged_until_t_s;
  std::string unjudged_sample;
  // The three flags below are nullopt when the ground truth cannot tell (an unjudged run).
  std::optional<bool> stopped_in_time = true;  ///< no contact, or outcome in_time
  /// A stop with no contact within the false-stop window after it.
  std::optional<bool> false_stop = false;
  /// Independent of earlier, unrelated stops: some cycle in [contact - 2 t_r, contact - t_r] said
  /// stop (true when there is no contact). The first stop ends a real run, but a stop long before
  /// the contact may have been for another near miss; this asks whether this approach was seen.
  std::optional<bool> warned_in_time = true;
  /// Under the braking model (when evaluated): the outcome (classify_braking), when the robots
  /// come to rest after the first stop and the first contact on the way (NaN: none or no stop).
  /// In a run whose ground truth ends, the path is known only when the braking starts (first stop
  /// + t_r) before judged_until_t_s; classify_braking says what is decided without it.
  Outcome braking_outcome = Outcome::no_contact;
  double braking_rest_t_s = DistanceResult::kNaN;
  double braking_contact_t_s = DistanceResult::kNaN;
  std::string first_stop_reason;
  std::string first_stop_pair;          ///< component names "r1.link3-r2.link4"
  std::size_t cycles = 0;
  std::size_t stop_cycles = 0;
  std::size_t skipped_pair_cycles = 0;  ///< sum over cycles of pairs skipped
  std::size_t escalated_pair_cycles = 0;
  std::uint32_t longest_skip_streak = 0;
  double condition_max = DistanceResult::kNaN;
};

/// The value of one of ReplaySummary's flags, for a caller whose runs are always judged (evaluate
/// and the experiments replay the trajectories they generate, every sample in the joint domain).
/// Throws std::logic_error when the ground truth could not tell.
inline bool judged_flag(const std::optional<bool>& flag) {
  if (!flag) throw std::logic_error("replay: a flag of an unjudged run was read as known");
  return *flag;
}

/// The summary as one JSON object (the keys of docs/watchdog.md, "capwatch replay"), after
/// `extra` (members with a trailing comma, or empty): what `capwatch replay` prints, its
/// summary.json, the Python package's summary and each run of a view page.
std::string summary_json(const ReplaySummary& s, double response_time_s, double safety_m,
                         const std::string& extra = "");

struct ReplayResult {
  std::vector<CycleRecord> cycles;
  ReplaySummary summary;
};

/// Called after every recorded cycle with the watchdog that decided it: its capsules (capsules_W,
/// those of the last good sample), per-pair results and margins of that cycle. What a viewer needs
/// beyond the record; the replay's decisions do not depend on it.
using CycleObserver = std::function<void(const CycleRecord&, const CellWatchdog&)>;

/// Replays `trajectory` through a CellWatchdog on `pairs` of `cell`: every sample is one step(), so
/// joint values outside the limits or non-finite stop with reason invalid_input.
/// first_contact_t_s: the ground truth when already known (evaluate computes it once per
/// trajectory); when not given it is computed here. observer, when set, sees every cycle.
/// braking: the trajectory's braking ground truth when already made (a run of many watchdogs on one
/// trajectory shares its memo; its model must match options); when null and
/// options.braking_deceleration_per_s is set, one is made here.
ReplayResult replay(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs,
                    const Trajectory& trajectory, const ReplayOptions& options,
                    const Registry& registry,
                    const std::optional<std::optional<double>>& first_contact_t_s = std::nullopt,
                    BrakingGroundTruth* braking = nullptr, const CycleObserver& observer = {});

}  // namespace capwatch
