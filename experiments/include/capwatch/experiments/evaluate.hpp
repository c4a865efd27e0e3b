#pragma once
// `capwatch evaluate`: many seeded trajectories of a cell, each replayed with every backend x
// criterion x skip policy and judged by the one outcome classification.

#include "capwatch/core/registry.hpp"
#include "capwatch/experiments/trajectory_generator.hpp"
#include "capwatch/watchdog/replay.hpp"

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace capwatch {

struct EvaluationSettings {
  std::size_t trajectories = 20;
  std::uint64_t seed = 1;  ///< trajectory i uses seed + i
  std::vector<std::string> backends{"paper", "exact"};
  std::vector<Criterion> criteria{Criterion::paper, Criterion::bound};
  std::vector<SkipPolicy> policies{SkipPolicy::previous, SkipPolicy::fallback, SkipPolicy::stop};
  std::size_t threads = 1;
  ReplayOptions replay;  ///< everything but backend, criterion and skip policy
  CellMotionSettings motion;  ///< trajectory i: generate_cell_trajectory with seed + i
  std::string scope = "inter";  ///< for the table's caption
};

/// One replayed combination. The skip policy matters only for a backend that skips (`paper`); the
/// others are listed once, with the first policy.
struct EvaluationCombo {
  std::string backend;
  Criterion criterion = Criterion::paper;
  SkipPolicy policy = SkipPolicy::previous;
};

struct Evaluation {
  std::vector<EvaluationCombo> combos;
  std::vector<std::vector<ReplaySummary>> rows;  ///< rows[trajectory][combo]
};

/// Called for each trajectory once it is judged and replayed, on the thread that did it, with its
/// index, the generated trajectory and its ground truth (e.g. to draw it: `evaluate --html`).
using EvaluationTrajectoryHook =
    std::function<void(std::size_t trajectory, const Trajectory&, const std::optional<double>&)>;

/// The combinations of the settings, in the order of Evaluation::combos.
std::vector<EvaluationCombo> evaluation_combos(const EvaluationSettings& settings);

/// The replay options of one combination: settings.replay with its backend, criterion and policy.
ReplayOptions combo_options(const EvaluationSettings& settings, const EvaluationCombo& combo);

/// Generates, judges and replays. `candidates`: the pairs the generator keeps clear (self-contact,
/// start); `pairs`: the pairs watched and judged. progress(done) after each trajectory.
Evaluation run_evaluation(const kinematics::Cell& cell, const std::vector<PairIndex>& candidates,
                          const std::vector<PairIndex>& pairs, const EvaluationSettings& settings,
                          const Registry& registry, const std::function<void(std::size_t)>& progress,
                          const EvaluationTrajectoryHook& on_trajectory = {});

/// evaluation.csv: one row per trajectory and combination, every summary field.
std::string evaluation_csv(const Evaluation& e, const EvaluationSettings& settings);
/// An upper bound of evaluation_csv's size before the run: 400 bytes per trajectory and
/// combination (every backend x criterion x policy).
double estimated_evaluation_csv_bytes(const EvaluationSettings& settings);
/// table.md: one row per combination (outcome counts, lead times, skip streaks).
std::string evaluation_table(const Evaluation& e, const EvaluationSettings& settings,
                             std::size_t num_pairs);

}  // namespace capwatch
