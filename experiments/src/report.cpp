// Every metric of an experiment, computed from the raw CSV files of a results folder: a single run
// and a merge of shards read the same bytes through this one code path, so their reports are equal.
#include "capwatch/core/error.hpp"
#include "capwatch/core/io/csv.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/watchdog/outcome.hpp"
#include "capwatch/watchdog/trajectory.hpp"
#include "capwatch/core/parse.hpp"
#include "capwatch/core/build_info.hpp"
#include "capwatch/experiments/experiment.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/stats.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <unordered_set>

namespace capwatch {
namespace {

namespace fs = std::filesystem;

constexpr double kNaN = DistanceResult::kNaN;
// The paper's timing budget and sensor period, beside which the cycle times are shown.
constexpr double kPaperResponseTimeS = 0.5;
constexpr double kSensorPeriodS = 0.004;

std::string read_text(const fs::path& path) { return read_text_file(path.string()); }

void write_text(const fs::path& path, const std::string& body) {
  write_file_atomic(path.string(), body, "output.dir");
}

using Csv = CsvTable;
Csv read_csv(const fs::path& path) { return read_csv_table(path.string()); }

// A table cell: text for Markdown, and the exact number (or a string) for summary.json.
struct Cell {
  std::string text;
  double value = kNaN;
  bool numeric = false;
};
Cell txt(std::string s) { return {std::move(s), kNaN, false}; }
Cell num(double v, const char* fmt = "%.3g") {
  if (std::isnan(v)) return {"-", v, true};
  char buf[48];
  std::snprintf(buf, sizeof buf, fmt, v);
  return {buf, v, true};
}
Cell count(std::size_t n) { return {std::to_string(n), static_cast<double>(n), true}; }
Cell fraction(std::size_t part, std::size_t whole) {
  if (whole == 0) return {"-", kNaN, true};
  const double f = static_cast<double>(part) / static_cast<double>(whole);
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.3g%%", 100.0 * f);
  return {buf, f, true};
}

struct Table {
  std::string name;   // JSON key
  std::string title;  // Markdown heading
  std::string note;   // how to read it
  std::vector<std::string> columns;
  std::vector<std::vector<Cell>> rows;
};

std::string markdown(const Table& t) {
  std::string md = "### " + t.title + "\n\n";
  if (!t.note.empty()) md += t.note + "\n\n";
  if (t.rows.empty()) return md + "(no rows: the config has no such sweep)\n\n";
  md += "|";
  for (const auto& c : t.columns) md += " " + c + " |";
  md += "\n|";
  for (std::size_t i = 0; i < t.columns.size(); ++i) md += i == 0 ? "---|" : "---:|";
  md += "\n";
  for (const auto& row : t.rows) {
    md += "|";
    for (const auto& c : row) md += " " + c.text + " |";
    md += "\n";
  }
  return md + "\n";
}

std::string json(const Table& t) {
  std::string j = json_string(t.name);
  j += ":{\"title\":";
  j += json_string(t.title);
  j += ",\"columns\":[";
  for (std::size_t i = 0; i < t.columns.size(); ++i) j += (i ? "," : "") + json_string(t.columns[i]);
  j += "],\"rows\":[";
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    j += r ? ",[" : "[";
    for (std::size_t i = 0; i < t.rows[r].size(); ++i) {
      const Cell& c = t.rows[r][i];
      j += (i ? "," : "") + (c.numeric ? json_number(c.value) : json_string(c.text));
    }
    j += "]";
  }
  return j + "]}";
}

ExperimentConfig read_config(const fs::path& dir, const Registry& registry) {
  std::ostringstream ignored;
  return parse_experiment_args({"--config", (dir / "config.ini").string()}, registry.names(), ignored)
      .config;
}

// Paper case groups: A is exact, B can only under-estimate, C can only over-estimate (README).
std::string case_label(int id) {
  if (id == 0) return "0 (singular)";
  if (id == 1) return "1 (A)";
  if (id == 5 || id == 6 || id == 8 || id == 9) return std::to_string(id) + " (C)";
  return std::to_string(id) + " (B)";
}

// The numbers of one backend on one group of distance rows.
struct Sample {
  std::vector<double> distance_m, reference_m;
  std::size_t missed = 0;       // reference < -tolerance, backend says clear
  std::size_t false_alarm = 0;  // reference > tolerance, backend says not clear
};

struct Conditioning {
  std::vector<double> kappa_si, kappa_mm;  // finite values
  std::size_t evaluations = 0, singular = 0, above_si = 0, above_mm = 0;
  std::size_t paper_skips = 0, skips_overlapping = 0;
};

// Rows for a backend that did not run on a group (pairs.exclude_backends) are left out.
bool ran(const Sample& s) { return !s.distance_m.empty(); }

std::vector<Cell> accuracy_cells(Sample& s, double tol) {
  const stats::ErrorSplit e = stats::split_errors(s.distance_m, s.reference_m, tol);
  return {count(e.pairs),      count(e.compared),       num(e.abs_max_m),
          num(e.abs_p99_m),    num(e.abs_median_m),     count(e.under),
          num(e.under_max_m),  count(e.over),           num(e.over_max_m),
          count(e.overlap_called_clear), count(s.missed), count(s.false_alarm)};
}
const std::vector<std::string> kAccuracyColumns{
    "pairs", "answered", "max \\|err\\| (m)", "p99 \\|err\\| (m)", "median \\|err\\| (m)",
    "under", "max under (m)", "over", "max over (m)", "overlap → clear", "missed verdicts",
    "false alarms"};
constexpr const char* kAccuracyNote =
    "err = backend signed distance − reference (quad precision); |err| ≤ metrics.tolerance_m counts "
    "as agreement. *under* (err < 0) is the false-alarm side, *over* (err > 0) the unsafe side; "
    "*overlap → clear* counts over-estimates that turn a real overlap (reference ≤ 0) into a positive "
    "distance. *missed verdicts* / *false alarms* compare the backend's yes/no (status ok and "
    "distance > 0, or !intersects for boolean backends; an unanswered pair is a contact) with the "
    "reference beyond the tolerance. Unanswered pairs (paper skips, libccd) have no error.";

// `value` is one of `allowed`, else an InputError at the row's line naming the column.
void expect_one_of(const Csv& t, std::size_t r, std::size_t col, const std::vector<std::string>& allowed) {
  const std::string& v = t.rows[r][col];
  if (std::find(allowed.begin(), allowed.end(), v) != allowed.end()) return;
  std::string known;
  for (const auto& a : allowed) known += (known.empty() ? "" : ", ") + a;
  throw InputError(t.source, t.lines[r], t.header[col],
                   "unexpected value " + quoted_excerpt(v) + " (expected one of: " + known + ")");
}

// Every row of watchdog.csv is one the runner could have written for this config: a listed
// backend, criterion and skip policy, flags 0 or 1, and outcomes, flags and lead time that are what
// the one classification (outcome.hpp) makes of the row's own times: the experiment's trajectories
// start at 0 and are judged to their end, under the config's t_r and false-stop window. A row
// outside that would otherwise be passed over (an unlisted backend) or counted as something it is
// not (a hand-edited "late" beside times that say in time).
void check_watchdog_rows(const ExperimentConfig& c, const Csv& w) {
  const std::size_t w_b = w.column("backend"), w_c = w.column("criterion"),
                    w_p = w.column("skip_policy"), w_outcome = w.column("outcome"),
                    w_false = w.column("false_stop"), w_in_time = w.column("stopped_in_time"),
                    w_contact = w.column("first_contact_t_s"), w_stop = w.column("first_stop_t_s"),
                    w_lead = w.column("lead_time_s"), w_braking = w.column("braking_outcome"),
                    w_braking_contact = w.column("braking_contact_t_s");
  const auto time_or_none = [&](std::size_t r, std::size_t col) -> std::optional<double> {
    const double v = w.number(r, col);
    if (std::isnan(v)) return std::nullopt;
    if (!std::isfinite(v) || v < 0.0) {
      throw InputError(w.source, w.lines[r], w.header[col],
                       quoted_excerpt(w.rows[r][col]) + " is not a time of the run (nan or >= 0)");
    }
    return v;
  };
  const auto judged_outcome = [&](std::size_t r, std::size_t col) {
    const auto o = outcome_from_string(w.rows[r][col]);
    // An experiment's runs are always judged (it generates its trajectories).
    if (!o || *o == Outcome::unjudged) {
      throw InputError(w.source, w.lines[r], w.header[col],
                       (o ? "an unjudged run in an experiment's rows: " : "unknown outcome ") +
                           quoted_excerpt(w.rows[r][col]));
    }
    return *o;
  };
  for (std::size_t r = 0; r < w.rows.size(); ++r) {
    expect_one_of(w, r, w_b, c.watchdog_backends);
    expect_one_of(w, r, w_c, c.criteria);
    expect_one_of(w, r, w_p, c.skip_policies);
    expect_one_of(w, r, w_false, {"0", "1"});
    expect_one_of(w, r, w_in_time, {"0", "1"});
    const Outcome outcome = judged_outcome(r, w_outcome);
    const Outcome braking = judged_outcome(r, w_braking);
    const RunTimes run{0.0, time_or_none(r, w_stop), time_or_none(r, w_contact), std::nullopt};
    const std::optional<double> braking_contact = time_or_none(r, w_braking_contact);
    // "<col> '<value>' disagrees with the row's <what> (t_r = ...): they give <expected>".
    const auto disagree = [&](std::size_t col, const std::string& what,
                              const std::string& expected) {
      throw InputError(w.source, w.lines[r], w.header[col],
                       quoted_excerpt(w.rows[r][col]) + " disagrees with the row's " + what +
                           " (t_r = " + format_double(c.response_time_s) +
                           " s): they give " + expected);
    };
    const std::string times = "first_stop_t_s " + quoted_excerpt(w.rows[r][w_stop]) +
                              " and first_contact_t_s " + quoted_excerpt(w.rows[r][w_contact]);
    const RunJudgement j = judge_run(run, c.response_time_s, c.false_stop_window_s);
    if (outcome != j.outcome) disagree(w_outcome, times, std::string(to_string(j.outcome)));
    if ((w.rows[r][w_in_time] == "1") != *j.stopped_in_time) {
      disagree(w_in_time, times, *j.stopped_in_time ? "1" : "0");
    }
    if ((w.rows[r][w_false] == "1") != j.false_stop.value_or(false)) {
      disagree(w_false,
               times + ", false-stop window " +
                   format_double(false_stop_window(c.response_time_s, c.false_stop_window_s)) +
                   " s",
               j.false_stop.value_or(false) ? "1" : "0");
    }
    const double given_lead = w.number(r, w_lead);
    if (!(given_lead == j.lead_time_s || (std::isnan(given_lead) && std::isnan(j.lead_time_s)))) {
      disagree(w_lead, times, format_double(j.lead_time_s));
    }
    // The braking path starts at the first stop: a row without one has no braking contact, and
    // one with a stop touched where braking_contact_t_s says (nan: it came to rest untouched).
    if (!run.first_stop_t_s && braking_contact) {
      disagree(w_braking_contact, "first_stop_t_s 'nan' (no stop, so no braking path)", "nan");
    }
    const Outcome braked =
        classify_braking(run, c.response_time_s, run.first_stop_t_s && braking_contact.has_value());
    if (braking != braked) {
      disagree(w_braking, times + " and braking_contact_t_s " +
                              quoted_excerpt(w.rows[r][w_braking_contact]),
               std::string(to_string(braked)));
    }
  }
}

// Watchdog outcomes per backend x criterion x skip policy, from the one classification that the
// runs wrote into watchdog.csv's `outcome` column.
Table watchdog_table(const ExperimentConfig& c, const Csv& w) {
  check_watchdog_rows(c, w);
  const std::size_t w_b = w.column("backend"), w_c = w.column("criterion"),
                    w_p = w.column("skip_policy"), w_outcome = w.column("outcome"),
                    w_lead = w.column("lead_time_s"), w_false = w.column("false_stop"),
                    w_cycles = w.column("cycles"), w_stops = w.column("stop_cycles"),
                    w_streak = w.column("longest_skip_streak"),
                    w_braking = w.column("braking_outcome");
  Table t{"watchdog", "Watchdog outcomes against ground truth",
          "Per trajectory: the first stop against the first contact of the ground truth "
          "(reference distances on a finer grid). *unavoidable*: contact sooner than t_r = " +
              format_double(c.response_time_s) +
              " s after the start; *in time*: stop ≥ t_r before the contact; *late*: before it, "
              "by less than t_r; *missed*: no stop before the contact. *false stop*: no contact "
              "within the false-stop window after the stop. Lead time = contact − first stop, over "
              "the in-time and late trajectories. *braking*: the same runs under the braking model "
              "of the ground truth (after the stop the robots move on for t_r, then brake each joint "
              "at " + format_double(c.braking_deceleration_per_s) +
              " × its velocity limit to rest; in time = at rest without contact; unavoidable and "
              "missed are the same in both models).",
          {"backend", "criterion", "skip policy", "trajectories", "with contact", "unavoidable",
           "in time", "late", "missed", "in time (braking)", "late (braking)", "false stops",
           "lead p10 (s)", "lead p50 (s)",
           "lead min (s)", "longest skip streak", "stop cycles"},
          {}};
  for (const auto& b : c.watchdog_backends) {
    for (const auto& cr : c.criteria) {
      for (const auto& p : c.skip_policies) {
        OutcomeCounts counts, braking;
        std::size_t cycles = 0, stops = 0, streak = 0;
        for (std::size_t r = 0; r < w.rows.size(); ++r) {
          if (w.rows[r][w_b] != b || w.rows[r][w_c] != cr || w.rows[r][w_p] != p) continue;
          cycles += static_cast<std::size_t>(w.number(r, w_cycles));
          stops += static_cast<std::size_t>(w.number(r, w_stops));
          streak = std::max(streak, static_cast<std::size_t>(w.number(r, w_streak)));
          // check_watchdog_rows has seen that both outcomes are judged classes.
          counts.add(*outcome_from_string(w.rows[r][w_outcome]), w.rows[r][w_false] == "1", true,
                     w.number(r, w_lead));
          braking.add(*outcome_from_string(w.rows[r][w_braking]), false, true, kNaN);
        }
        counts.finish();
        const auto& leads = counts.leads_s;
        t.rows.push_back({txt(b), txt(cr), txt(p), count(counts.runs), count(counts.contacts),
                          count(counts.unavoidable), count(counts.in_time), count(counts.late),
                          count(counts.missed), count(braking.in_time), count(braking.late),
                          count(counts.false_stops),
                          num(stats::percentile_sorted(leads, 10)),
                          num(stats::percentile_sorted(leads, 50)),
                          num(leads.empty() ? kNaN : leads.front()), count(streak),
                          fraction(stops, cycles)});
      }
    }
  }
  if (c.trajectories == 0) t.rows.clear();
  return t;
}

Table pair_counts_table(const ExperimentConfig& c, const Csv& pc) {
  Table t{"pair_counts", "Candidate pairs after each pruning stage",
          "The paper counts (n−1)! combinations; the pairs of n components are n(n−1)/2, and "
          "pruning removes more. The sweeps test the stage `cell.candidates = " + c.candidates +
              "` with `cell.scope = " + c.scope + "`.",
          {"stage", "pairs", "how"}, {}};
  for (std::size_t r = 0; r < pc.rows.size(); ++r) {
    t.rows.push_back({txt(pc.rows[r][0]), num(pc.number(r, 1), "%.10g"), txt(pc.rows[r][2])});
  }
  return t;
}

// distances.csv read once into every grouping the accuracy and conditioning tables need.
struct DistanceGroups {
  std::vector<std::string> sweep_order;
  std::map<std::pair<std::string, std::string>, std::vector<Sample>> by_set;  // pairs sweep
  std::map<std::pair<std::string, int>, std::vector<Sample>> by_case;         // every sweep
  std::map<std::string, Conditioning> cond;  // "pairs:<set>", "configurations", "grid"
  std::vector<std::string> cond_order;
  bool has_paper = false;
};

// Every row of distances.csv has, per backend, a status the runner writes (a Status, or not_run)
// and a clear flag of 0 or 1: an unknown status would count as a paper skip, a bad flag as a
// verdict.
void check_distance_rows(const ExperimentConfig& c, const Csv& d) {
  std::vector<std::size_t> c_status, c_clear;
  for (const auto& b : c.backends) {
    c_status.push_back(d.column(b + ":status"));
    c_clear.push_back(d.column(b + ":clear"));
  }
  for (std::size_t r = 0; r < d.rows.size(); ++r) {
    for (std::size_t b = 0; b < c.backends.size(); ++b) {
      const std::string& status = d.rows[r][c_status[b]];
      if (status != "not_run" && !status_from_string(status)) {
        throw InputError(d.source, d.lines[r], d.header[c_status[b]],
                         "unknown status " + quoted_excerpt(status));
      }
      expect_one_of(d, r, c_clear[b], {"0", "1"});
    }
  }
}

DistanceGroups group_distances(const ExperimentConfig& c, const Csv& d) {
  check_distance_rows(c, d);
  const double tol = c.tolerance_m;
  const std::size_t c_sweep = d.column("sweep"), c_group = d.column("group"), c_case = d.column("case"),
                    c_ksi = d.column("kappa_si"), c_kmm = d.column("kappa_mm"),
                    c_ref = d.column("reference_m");
  std::vector<std::size_t> c_dist, c_status, c_clear;
  for (const auto& b : c.backends) {
    c_dist.push_back(d.column(b + ":distance_m"));
    c_status.push_back(d.column(b + ":status"));
    c_clear.push_back(d.column(b + ":clear"));
  }
  const auto paper_it = std::find(c.backends.begin(), c.backends.end(), "paper");
  const std::size_t nb = c.backends.size();
  DistanceGroups g;
  g.has_paper = paper_it != c.backends.end();
  for (std::size_t r = 0; r < d.rows.size(); ++r) {
    const auto& row = d.rows[r];
    const std::string& sweep = row[c_sweep];
    if (std::find(g.sweep_order.begin(), g.sweep_order.end(), sweep) == g.sweep_order.end()) {
      g.sweep_order.push_back(sweep);
    }
    const int case_id = static_cast<int>(d.number(r, c_case));
    const double ref = d.number(r, c_ref);
    const std::string cond_key = sweep == "pairs" ? "pairs: " + row[c_group] : sweep;
    if (!g.cond.count(cond_key)) g.cond_order.push_back(cond_key);
    Conditioning& k = g.cond[cond_key];
    ++k.evaluations;
    const double ksi = d.number(r, c_ksi), kmm = d.number(r, c_kmm);
    if (std::isinf(ksi)) ++k.singular; else k.kappa_si.push_back(ksi);
    if (!std::isinf(kmm)) k.kappa_mm.push_back(kmm);
    if (!(ksi <= c.kappa_max)) ++k.above_si;
    if (!(kmm <= c.kappa_max)) ++k.above_mm;
    if (g.has_paper) {
      const std::size_t pb = static_cast<std::size_t>(paper_it - c.backends.begin());
      if (row[c_status[pb]] != "ok") {
        ++k.paper_skips;
        if (ref <= 0.0) ++k.skips_overlapping;
      }
    }
    if (!c.metric_accuracy) continue;
    auto& set_samples = g.by_set[{sweep, row[c_group]}];
    auto& case_samples = g.by_case[{sweep, case_id}];
    set_samples.resize(nb);
    case_samples.resize(nb);
    for (std::size_t b = 0; b < nb; ++b) {
      if (row[c_status[b]] == "not_run") continue;
      const double dist = d.number(r, c_dist[b]);
      const bool clear = row[c_clear[b]] == "1";
      for (std::vector<Sample>* group : {&case_samples, sweep == "pairs" ? &set_samples : nullptr}) {
        if (!group) continue;
        Sample& s = (*group)[b];
        s.distance_m.push_back(dist);
        s.reference_m.push_back(ref);
        if (ref < -tol && clear) ++s.missed;
        if (ref > tol && !clear) ++s.false_alarm;
      }
    }
  }
  return g;
}

Table accuracy_by_set_table(const ExperimentConfig& c, DistanceGroups& g) {
  Table t{"accuracy_by_set", "Accuracy against reference, by adversarial pair set", kAccuracyNote,
          {"set", "backend"}, {}};
  t.columns.insert(t.columns.end(), kAccuracyColumns.begin(), kAccuracyColumns.end());
  for (const auto& set : c.pair_sets) {
    auto it = g.by_set.find({"pairs", set});
    if (it == g.by_set.end()) continue;
    for (std::size_t b = 0; b < c.backends.size(); ++b) {
      // The oracle against itself says nothing.
      if (c.backends[b] == "reference" || !ran(it->second[b])) continue;
      std::vector<Cell> row{txt(set), txt(c.backends[b])};
      for (Cell& cell : accuracy_cells(it->second[b], c.tolerance_m)) row.push_back(std::move(cell));
      t.rows.push_back(std::move(row));
    }
  }
  return t;
}

Table accuracy_by_case_table(const ExperimentConfig& c, const std::string& sweep,
                             DistanceGroups& g) {
  Table t{"accuracy_by_case_" + sweep, "Accuracy against reference by paper case id — " + sweep,
          "Case id as the paper's decision tree assigns it to the pair (whatever the backend): "
          "A = 1 (line–line), B = 2, 3, 4, 7 (endpoint to infinite line), C = 5, 6, 8, 9 "
          "(endpoint to endpoint), 0 = singular system (parallel or zero length). " +
              std::string(kAccuracyNote),
          {"case", "backend"}, {}};
  t.columns.insert(t.columns.end(), kAccuracyColumns.begin(), kAccuracyColumns.end());
  for (int id = 0; id <= 9; ++id) {
    auto it = g.by_case.find({sweep, id});
    if (it == g.by_case.end()) continue;
    for (std::size_t b = 0; b < c.backends.size(); ++b) {
      if (c.backends[b] == "reference" || !ran(it->second[b])) continue;
      std::vector<Cell> row{txt(case_label(id)), txt(c.backends[b])};
      for (Cell& cell : accuracy_cells(it->second[b], c.tolerance_m)) row.push_back(std::move(cell));
      t.rows.push_back(std::move(row));
    }
  }
  return t;
}

Table conditioning_table(const ExperimentConfig& c, DistanceGroups& g) {
  Table t{"conditioning", "Numerical condition κ∞(A) of eq. (10)",
          "κ of a pair is the larger of its two systems (eq. 9), computed in metres (the paper's SI "
          "units) and, for the same geometry, in millimetres; the limit is experiment.kappa_max = " +
              format_double(c.kappa_max) +
              " in both. Singular: A exactly singular (κ = ∞: parallel or zero length); the κ "
              "percentiles and max are of the finite values only, so a sweep with many singular "
              "pairs has p50 and p99 of the others. Paper "
              "skips: pairs the paper backend did not answer; *overlapping* of those had reference "
              "distance ≤ 0 (a decision lost to the skip).",
          {"sweep", "evaluations", "κ p50 (m)", "κ p99 (m)", "κ max finite (m)", "singular",
           "> limit (m)", "κ p50 (mm)", "κ p99 (mm)", "> limit (mm)", "paper skips",
           "skips overlapping"},
          {}};
  for (const auto& key : g.cond_order) {
    Conditioning& k = g.cond[key];
    const stats::Distribution si = stats::describe(k.kappa_si), mm = stats::describe(k.kappa_mm);
    t.rows.push_back({txt(key), count(k.evaluations), num(si.p50), num(si.p99), num(si.max),
                      fraction(k.singular, k.evaluations), fraction(k.above_si, k.evaluations),
                      num(mm.p50), num(mm.p99), fraction(k.above_mm, k.evaluations),
                      g.has_paper ? count(k.paper_skips) : txt("-"),
                      g.has_paper ? count(k.skips_overlapping) : txt("-")});
  }
  return t;
}

// The pairs the sweeps tested, as pair_counts.csv counts them: the share of pair-cycles above the
// limit is taken of these.
std::size_t tested_pair_count(const ExperimentConfig& c, const Csv& pc) {
  const std::string stage = c.scope == "between_robots" ? "between_robots" : c.candidates;
  for (std::size_t r = 0; r < pc.rows.size(); ++r) {
    if (pc.rows[r][0] == stage) return static_cast<std::size_t>(pc.number(r, 1));
  }
  return 0;
}

// Streaks along trajectories.
Table streaks_table(const ExperimentConfig& c, const fs::path& dir) {
  const Csv s = read_csv(dir / "streaks.csv");
  const std::size_t s_unit = s.column("unit"), s_len = s.column("length"),
                    s_cycles = s.column("cycles"), s_pair = s.column("pair"),
                    s_kind = s.column("pair_kind");
  Table t{"streaks", "Above-limit streaks along trajectories (the paper: one timestamp at most)",
          "A streak is a maximal run of consecutive cycles in which a candidate pair's κ exceeds "
          "the limit (or is ∞). *pairs*: *moving* pairs apart from the *degenerate* ones, those with "
          "a zero-length link (the flange-point link 6), whose system is singular in every cycle, "
          "and *all* of them. *whole trajectory*: a pair above the limit in "
          "every cycle. Pair-cycles above: share of all (cycle, pair) evaluations of all "
          "trajectories.",
          {"unit", "pairs", "streaks"}, {}};
  for (const auto& label : stats::streak_bin_labels()) t.columns.push_back("len " + label);
  t.columns.insert(t.columns.end(), {"longest (cycles)", "whole trajectory", "pairs involved",
                                     "pair-cycles above"});
  const std::size_t total_pair_cycles =
      c.trajectories * static_cast<std::size_t>(std::llround(c.duration_s / c.period_s) + 1) *
      tested_pair_count(c, read_csv(dir / "pair_counts.csv"));
  for (const char* unit : {"si", "mm"}) {
    for (const char* kind : {"moving", "degenerate", "all"}) {
      std::vector<std::size_t> bins(stats::streak_bin_labels().size(), 0);
      std::size_t n = 0, longest = 0, whole = 0, cycles_above = 0;
      std::set<std::string> pairs;
      for (std::size_t r = 0; r < s.rows.size(); ++r) {
        if (s.rows[r][s_unit] != unit) continue;
        if (std::string_view(kind) != "all" && s.rows[r][s_kind] != kind) continue;
        const auto len = static_cast<std::size_t>(s.number(r, s_len));
        ++n;
        ++bins[stats::streak_bin(len)];
        longest = std::max(longest, len);
        if (len == static_cast<std::size_t>(s.number(r, s_cycles))) ++whole;
        cycles_above += len;
        pairs.insert(s.rows[r][s_pair]);
      }
      std::vector<Cell> row{txt(std::string(unit) == "si" ? "m (SI)" : "mm"), txt(kind), count(n)};
      for (std::size_t b : bins) row.push_back(count(b));
      row.insert(row.end(), {count(longest), count(whole), count(pairs.size()),
                             fraction(cycles_above, total_pair_cycles)});
      t.rows.push_back(std::move(row));
    }
  }
  if (c.trajectories == 0) t.rows.clear();
  return t;
}

// tables.md and summary.json hold the same tables; the header names the build that made them.
void write_tables(const fs::path& dir, const ExperimentConfig& c, const std::vector<Table>& tables) {
  const BuildInfo& build = build_info();
  const std::string config_text = read_text(dir / "config.ini");
  std::string md = "<!-- capwatch experiment " + c.name + "; seed " + std::to_string(c.seed) +
                   "; git " + build.git_revision + "; " + build.compiler + " " + build.compiler_flags +
                   " (" + build.build_type + ") -->\n\n";
  md += "## Experiment `" + c.name + "` (seed " + std::to_string(c.seed) + ")\n\n";
  md += "Resolved config, revision, compiler: `config.ini` in this folder; timings: `timing.md`.\n\n";
  std::string js = "{\"experiment\":" + json_string(c.name) + ",\"seed\":" + std::to_string(c.seed) +
                   ",\"git_revision\":" + json_string(build.git_revision) +
                   ",\"compiler\":" + json_string(build.compiler) +
                   ",\"compiler_flags\":" + json_string(build.compiler_flags) +
                   ",\"build_type\":" + json_string(build.build_type) +
                   ",\"config\":" + json_string(config_text) + ",\"tables\":{";
  for (std::size_t i = 0; i < tables.size(); ++i) {
    md += markdown(tables[i]);
    js += (i ? "," : "") + json(tables[i]);
  }
  js += "}}\n";
  write_text(dir / "tables.md", md);
  write_text(dir / "summary.json", js);
}

}  // namespace

void write_reports(const std::string& dir_text, const Registry& registry) {
  const fs::path dir(dir_text);
  const ExperimentConfig c = read_config(dir, registry);
  std::vector<Table> tables;
  tables.push_back(pair_counts_table(c, read_csv(dir / "pair_counts.csv")));
  DistanceGroups g = group_distances(c, read_csv(dir / "distances.csv"));
  if (c.metric_accuracy) {
    tables.push_back(accuracy_by_set_table(c, g));
    for (const auto& sweep : g.sweep_order) tables.push_back(accuracy_by_case_table(c, sweep, g));
  }
  if (c.metric_conditioning) {
    tables.push_back(conditioning_table(c, g));
    tables.push_back(streaks_table(c, dir));
  }
  if (c.metric_watchdog) tables.push_back(watchdog_table(c, read_csv(dir / "watchdog.csv")));
  write_tables(dir, c, tables);
}

void write_timing(const std::string& dir_text) {
  const fs::path dir(dir_text);
  const Csv l = read_csv(dir / "latency.csv");
  const std::string run = read_text(dir / "run.txt");
  const std::size_t l_kind = l.column("kind"), l_b = l.column("backend"), l_g = l.column("group"),
                    l_ns = l.column("ns");
  std::vector<std::tuple<std::string, std::string, std::string>> order;
  std::map<std::tuple<std::string, std::string, std::string>, std::vector<double>> series;
  for (std::size_t r = 0; r < l.rows.size(); ++r) {
    const auto key = std::make_tuple(l.rows[r][l_kind], l.rows[r][l_b], l.rows[r][l_g]);
    if (!series.count(key)) order.push_back(key);
    series[key].push_back(l.number(r, l_ns));
  }
  Table per_call{"latency", "Latency per call (ns; one thread, warm)",
                 "Each call timed on its own with std::chrono::steady_clock after untimed warm-up "
                 "calls; *timer* rows are two consecutive clock reads, the clock's own cost, "
                 "included in every other row. Boolean backends (libccd) are timed on intersects().",
                 {"kind", "backend", "pairs", "calls", "p50", "p99", "p99.9", "max"},
                 {}};
  std::map<std::string, stats::Distribution> cell_pair, cycle;
  std::vector<std::string> backends;
  for (const auto& key : order) {
    stats::Distribution dist = stats::describe(series[key]);
    const auto& [kind, backend, group] = key;
    if (kind != "cycle") {
      per_call.rows.push_back({txt(kind), txt(backend), txt(group), count(dist.count), num(dist.p50, "%.0f"),
                               num(dist.p99, "%.0f"), num(dist.p999, "%.0f"), num(dist.max, "%.0f")});
    }
    if (backend == "-") continue;
    if (std::find(backends.begin(), backends.end(), backend) == backends.end()) backends.push_back(backend);
    if (kind == "cycle") cycle[backend] = dist;
    else if (group == "cell") cell_pair[backend] = dist;
  }
  Table budget{"timing", "Watchdog cycle time beside the paper's budget",
               "ns/pair: the cell's candidate pairs in random configurations. µs/cycle: one full "
               "watchdog cycle of the cell (FK of every joint, every candidate pair, eq. (3) with the "
               "paper's criterion and skip policy) along a trajectory, each cycle timed on its own. "
               "Paper: t_r = 0.5 s total response time; sensor period 4 ms.",
               {"backend", "ns/pair p50", "ns/pair p99.9", "µs/cycle p50", "µs/cycle p99",
                "µs/cycle p99.9", "µs/cycle max", "share of 4 ms (p99.9)", "share of t_r (p99.9)"},
               {}};
  for (const auto& b : backends) {
    const auto pc = cell_pair.find(b);
    const auto cy = cycle.find(b);
    auto ns = [](double v) { return num(v, "%.0f"); };
    auto us = [](double v) { return num(v / 1e3, "%.3g"); };
    auto share = [](double ns_value, double budget_s) {
      return num(ns_value * 1e-9 / budget_s, "%.2e");
    };
    budget.rows.push_back(
        {txt(b), pc != cell_pair.end() ? ns(pc->second.p50) : txt("-"),
         pc != cell_pair.end() ? ns(pc->second.p999) : txt("-"),
         cy != cycle.end() ? us(cy->second.p50) : txt("-"), cy != cycle.end() ? us(cy->second.p99) : txt("-"),
         cy != cycle.end() ? us(cy->second.p999) : txt("-"), cy != cycle.end() ? us(cy->second.max) : txt("-"),
         cy != cycle.end() ? share(cy->second.p999, kSensorPeriodS) : txt("-"),
         cy != cycle.end() ? share(cy->second.p999, kPaperResponseTimeS) : txt("-")});
  }
  const std::string md = "## Timings (run-specific)\n\n```\n" + run + "```\n\n" + markdown(budget) + markdown(per_call);
  write_text(dir / "timing.md", md);
  write_text(dir / "timing.json", "{\"run\":" + json_string(run) + ",\"tables\":{" + json(budget) +
                                      "," + json(per_call) + "}}\n");
}

namespace {

// The rows of one shard i/N as its run could have written them, beyond what the reports check
// themselves (check_distance_rows, check_watchdog_rows): each row's id and labels are those of an
// item of this shard, and each number lies in its domain. `totals` sums the rows per sweep over the
// shards, so that merge can tell a complete set from one with rows deleted or added (each shard's
// manifest can be rewritten to match; the rows cannot lie about which items they are).
[[noreturn]] void bad_row(const Csv& t, std::size_t r, std::size_t col, const std::string& why) {
  throw InputError(t.source, t.lines[r], t.header[col], quoted_excerpt(t.rows[r][col]) + " " + why);
}

std::uint64_t count_in(const Csv& t, std::size_t r, std::size_t col) {
  const double v = t.number(r, col);
  if (!(v >= 0.0 && v < 9007199254740992.0 && v == std::floor(v))) {
    bad_row(t, r, col, "is not a count (an integer >= 0)");
  }
  return static_cast<std::uint64_t>(v);
}

struct RowTotals {
  std::size_t pair_rows = 0, watchdog_rows = 0;
  std::map<std::string, std::size_t> cell_rows;      // sweep -> rows
  std::map<std::uint64_t, std::string> pair_groups;  // a cell pair's index -> its name
  std::uint64_t pairs = 0, grid_points = 0;          // per configuration; of the grid
};

// The pairs each configuration and grid point has a row of: the count of the candidate stage the
// sweeps test, under the scope (pair_counts.csv, the same in every shard).
std::uint64_t sweep_pair_count(const ExperimentConfig& c, const Csv& counts) {
  const std::string stage = c.scope == "between_robots" ? "between_robots" : c.candidates;
  for (std::size_t r = 0; r < counts.rows.size(); ++r) {
    if (!counts.rows[r].empty() && counts.rows[r][0] == stage) return count_in(counts, r, 1);
  }
  return 0;  // a config without a cell
}

// The last sample time of any of the config's trajectory sets (the generator's stamp, which can
// round a hair past the duration).
double last_sample_s(const ExperimentConfig& c) {
  double last = 0.0;
  for (const double p : c.axes.period_s) {
    last = std::max(last, trajectory_last_sample_s(c.duration_s, p, {"config.ini", 0, "period_s"}));
  }
  return last;
}

// A condition number: at least 1, infinite for a singular system, nan where none was computed.
void expect_kappa(const Csv& t, std::size_t r, std::size_t col) {
  const double v = t.number(r, col);
  if (!(std::isnan(v) || v >= 1.0)) bad_row(t, r, col, "is not a condition number (>= 1, inf or nan)");
}

void expect_case(const Csv& t, std::size_t r, std::size_t col) {
  if (count_in(t, r, col) > 9) bad_row(t, r, col, "is not a paper case id (0 to 9)");
}

// The values of one of the config's axes as the runner formats them, formatted once for every row
// of a shard (formatting them per row made a merge quadratic in the axis: 51 s at 8,000 values).
class AxisValues {
 public:
  explicit AxisValues(const std::vector<double>& values) {
    for (const double v : values) list_.push_back(format_double(v));
    set_.insert(list_.begin(), list_.end());
  }
  // The row's value is one of them (expect_one_of's message when it is not).
  void expect(const Csv& t, std::size_t r, std::size_t col) const {
    if (!set_.contains(t.rows[r][col])) expect_one_of(t, r, col, list_);
  }

 private:
  std::vector<std::string> list_;
  std::unordered_set<std::string> set_;
};

// `d` and `w` are the shard's distances.csv and watchdog.csv, read once for every check of them.
void check_shard_rows(const ExperimentConfig& c, std::size_t shard, std::size_t shards,
                      const fs::path& dir, const Csv& d, const Csv& w, RowTotals& totals) {
  const auto in_this_shard = [&](std::uint64_t task) { return in_shard(task, shard, shards); };
  const std::uint64_t pair_items = c.pair_sets.size() * c.pairs_per_set;
  std::vector<std::string> cells;
  for (const auto& f : c.axes.cell_files) cells.push_back(fs::path(f).stem().string());

  const std::uint64_t pairs = sweep_pair_count(c, read_csv(dir / "pair_counts.csv"));
  const auto grid_points = static_cast<std::uint64_t>(c.grid_points());
  const double last_t = last_sample_s(c);
  totals.pairs = pairs;
  totals.grid_points = grid_points;
  const std::size_t d_row = d.column("row"), d_sweep = d.column("sweep"), d_group = d.column("group"),
                    d_item = d.column("item"), d_pair = d.column("pair"), d_case = d.column("case"),
                    d_ksi = d.column("kappa_si"), d_kmm = d.column("kappa_mm"),
                    d_ref = d.column("reference_m"), d_mun = d.column("mu_n"), d_mum = d.column("mu_m");
  for (std::size_t r = 0; r < d.rows.size(); ++r) {
    expect_one_of(d, r, d_sweep, {"pairs", "configurations", "grid"});
    const std::string& sweep = d.rows[r][d_sweep];
    const std::uint64_t id = count_in(d, r, d_row), item = count_in(d, r, d_item);
    const std::uint64_t pair = count_in(d, r, d_pair);
    if (sweep == "pairs") {
      if (id >= pair_items) bad_row(d, r, d_row, "is not a row of the pair sets (" + std::to_string(pair_items) + " rows)");
      if (!in_this_shard(id)) bad_row(d, r, d_row, "is not a row of shard " + std::to_string(shard) + "/" + std::to_string(shards));
      if (item != id % c.pairs_per_set) bad_row(d, r, d_item, "is not the item of row " + std::to_string(id));
      if (pair != 0) bad_row(d, r, d_pair, "is not 0 (a pair set's row is one pair)");
      expect_one_of(d, r, d_group, {c.pair_sets[id / c.pairs_per_set]});
      ++totals.pair_rows;
    } else {
      const bool config = sweep == "configurations";
      const std::uint64_t items = config ? c.configurations : grid_points;
      if (item >= items || !in_this_shard(item)) {
        bad_row(d, r, d_item, "is not an item of the " + sweep + " sweep in shard " +
                                  std::to_string(shard) + "/" + std::to_string(shards));
      }
      if (pair >= pairs) {
        bad_row(d, r, d_pair, "is not a pair of the sweeps (" + std::to_string(pairs) + " pairs)");
      }
      if (id != distance_row_id(c, !config, item, pair, pairs)) {
        bad_row(d, r, d_row, "is not the row of " + sweep + " item " + std::to_string(item) +
                                 ", pair " + std::to_string(pair));
      }
      // One name per pair index, in every row of every shard.
      const auto [named, fresh] = totals.pair_groups.emplace(pair, d.rows[r][d_group]);
      if (!fresh) expect_one_of(d, r, d_group, {named->second});
      ++totals.cell_rows[sweep];
    }
    expect_case(d, r, d_case);
    expect_kappa(d, r, d_ksi);
    expect_kappa(d, r, d_kmm);
    (void)d.number(r, d_mun);
    (void)d.number(r, d_mum);
    const double ref = d.number(r, d_ref);
    if (!(std::isnan(ref) ? !c.metric_accuracy : std::abs(ref) <= kMaxAxisDistance_m)) {
      bad_row(d, r, d_ref, c.metric_accuracy ? "is not a distance of the capsule domain"
                                             : "is not nan (the accuracy metric is off)");
    }
    for (const auto& b : c.backends) {
      const std::size_t col = d.column(b + ":distance_m");
      const double v = d.number(r, col);
      const bool ok = d.rows[r][d.column(b + ":status")] == "ok";
      if (ok && !(std::abs(v) <= kMaxAxisDistance_m)) {
        bad_row(d, r, col, "is not a distance of the capsule domain, with status ok");
      }
      if (!ok && !std::isnan(v)) bad_row(d, r, col, "is a distance without status ok (nan expected)");
      if (ok) expect_one_of(d, r, d.column(b + ":clear"), {v > 0.0 ? "1" : "0"});
    }
  }

  if (c.metric_watchdog) {
    const std::size_t w_row = w.column("row"), w_traj = w.column("trajectory"),
                      w_cycles = w.column("cycles"), w_stops = w.column("stop_cycles"),
                      w_skipped = w.column("skipped_pair_cycles"),
                      w_escalated = w.column("escalated_pair_cycles"),
                      w_streak = w.column("longest_skip_streak"), w_stop = w.column("first_stop_t_s"),
                      w_contact = w.column("first_contact_t_s"), w_cell = w.column("cell"),
                      w_period = w.column("period_s"), w_bias = w.column("shared_bias"),
                      w_kappa = w.column("kappa_max"), w_safety = w.column("safety_m");
    const std::uint64_t per_task = watchdog_rows_per_trajectory(c);
    const AxisValues periods(c.axes.period_s), biases(c.axes.shared_bias),
        kappas(c.axes.kappa_max), safeties(c.axes.safety_m);
    for (std::size_t r = 0; r < w.rows.size(); ++r) {
      const std::uint64_t task = count_in(w, r, w_row) / std::max<std::uint64_t>(1, per_task);
      if (task >= c.trajectories * c.axes.trajectory_sets() || !in_this_shard(task)) {
        bad_row(w, r, w_row, "is not a row of a trajectory of shard " + std::to_string(shard) + "/" +
                                 std::to_string(shards));
      }
      if (count_in(w, r, w_traj) != task % c.trajectories) {
        bad_row(w, r, w_traj, "is not the trajectory of row " + w.rows[r][w_row]);
      }
      const std::uint64_t cycles = count_in(w, r, w_cycles);
      if (count_in(w, r, w_stops) > cycles) bad_row(w, r, w_stops, "is more than the row's cycles");
      if (count_in(w, r, w_streak) > cycles) bad_row(w, r, w_streak, "is more than the row's cycles");
      if (count_in(w, r, w_escalated) > count_in(w, r, w_skipped)) {
        bad_row(w, r, w_escalated, "is more than the row's skipped_pair_cycles");
      }
      for (const std::size_t col : {w_stop, w_contact}) {
        if (w.number(r, col) > last_t) bad_row(w, r, col, "is after the trajectory's last sample");
      }
      expect_one_of(w, r, w_cell, cells);
      periods.expect(w, r, w_period);
      biases.expect(w, r, w_bias);
      kappas.expect(w, r, w_kappa);
      safeties.expect(w, r, w_safety);
      ++totals.watchdog_rows;
    }
  }

  const Csv k = read_csv(dir / "kappa_trajectory.csv");
  const std::size_t k_traj = k.column("trajectory"), k_cycle = k.column("cycle"), k_t = k.column("t_s"),
                    k_case = k.column("case"), k_si = k.column("kappa_si"), k_mm = k.column("kappa_mm"),
                    k_cell = k.column("cell");
  for (std::size_t r = 0; r < k.rows.size(); ++r) {
    if (count_in(k, r, k_traj) >= c.trajectories) bad_row(k, r, k_traj, "is not a trajectory of the config");
    (void)count_in(k, r, k_cycle);
    const double t = k.number(r, k_t);
    if (!(t >= 0.0 && t <= last_t)) bad_row(k, r, k_t, "is not a time of the trajectory");
    expect_case(k, r, k_case);
    expect_kappa(k, r, k_si);
    expect_kappa(k, r, k_mm);
    expect_one_of(k, r, k_cell, cells);
  }

  const Csv st = read_csv(dir / "streaks.csv");
  const std::size_t s_traj = st.column("trajectory"), s_unit = st.column("unit"),
                    s_start = st.column("start"), s_length = st.column("length"),
                    s_cycles = st.column("cycles"), s_cell = st.column("cell"),
                    s_period = st.column("period_s"), s_bias = st.column("shared_bias"),
                    s_kappa = st.column("kappa_max"), s_kind = st.column("pair_kind");
  const AxisValues streak_periods(c.axes.period_s), streak_biases(c.axes.shared_bias),
      streak_kappas(c.axes.kappa_max);
  for (std::size_t r = 0; r < st.rows.size(); ++r) {
    if (count_in(st, r, s_traj) >= c.trajectories) bad_row(st, r, s_traj, "is not a trajectory of the config");
    expect_one_of(st, r, s_unit, {"si", "mm"});
    expect_one_of(st, r, s_kind, {"degenerate", "moving"});
    const std::uint64_t start = count_in(st, r, s_start), length = count_in(st, r, s_length);
    if (length == 0 || start + length > count_in(st, r, s_cycles)) {
      bad_row(st, r, s_length, "is not a streak within the row's cycles (start + length <= cycles, length >= 1)");
    }
    expect_one_of(st, r, s_cell, cells);
    streak_periods.expect(st, r, s_period);
    streak_biases.expect(st, r, s_bias);
    streak_kappas.expect(st, r, s_kappa);
  }

  const Csv l = read_csv(dir / "latency.csv");
  const std::size_t l_kind = l.column("kind"), l_ns = l.column("ns"), l_backend = l.column("backend");
  std::vector<std::string> timed{"-"};
  for (const auto& b : c.backends) timed.push_back(b);
  for (const auto& b : c.watchdog_backends) timed.push_back(b);
  for (std::size_t r = 0; r < l.rows.size(); ++r) {
    expect_one_of(l, r, l_kind, {"timer", "distance", "intersects", "cycle"});
    expect_one_of(l, r, l_backend, timed);
    (void)count_in(l, r, l_ns);
  }
}

// The merged rows are every item's: as many pair-set rows as the sets have, every configuration
// (and grid point) with as many rows as the first, and a watchdog row for every trajectory and
// combination. Deleted or added rows, whose shard's manifest was rewritten to match, end here.
void check_row_totals(const ExperimentConfig& c, const RowTotals& totals, const std::string& first_dir) {
  const auto fail = [&](const std::string& file, const std::string& what) {
    throw InputError("merge", "the shards' " + file + " rows: " + what +
                                  " (a shard edited after its run; the first shard is " + first_dir + ")");
  };
  const std::uint64_t pair_items = c.pair_sets.size() * c.pairs_per_set;
  if (totals.pair_rows != pair_items) {
    fail("distances.csv", std::to_string(totals.pair_rows) + " rows of the pair sets, the config has " +
                              std::to_string(pair_items));
  }
  // Each row's id is its item's and pair's (check_shard_rows), so the right count is every row.
  for (const auto& [sweep, items] : {std::pair<const char*, std::uint64_t>{"configurations", c.configurations},
                                     {"grid", totals.grid_points}}) {
    const auto it = totals.cell_rows.find(sweep);
    const std::uint64_t rows = it == totals.cell_rows.end() ? 0 : it->second;
    if (rows != items * totals.pairs) {
      fail("distances.csv", std::to_string(rows) + " rows of the " + sweep + " sweep, the config gives " +
                                std::to_string(items) + " x " + std::to_string(totals.pairs) + " pairs");
    }
  }
  if (c.metric_watchdog) {
    const std::uint64_t expected =
        c.trajectories * c.axes.trajectory_sets() * watchdog_rows_per_trajectory(c);
    if (totals.watchdog_rows != expected) {
      fail("watchdog.csv", std::to_string(totals.watchdog_rows) + " rows, the config gives " +
                               std::to_string(expected));
    }
  }
}

// What every shard must share, checked while reading them.
struct ShardSet {
  std::string config, pair_counts;
};

// Every shard must come from the same config and build, and the shards i/N must be complete.
ShardSet check_shards(const std::vector<std::string>& dirs, const Registry& registry) {
  ShardSet set;
  std::size_t shard_count = 0;
  std::set<std::size_t> seen;
  RowTotals totals;
  std::optional<ExperimentConfig> config;  // every shard's is the same (config.ini is compared)
  for (const auto& d : dirs) {
    const fs::path dir(d);
    // Every file of the shard as its run wrote it: a deleted row, a truncated or altered file stops
    // the merge here, before anything is written.
    const std::vector<ManifestEntry> listed =
        verify_manifest(d, {"config.ini", "pair_counts.csv", "run.txt", "distances.csv",
                            "kappa_trajectory.csv", "streaks.csv", "watchdog.csv", "latency.csv"});
    // A shard holds what its run wrote and nothing else: anything the manifest does not list was
    // put there afterwards (or the folder is not a shard).
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
      const std::string name = e.path().filename().string();
      const bool known = name == kManifestName ||
                         std::any_of(listed.begin(), listed.end(),
                                     [&](const ManifestEntry& m) { return m.file == name; });
      if (!known) {
        throw InputError(e.path().string(), 0, "",
                         "is not listed in the shard's manifest.csv (a shard holds only the files "
                         "its run wrote)");
      }
    }
    const std::string this_config = read_text(dir / "config.ini");
    if (set.config.empty()) set.config = this_config;
    if (this_config != set.config) {
      // The first line that differs: a setting, the build, or the contents of an input file.
      std::istringstream mine(this_config), first(set.config);
      std::string a, b;
      long line = 0;
      bool more_a = true, more_b = true;
      while (more_a || more_b) {
        ++line;
        more_a = static_cast<bool>(std::getline(mine, a));
        more_b = static_cast<bool>(std::getline(first, b));
        if (!more_a) a.clear();
        if (!more_b) b.clear();
        if (a != b || more_a != more_b) break;
      }
      throw InputError((dir / "config.ini").string(), line, "",
                       quoted_excerpt(a) + " differs from line " + std::to_string(line) + " of " +
                           dirs.front() + "/config.ini, " + quoted_excerpt(b) +
                           " (another config, build or input file)");
    }
    const std::string counts = read_text(dir / "pair_counts.csv");
    if (set.pair_counts.empty()) set.pair_counts = counts;
    if (counts != set.pair_counts) throw InputError((dir / "pair_counts.csv").string(), 0, "", "differs between shards");
    std::istringstream run(read_text(dir / "run.txt"));
    std::string line;
    std::getline(run, line);
    std::size_t i = 0, n = 0;
    if (std::sscanf(line.c_str(), "shard = %zu/%zu", &i, &n) != 2 || n == 0 || i >= n) {
      throw InputError((dir / "run.txt").string(), 1, "shard", "expected 'shard = i/N', i < N");
    }
    // The rows as this shard's run could have written them, named in the shard's own files (the
    // report reads them again, merged, from the temporary output).
    const ExperimentConfig c = read_config(dir, registry);
    const Csv distances = read_csv(dir / "distances.csv"), watchdog = read_csv(dir / "watchdog.csv");
    check_distance_rows(c, distances);
    if (c.metric_watchdog) check_watchdog_rows(c, watchdog);
    // Every row's id, labels and numbers, named in the shard's own file rather than in the
    // temporary output the reports read.
    check_shard_rows(c, i, n, dir, distances, watchdog, totals);
    if (!config) config = c;
    if (shard_count == 0) shard_count = n;
    if (n != shard_count) {
      throw InputError((dir / "run.txt").string(), 1, "shard",
                       "shard of " + std::to_string(n) + ", others of " + std::to_string(shard_count));
    }
    if (!seen.insert(i).second) {
      throw InputError((dir / "run.txt").string(), 1, "shard", "shard " + std::to_string(i) + " given twice");
    }
  }
  if (seen.size() != shard_count) {
    // Named, the first few: which shard run is still to do.
    std::string missing;
    std::size_t named = 0;
    for (std::size_t k = 0; k < shard_count && named < 5; ++k) {
      if (seen.count(k) != 0) continue;
      missing += (named++ == 0 ? "" : ", ") + std::to_string(k) + "/" + std::to_string(shard_count);
    }
    if (shard_count - seen.size() > named) missing += ", ...";
    throw InputError("merge", "have " + std::to_string(seen.size()) + " of " +
                                  std::to_string(shard_count) + " shards; missing " + missing);
  }
  check_row_totals(*config, totals, dirs.front());
  return set;
}

// Rows are ordered by their leading id, so the merge of shards equals the single run.
void merge_csv(const char* name, const std::vector<std::string>& dirs, const fs::path& out) {
  std::string header;
  struct Row {
    unsigned long long id;
    std::string text;
    std::string source;  // the shard's file and line, for a row given twice
  };
  std::vector<Row> rows;
  for (const auto& d : dirs) {
    const fs::path path = fs::path(d) / name;
    std::istringstream in(read_text(path));
    std::string line;
    std::getline(in, line);
    if (header.empty()) header = line;
    if (line != header) throw InputError(path.string(), 1, "header", "differs between shards");
    long n = 1;
    while (std::getline(in, line)) {
      ++n;
      if (line.empty()) continue;
      const std::size_t comma = line.find(',');
      const long id = parse_long(std::string_view(line).substr(0, comma), {path.string(), n, "row"});
      rows.push_back({static_cast<unsigned long long>(id), std::move(line),
                      path.string() + ":" + std::to_string(n)});
    }
  }
  std::stable_sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.id < b.id; });
  std::string body = header + "\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (i > 0 && rows[i].id == rows[i - 1].id) {
      throw InputError(rows[i].source, "row " + std::to_string(rows[i].id) +
                                           " appears twice (also at " + rows[i - 1].source + ")");
    }
    body += rows[i].text + "\n";
  }
  write_text(out / name, body);
}

}  // namespace

void merge_results(const std::vector<std::string>& dirs, const std::string& out_text,
                   const Registry& registry) {
  if (dirs.empty()) throw InputError("merge", "no input folders");
  // The output may not lie inside a shard: the merged folder would be an extra file of that shard.
  const fs::path out_path = fs::weakly_canonical(fs::absolute(out_text));
  for (const auto& d : dirs) {
    std::error_code ec;
    const fs::path shard = fs::weakly_canonical(fs::absolute(d), ec);
    // Onto the shard itself is refused where every output onto an input is (OutputFolder).
    if (!ec && out_path != shard && path_within(out_path, shard)) {
      throw InputError("--out", out_text + " lies inside the shard " + d +
                                    " (a merge writes nothing into its inputs)");
    }
  }
  const ShardSet shards = check_shards(dirs, registry);
  OutputFolder folder(out_text, "--out", experiment_file_names());
  const fs::path out(folder.path());

  for (const char* name : {"distances.csv", "kappa_trajectory.csv", "streaks.csv", "watchdog.csv",
                           "latency.csv"}) {
    merge_csv(name, dirs, out);
  }
  write_text(out / "config.ini", shards.config);
  write_text(out / "pair_counts.csv", shards.pair_counts);
  std::string run = "shard = 0/1\nmerged_from =";
  for (const auto& d : dirs) run += " " + d;
  write_text(out / "run.txt", run + "\n");
  write_reports(folder.path(), registry);
  write_timing(folder.path());
  folder.commit();
}

}  // namespace capwatch
