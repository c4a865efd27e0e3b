#pragma once
// The flags shared by `replay`, `evaluate`, `trajectory` and the `watchdog` service, declared once:
// the cell and the pairs it watches, and the settings of the cell watchdog.

#include "capwatch/watchdog/cell_watchdog.hpp"
#include "cli_support.hpp"

#include <memory>
#include <string>
#include <vector>

namespace capwatch::cli {

/// --cell, --candidates; with_scope adds --pairs inter|all.
void add_cell_flags(po::options_description& d, bool with_scope);

/// A cell, its candidate pairs and the pairs the watchdog watches (the candidates under --pairs).
struct WatchedCell {
  std::shared_ptr<const kinematics::Cell> cell;
  std::vector<PairIndex> candidates;
  std::vector<PairIndex> pairs;
  std::string scope;  ///< "inter" or "all"
  /// For a candidate file that leaves out pairs of two robots that can touch
  /// (kinematics::unwatched_pairs_note), the text of a note; else empty.
  std::string note;
};
WatchedCell load_watched_cell(const po::variables_map& vm);

/// --backend (when with_backend), --criterion, --skip-policy (when with_choices), and always
/// --response-time, --safety, --kappa-max, --bound-speeds.
void add_watchdog_flags(po::options_description& d, bool with_backend, bool with_choices);
/// The options of those flags, and of add_guard_flags where the command declares them; throws
/// InputError naming the flag for a bad value.
CellWatchdogOptions watchdog_options(const po::variables_map& vm);

/// What a flag that the command's choices leave without effect would silently not do, as one note
/// ("" when every given flag has an effect): --kappa-max when no `paper` backend is among
/// `backends`, --bound-speeds when the bound criterion is not among `criteria` (nullptr: the
/// command has no criterion). Flags not declared or not given are not judged. The commands print
/// it on stderr ("capwatch <command>: note: ..."), Python issues it as a UserWarning; a script that
/// gives every backend the same flags still runs.
std::string unused_flag_note(const po::variables_map& vm, const std::vector<std::string>& backends,
                             const std::vector<Criterion>* criteria);

Criterion parse_criterion(const std::string& s, const std::string& flag = "--criterion");
SkipPolicy parse_policy(const std::string& s, const std::string& flag = "--skip-policy");

/// Throws InputError naming `flag` when `name` is not a backend of the registry, listing the known.
void check_backend(const Registry& registry, const std::string& name, const std::string& flag);

/// Comma-separated list; empty entries, duplicates and an empty list are errors naming the flag.
std::vector<std::string> split_list(const std::string& text, const std::string& flag);

}  // namespace capwatch::cli
