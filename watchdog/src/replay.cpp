#include "capwatch/watchdog/replay.hpp"

#include "capwatch/core/format.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/watchdog/ground_truth.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace capwatch {
namespace {

void count_cycle(const CycleRecord& rec, const CellWatchdog& watchdog, ReplaySummary& s) {
  const WatchdogVerdict& v = rec.verdict;
  ++s.cycles;
  s.skipped_pair_cycles += v.skipped;
  s.escalated_pair_cycles += v.escalated;
  s.longest_skip_streak = std::max(s.longest_skip_streak, v.longest_streak);
  if (!std::isnan(v.condition_max)) s.condition_max = std::fmax(s.condition_max, v.condition_max);
  if (!v.stop) return;
  ++s.stop_cycles;
  if (s.first_stop_t_s) return;
  s.first_stop_t_s = rec.t_s;
  s.first_stop_reason = std::string(to_string(v.reason));
  s.first_stop_pair = v.deciding_pair >= 0 ? watchdog.pair_name(v.deciding_pair) : rec.detail;
}

void judge(const std::vector<CycleRecord>& cycles, double start_t_s, const ReplayOptions& options,
           ReplaySummary& s) {
  const double t_r = options.watchdog.response_time_s;
  const RunTimes run{start_t_s, s.first_stop_t_s, s.first_contact_t_s, s.judged_until_t_s};
  const RunJudgement j = judge_run(run, t_r, options.false_stop_window_s);
  s.outcome = j.outcome;
  s.lead_time_s = j.lead_time_s;
  s.false_stop = j.false_stop;
  s.stopped_in_time = j.stopped_in_time;
  if (s.outcome == Outcome::unjudged) {
    s.warned_in_time = std::nullopt;
    return;
  }
  if (s.first_contact_t_s) {
    const double tc = *s.first_contact_t_s;
    s.warned_in_time = std::any_of(cycles.begin(), cycles.end(), [&](const CycleRecord& c) {
      return c.verdict.stop && c.t_s >= tc - 2.0 * t_r && c.t_s <= tc - t_r;
    });
  }
}

}  // namespace

std::string summary_json(const ReplaySummary& s, double response_time_s, double safety_m,
                         const std::string& extra) {
  return "{" + extra + "\"first_stop_t\":" + json_optional(s.first_stop_t_s) +
         ",\"first_contact_t\":" + json_optional(s.first_contact_t_s) +
         ",\"lead_time\":" + json_number(s.lead_time_s) +
         ",\"outcome\":" + json_string(std::string(to_string(s.outcome))) +
         ",\"judged_until_t\":" + json_optional(s.judged_until_t_s) +
         ",\"unjudged_sample\":" + json_string_or_null(s.unjudged_sample) +
         ",\"stopped_in_time\":" + json_flag(s.stopped_in_time) +
         ",\"false_stop\":" + json_flag(s.false_stop) +
         ",\"warned_in_time\":" + json_flag(s.warned_in_time) +
         ",\"first_stop_reason\":" + json_string(s.first_stop_reason) +
         ",\"first_stop_pair\":" + json_string(s.first_stop_pair) +
         ",\"cycles\":" + std::to_string(s.cycles) +
         ",\"stop_cycles\":" + std::to_string(s.stop_cycles) +
         ",\"skipped_pair_cycles\":" + std::to_string(s.skipped_pair_cycles) +
         ",\"escalated_pair_cycles\":" + std::to_string(s.escalated_pair_cycles) +
         ",\"longest_skip_streak\":" + std::to_string(s.longest_skip_streak) +
         ",\"condition_max\":" + json_number(s.condition_max) +
         ",\"response_time\":" + json_number(response_time_s) +
         ",\"safety\":" + json_number(safety_m) + "}";
}

ReplayResult replay(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs,
                    const Trajectory& trajectory, const ReplayOptions& options,
                    const Registry& registry,
                    const std::optional<std::optional<double>>& first_contact_t_s,
                    BrakingGroundTruth* braking, const CycleObserver& observer) {
  CellWatchdog watchdog(cell, pairs, options, registry);
  ReplayResult result;
  const auto& ts = trajectory.t_s;
  result.cycles.reserve(ts.size());  // one record per cycle: grown once, not by doubling
  for (std::size_t i = 0; i < ts.size(); ++i) {
    const CellVerdict& v = watchdog.step(ts[i], trajectory.q_rad[i]);
    if (v.primed) continue;
    result.cycles.push_back(CycleRecord{ts[i], v.verdict, v.detail});
    count_cycle(result.cycles.back(), watchdog, result.summary);
    if (observer) observer(result.cycles.back(), watchdog);
  }
  if (const auto unjudged = first_unjudged_sample(cell, trajectory)) {
    result.summary.judged_until_t_s = unjudged->index > 0
                                          ? ts[unjudged->index - 1]
                                          : -std::numeric_limits<double>::infinity();
    result.summary.unjudged_sample =
        unjudged->detail + " at t=" + format_double(ts[unjudged->index]);
  }
  // The ground truth judges every pair that can touch, watched or not (TrajectoryTruth), made
  // here for what the caller did not give.
  const std::optional<BrakingModel> model = options.braking_model();
  std::optional<TrajectoryTruth> own;
  if (!first_contact_t_s || (model && !braking)) {
    own.emplace(cell, kinematics::judged_pairs(cell, pairs), trajectory, options.ground_truth_substeps,
                braking ? std::nullopt : model);
  }
  result.summary.first_contact_t_s =
      first_contact_t_s ? *first_contact_t_s : own->first_contact_t_s;
  judge(result.cycles, ts.empty() ? 0.0 : ts.front(), options, result.summary);
  if (model) {
    if (!braking) braking = &*own->braking;
    ReplaySummary& s = result.summary;
    const double t_r = options.watchdog.response_time_s;
    // The path from the stop to rest follows the trajectory to the first stop + t_r and takes its
    // velocity there: known when that lies where the ground truth judges.
    const bool path_known =
        s.first_stop_t_s && (!s.judged_until_t_s || *s.first_stop_t_s + t_r < *s.judged_until_t_s);
    std::optional<bool> touches;
    if (path_known) {
      const BrakingPath& path = braking->after_stop(*s.first_stop_t_s);
      s.braking_rest_t_s = path.rest_t_s;
      if (path.contact_t_s) s.braking_contact_t_s = *path.contact_t_s;
      touches = path.contact_t_s.has_value();
    } else if (!s.first_stop_t_s) {
      touches = false;  // no stop, no path
    }
    s.braking_outcome = classify_braking(
        RunTimes{ts.empty() ? 0.0 : ts.front(), s.first_stop_t_s, s.first_contact_t_s,
                 s.judged_until_t_s},
        t_r, touches);
    // A path not known that runs through the trajectory's contact before braking: that contact.
    if (!touches.has_value() && s.braking_outcome == Outcome::late) {
      s.braking_contact_t_s = *s.first_contact_t_s;
    }
  }
  return result;
}

}  // namespace capwatch
