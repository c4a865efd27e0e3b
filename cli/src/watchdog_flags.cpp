#include "watchdog_flags.hpp"

#include <filesystem>

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/kinematics/candidates.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace capwatch::cli {
namespace {

const char* const kDefaultCell = "data/cells/two_irb120.ini";

template <typename E>
E parse_enum(const std::string& flag, const std::string& text,
             std::optional<E> (*from)(std::string_view), const char* known) {
  const auto v = from(text);
  if (!v) throw InputError(flag, "unknown value '" + text + "' (known: " + known + ")");
  return *v;
}

}  // namespace

void add_cell_flags(po::options_description& d, bool with_scope) {
  d.add_options()("cell", po::value<std::string>()->default_value(kDefaultCell),
                  "cell file (robots, models, base poses); the default is relative to the "
                  "current folder, the repository's root")(
      "candidates", po::value<std::string>()->default_value(""),
      "candidate-pair file (capwatch candidates --out); default: every pair minus the adjacent "
      "ones, the always-overlapping ones and those the reach bounds keep apart");
  if (with_scope) {
    d.add_options()("pairs", po::value<std::string>()->default_value("inter"),
                    "'inter': only pairs of different robots are watched and judged (a robot's own "
                    "controller prevents self-collision); 'all': every candidate pair");
  }
}

WatchedCell load_watched_cell(const po::variables_map& vm) {
  WatchedCell w;
  w.scope = vm.count("pairs") ? vm["pairs"].as<std::string>() : "all";
  if (w.scope != "inter" && w.scope != "all") {
    throw InputError("--pairs", "unknown value '" + w.scope + "' (known: inter, all)");
  }
  const std::string& cell_file = vm["cell"].as<std::string>();
  std::error_code ec;
  if (vm["cell"].defaulted() && !std::filesystem::exists(cell_file, ec)) {
    throw InputError("--cell", "not given, and its default " + cell_file +
                                   " is not below the current folder (run from the repository's "
                                   "root, or give --cell)");
  }
  w.cell = std::make_shared<const kinematics::Cell>(kinematics::Cell::load(cell_file));
  // A watchdog with a safety reserve S watches every pair that can come within S (pruned at the
  // reach margin S): eq. (3) keeps S only for the pairs it is given.
  const double safety_m = vm.count("safety") ? number_flag(vm, "safety", limits::distance) : 0.0;
  w.candidates =
      kinematics::load_candidates(*w.cell, vm["candidates"].as<std::string>(), safety_m);
  w.pairs = w.scope == "inter" ? kinematics::inter_robot_pairs(*w.cell, w.candidates) : w.candidates;
  // The rule is CellWatchdog's (unwatchable_pairs); here it is told with the file and the scope.
  bool nothing = false;
  const std::string problem = unwatchable_pairs(*w.cell, w.pairs, &nothing);
  if (!problem.empty()) {
    const std::string& file = vm["candidates"].as<std::string>();
    const std::string source =
        file.empty()
            ? "the default candidates of the cell " + quoted_excerpt(vm["cell"].as<std::string>())
            : "the candidate file " + quoted_excerpt(file);
    if (!nothing) throw InputError("", source + " under --pairs " + w.scope + ": " + problem);
    throw InputError("", "no pairs to watch: " + source + " (" +
                             std::to_string(w.candidates.size()) +
                             " candidate pairs) under --pairs " + w.scope + " leaves " +
                             (w.pairs.empty()
                                  ? "no pair; the watchdog would answer GO to every cycle"
                                  : std::to_string(w.pairs.size()) +
                                        " pairs, none of two different robots; no collision of "
                                        "the robots with each other would stop the cell"));
  }
  if (const std::string& file = vm["candidates"].as<std::string>(); !file.empty()) {
    // Pairs that can touch first; else, under a safety reserve, those that can come within it.
    const std::string source = "the candidate file " + quoted_excerpt(file);
    w.note = kinematics::unwatched_pairs_note(*w.cell, w.candidates, source);
    if (w.note.empty() && safety_m > 0.0) {
      w.note = kinematics::unwatched_pairs_note(*w.cell, w.candidates, source, safety_m);
    }
  }
  return w;
}

void add_watchdog_flags(po::options_description& d, bool with_backend, bool with_choices) {
  const CellWatchdogOptions defaults;
  if (with_backend) {
    d.add_options()("backend", po::value<std::string>()->default_value(defaults.backend),
                    "distance backend (capwatch backends lists them)");
  }
  if (with_choices) {
    d.add_options()("criterion", po::value<std::string>()->default_value("paper"),
                    "paper | bound")("skip-policy",
                                     po::value<std::string>()->default_value("previous"),
                                     "previous | fallback | stop");
  }
  d.add_options()("response-time",
                  po::value<double>()->default_value(defaults.watchdog.response_time_s),
                  ("t_r of eq. (3), s (the paper measured 0.5 s)" +
                   limit_help(limits::response_time)).c_str())(
      "safety", po::value<double>()->default_value(defaults.watchdog.safety_m),
      ("S of eq. (3), the safety reserve, m" + limit_help(limits::distance)).c_str())(
      "kappa-max", po::value<double>()->default_value(defaults.backend_options.kappa_max),
      ("paper backend: kappa_inf(A) above this (SI units) reports ill_conditioned" +
       limit_help(limits::kappa_max)).c_str())(
      "bound-speeds", po::value<std::string>()->default_value("measured"),
      "bound criterion: joint speeds 'measured' (|dq|/dT of the last period) or 'limits' (joint "
      "velocity limits)");
}

CellWatchdogOptions watchdog_options(const po::variables_map& vm) {
  CellWatchdogOptions o;
  if (vm.count("backend")) o.backend = vm["backend"].as<std::string>();
  if (vm.count("criterion")) o.watchdog.criterion = parse_criterion(vm["criterion"].as<std::string>());
  if (vm.count("skip-policy")) {
    o.watchdog.skip_policy = parse_policy(vm["skip-policy"].as<std::string>());
  }
  o.watchdog.response_time_s = number_flag(vm, "response-time", limits::response_time);
  o.watchdog.safety_m = number_flag(vm, "safety", limits::distance);
  o.backend_options.kappa_max = number_flag(vm, "kappa-max", limits::kappa_max);
  const std::string speeds = vm["bound-speeds"].as<std::string>();
  if (speeds != "measured" && speeds != "limits") {
    throw InputError("--bound-speeds", "unknown value '" + speeds + "' (known: measured, limits)");
  }
  o.bound_from_limits = speeds == "limits";
  if (vm.count("guard")) read_guard_flags(vm, o.backend_options);  // add_guard_flags was declared
  return o;
}

std::string unused_flag_note(const po::variables_map& vm, const std::vector<std::string>& backends,
                             const std::vector<Criterion>* criteria) {
  const auto given = [&](const char* flag) { return vm.count(flag) && !vm[flag].defaulted(); };
  std::string list;
  for (const auto& b : backends) list += (list.empty() ? "" : ",") + b;
  if (given("kappa-max") && std::find(backends.begin(), backends.end(), "paper") == backends.end()) {
    return "--kappa-max has no effect: it is the paper backend's condition limit, and no paper "
           "backend runs (" + list + ")";
  }
  if (criteria != nullptr && given("bound-speeds") &&
      std::find(criteria->begin(), criteria->end(), Criterion::bound) == criteria->end()) {
    return "--bound-speeds has no effect: it chooses the bound criterion's joint speeds, and the "
           "bound criterion does not run (the paper criterion uses the measured speeds of eq. (4))";
  }
  return {};
}

Criterion parse_criterion(const std::string& s, const std::string& flag) {
  return parse_enum<Criterion>(flag, s, criterion_from_string, "paper, bound");
}

SkipPolicy parse_policy(const std::string& s, const std::string& flag) {
  return parse_enum<SkipPolicy>(flag, s, skip_policy_from_string, "previous, fallback, stop");
}

void check_backend(const Registry& registry, const std::string& name, const std::string& flag) {
  if (registry.contains(name)) return;
  std::string known;
  for (const auto& n : registry.names()) known += (known.empty() ? "" : ", ") + n;
  throw InputError(flag, "unknown backend " + quoted_excerpt(name) + " (known: " + known + ")");
}

std::vector<std::string> split_list(const std::string& text, const std::string& flag) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) throw InputError(flag, "empty entry in list '" + text + "'");
    if (std::find(out.begin(), out.end(), item) != out.end()) {
      throw InputError(flag, "'" + item + "' given twice in '" + text + "'");
    }
    out.push_back(item);
  }
  if (out.empty() || text.back() == ',') throw InputError(flag, "empty entry in list '" + text + "'");
  return out;
}

}  // namespace capwatch::cli
