#include "capwatch/experiments/evaluate.hpp"

#include "capwatch/core/format.hpp"
#include "capwatch/core/stats.hpp"
#include "capwatch/core/thread_pool.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/watchdog/ground_truth.hpp"

#include <atomic>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

namespace capwatch {
namespace {

// Three significant digits for tables; a value that does not exist (nan: no stopped contact to
// take a lead time of) is "—", as the skip policy of a backend that never skips.
std::string short_number(double v) {
  if (std::isnan(v)) return "—";
  if (!std::isfinite(v)) return format_double(v);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

}  // namespace

std::vector<EvaluationCombo> evaluation_combos(const EvaluationSettings& s) {
  std::vector<EvaluationCombo> combos;
  for (const auto& b : s.backends) {
    for (Criterion c : s.criteria) {
      for (SkipPolicy p : s.policies) {
        if (b != "paper" && p != s.policies.front()) continue;
        combos.push_back({b, c, p});
      }
    }
  }
  return combos;
}

ReplayOptions combo_options(const EvaluationSettings& settings, const EvaluationCombo& combo) {
  ReplayOptions ro = settings.replay;
  ro.backend = combo.backend;
  ro.watchdog.criterion = combo.criterion;
  ro.watchdog.skip_policy = combo.policy;
  return ro;
}

Evaluation run_evaluation(const kinematics::Cell& cell, const std::vector<PairIndex>& candidates,
                          const std::vector<PairIndex>& pairs, const EvaluationSettings& settings,
                          const Registry& registry, const std::function<void(std::size_t)>& progress,
                          const EvaluationTrajectoryHook& on_trajectory) {
  Evaluation e;
  e.combos = evaluation_combos(settings);
  e.rows.assign(settings.trajectories, std::vector<ReplaySummary>(e.combos.size()));
  std::atomic<std::size_t> done{0};
  auto make_state = [] { return 0; };
  // The ground truth judges every pair that can touch, watched or not; once per trajectory, shared
  // by its combinations (which differ only in backend, criterion and skip policy).
  const std::vector<PairIndex> judged = kinematics::judged_pairs(cell, pairs);
  auto one = [&](int&, std::size_t i) {
    const Trajectory t = generate_cell_trajectory(cell, candidates, settings.motion, settings.seed + i);
    TrajectoryTruth truth(cell, judged, t, settings.replay.ground_truth_substeps,
                          settings.replay.braking_model());
    for (std::size_t c = 0; c < e.combos.size(); ++c) {
      e.rows[i][c] = replay(cell, pairs, t, combo_options(settings, e.combos[c]), registry,
                            std::optional<std::optional<double>>(truth.first_contact_t_s),
                            truth.braking ? &*truth.braking : nullptr)
                         .summary;
    }
    if (on_trajectory) on_trajectory(i, t, truth.first_contact_t_s);
  };
  parallel_for(settings.trajectories, settings.threads, make_state, one,
               [&] { progress(++done); });
  return e;
}

double estimated_evaluation_csv_bytes(const EvaluationSettings& s) {
  return 400.0 * static_cast<double>(s.trajectories) *
         static_cast<double>(s.backends.size() * s.criteria.size() * s.policies.size());
}

std::string evaluation_csv(const Evaluation& e, const EvaluationSettings& settings) {
  std::ostringstream csv;
  csv << "trajectory,seed,backend,criterion,skip_policy,first_contact_t,first_stop_t,lead_time,"
         "outcome,stopped_in_time,false_stop,warned_in_time,first_stop_reason,first_stop_pair,"
         "skipped_pair_cycles,escalated_pair_cycles,longest_skip_streak,condition_max,"
         "braking_outcome\n";
  for (std::size_t c = 0; c < e.combos.size(); ++c) {
    for (std::size_t i = 0; i < e.rows.size(); ++i) {
      const ReplaySummary& s = e.rows[i][c];
      csv << i << ',' << settings.seed + i << ',' << e.combos[c].backend << ','
          << to_string(e.combos[c].criterion) << ',' << to_string(e.combos[c].policy) << ','
          << (s.first_contact_t_s ? format_double(*s.first_contact_t_s) : "") << ','
          << (s.first_stop_t_s ? format_double(*s.first_stop_t_s) : "") << ','
          << format_double(s.lead_time_s) << ',' << to_string(s.outcome) << ','
          << judged_flag(s.stopped_in_time) << ',' << judged_flag(s.false_stop) << ','
          << judged_flag(s.warned_in_time) << ','
          << s.first_stop_reason << ',' << s.first_stop_pair << ',' << s.skipped_pair_cycles << ','
          << s.escalated_pair_cycles << ',' << s.longest_skip_streak << ','
          << format_double(s.condition_max) << ','
          << (settings.replay.braking_deceleration_per_s ? to_string(s.braking_outcome) : "")
          << '\n';
    }
  }
  return csv.str();
}

std::string evaluation_table(const Evaluation& e, const EvaluationSettings& settings,
                             std::size_t num_pairs) {
  std::ostringstream table;
  const std::size_t n = settings.trajectories;
  table << "Evaluation: " << n << " trajectories of " << format_double(settings.motion.options.duration_s)
        << " s (seeds " << settings.seed << ".." << settings.seed + n - 1 << ", speed scale "
        << short_number(settings.motion.options.speed_scale) << ", shared-workspace bias "
        << short_number(settings.motion.shared_bias) << "), " << num_pairs << " " << settings.scope
        << " candidate pairs, t_r = " << format_double(settings.replay.watchdog.response_time_s)
        << " s, S = " << format_double(settings.replay.watchdog.safety_m) << " m, bound speeds "
        << (settings.replay.bound_from_limits ? "limits" : "measured") << ".\n\n"
        << "| backend | criterion | skip policy | contacts | unavoidable | in time | late | missed | "
           "in time (braking) | late (braking) | "
           "not warned | false stops | lead p10 (s) | lead p50 (s) | lead min (s) | longest skip "
           "streak | escalated pair-cycles |\n"
        << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  const bool braking_model = settings.replay.braking_deceleration_per_s.has_value();
  for (std::size_t c = 0; c < e.combos.size(); ++c) {
    OutcomeCounts counts, braking;
    std::uint32_t streak = 0;
    std::size_t escalated = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const ReplaySummary& s = e.rows[i][c];
      counts.add(s.outcome, judged_flag(s.false_stop), judged_flag(s.warned_in_time), s.lead_time_s);
      braking.add(s.braking_outcome, false, true, s.lead_time_s);
      streak = std::max(streak, s.longest_skip_streak);
      escalated += s.escalated_pair_cycles;
    }
    counts.finish();
    const auto& leads = counts.leads_s;
    table << "| " << e.combos[c].backend << " | " << to_string(e.combos[c].criterion) << " | "
          << (e.combos[c].backend == "paper" ? std::string(to_string(e.combos[c].policy)) : "—")
          << " | " << counts.contacts << " | " << counts.unavoidable << " | " << counts.in_time
          << " | " << counts.late << " | " << counts.missed << " | "
          << (braking_model ? std::to_string(braking.in_time) : "—") << " | "
          << (braking_model ? std::to_string(braking.late) : "—") << " | " << counts.not_warned
          << " | "
          << counts.false_stops << " | " << short_number(stats::percentile_sorted(leads, 10))
          << " | " << short_number(stats::percentile_sorted(leads, 50)) << " | "
          << (leads.empty() ? "—" : short_number(leads.front())) << " | " << streak << " | "
          << escalated << " |\n";
  }
  return table.str();
}

}  // namespace capwatch
