#pragma once
// The one classification of a watchdog run against its ground truth, used by `replay`, `evaluate`,
// the experiment report and the service log alike (docs/watchdog.md, "Outcomes").

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace capwatch {

/// What happened to the first contact of a run. The robots keep moving for the response time t_r
/// after a stop, so a stop protects only when it comes at least t_r before the contact.
enum class Outcome : std::uint8_t {
  no_contact,   ///< the ground truth has no contact
  unavoidable,  ///< the contact comes sooner than t_r after the start: no watchdog can stop it
  in_time,      ///< the first stop came at least t_r before the contact
  late,         ///< the first stop came before the contact, by less than t_r
  missed,       ///< no stop before the contact at all
  /// The ground truth cannot tell: no contact before the first sample outside the joint domain the
  /// watchdog accepts (non-finite, or beyond a limit), whose pose is unknown or impossible, so
  /// whether the robots touched after it is not known (first_unjudged_sample in ground_truth.hpp).
  unjudged,
};
std::string_view to_string(Outcome o);
std::optional<Outcome> outcome_from_string(std::string_view s);

/// The times a classification needs (seconds, sensor clock).
struct RunTimes {
  double start_t_s = 0.0;                ///< the first sample of the run
  std::optional<double> first_stop_t_s;  ///< the first cycle that said STOP
  std::optional<double> first_contact_t_s;
  /// Where the ground truth ends: the last sample before the first one it cannot judge (-inf when
  /// that is the first sample; nullopt: it judges every sample). Without a contact up to here the
  /// run is unjudged.
  std::optional<double> judged_until_t_s;
};

Outcome classify(const RunTimes& run, double response_time_s);

/// The same classes under the braking model of the ground truth (ground_truth.hpp): after the first
/// stop the robots move on for t_r and then brake to rest, and a stop is in time when they come to
/// rest without contact (stop_path_contact false). `unavoidable` and `missed` are decided by the
/// trajectory's own first contact exactly as in classify(); a stop before it whose path to rest
/// touches is late. A trajectory without contact whose braking path touches (braking leaves the
/// planned path) is late too. With a ground truth that ends (judged_until_t_s), stop_path_contact
/// is nullopt when the path is not known (it follows the trajectory to the first stop + t_r, past
/// the end): then a known contact before the braking starts is late (the path runs through it),
/// anything else unjudged. A known path that touches in an unjudged run is late; one that does not
/// leaves open whether the run had a contact (in_time) or not (no_contact): unjudged.
Outcome classify_braking(const RunTimes& run, double response_time_s,
                         std::optional<bool> stop_path_contact);

/// A first stop is false when no contact follows within the window after it (NaN window = 2 t_r,
/// the look-ahead the paper's doubled response time implies). nullopt when that is not known: no
/// contact was found, and the window ends after judged_until_t_s.
std::optional<bool> is_false_stop(const RunTimes& run, double response_time_s, double window_s);
/// The false-stop window is_false_stop uses: window_s, or 2 t_r when window_s is NaN.
double false_stop_window(double response_time_s, double window_s);

/// Everything a run's summary says of its first stop and first contact, decided in one place for
/// replay and for merge's check of a shard's rows: the class, the lead time (contact - first stop,
/// NaN without both), whether it stopped in time (no contact, or in time; nullopt when unjudged)
/// and whether its first stop was false (is_false_stop).
struct RunJudgement {
  Outcome outcome = Outcome::unjudged;
  double lead_time_s = 0.0;
  std::optional<bool> stopped_in_time;
  std::optional<bool> false_stop;
};
RunJudgement judge_run(const RunTimes& run, double response_time_s, double false_stop_window_s);

/// Counts over many runs of one watchdog, for the tables of `evaluate` and the experiment report.
struct OutcomeCounts {
  std::size_t runs = 0;
  std::size_t contacts = 0;  ///< every class but no_contact
  std::size_t unavoidable = 0, in_time = 0, late = 0, missed = 0;
  std::size_t false_stops = 0;
  std::size_t not_warned = 0;  ///< avoidable contacts without a stop in [contact - 2 t_r, contact - t_r]
  /// Lead times (contact - first stop) of the avoidable contacts with a stop before them, sorted
  /// by finish().
  std::vector<double> leads_s;

  /// Throws std::logic_error for Outcome::unjudged: counts are of judged runs only (the generated
  /// trajectories of evaluate and the experiments always are).
  void add(Outcome o, bool false_stop, bool warned_in_time, double lead_time_s);
  void finish();
};

}  // namespace capwatch
