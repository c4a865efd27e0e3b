#pragma once
// A replay as one self-contained HTML page: the cell's capsules moving in 3-D (three.js), each
// watched pair's margin as colour, the deciding pair, critical points and velocities, and a
// timeline of every replayed watchdog (docs/viewer.md). The data comes from capwatch::replay and
// the cell's own forward kinematics (CellWatchdog::capsules_W); nothing here decides anything.

#include "capwatch/core/registry.hpp"
#include "capwatch/kinematics/cell.hpp"
#include "capwatch/watchdog/replay.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace capwatch::viewer {

/// What the page shows in its settings corner besides each run's own backend, criterion and
/// skip policy.
struct ViewSettings {
  std::string cell;        ///< the cell file
  std::string trajectory;  ///< the trajectory file, or "generated, seed N"
  std::string scope;       ///< "inter" or "all"
  std::string revision;    ///< of the binary that replayed
};

/// One replayed watchdog, cycle by cycle (index = cycle of View::t_s).
struct ViewRun {
  std::string backend;
  Criterion criterion = Criterion::paper;
  SkipPolicy skip_policy = SkipPolicy::previous;
  double response_time_s = 0.0;
  double safety_m = 0.0;
  ReplaySummary summary;
  std::vector<std::uint8_t> stop, reason;  ///< reason: StopReason as a number
  std::vector<std::int16_t> deciding_pair;  ///< -1: none
  std::vector<std::uint8_t> skipped;       ///< pairs skipped (at most 255)
  /// The deciding pair's distance, margin and kappa (NaN where none).
  std::vector<float> distance_m, margin_m, kappa;
  /// The deciding pair's critical points (eq. 5) and their velocities (eq. 4): 6 per cycle (a, b).
  std::vector<float> critical_W, velocity_W;
  /// Every watched pair's margin, pairs.size() per cycle (NaN where the pair had none).
  std::vector<float> pair_margins_m;
};

/// Everything one page shows.
struct View {
  ViewSettings settings;
  std::vector<std::string> component_names;
  std::vector<std::uint32_t> robot_of;
  std::vector<std::string> robot_names;
  std::vector<double> radii_m;
  std::vector<PairIndex> pairs;
  std::vector<double> t_s;  ///< cycle times (the primed first sample has no cycle)
  /// Capsule end points per cycle: components x 6 (p0, p1) per cycle, world frame.
  std::vector<double> capsules_W;
  std::vector<ViewRun> runs;
};

/// Builds a View from replays of one trajectory.
class ViewBuilder {
 public:
  ViewBuilder(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs,
              ViewSettings settings);
  /// capwatch::replay with an observer that records this run (and, on the first run, the
  /// capsules of every cycle). Every run must replay the same trajectory.
  ReplayResult add_run(const Trajectory& trajectory, const ReplayOptions& options,
                       const Registry& registry,
                       const std::optional<std::optional<double>>& first_contact_t_s = std::nullopt);
  const View& view() const { return view_; }

 private:
  const kinematics::Cell& cell_;
  std::vector<PairIndex> pairs_;
  View view_;
};

/// The page's data (docs/viewer.md, "Data format"): JSON with the per-cycle arrays quantised and
/// base64-encoded little-endian typed arrays.
std::string view_json(const View& view);

/// An upper bound of view_json's size in bytes.
double estimated_view_bytes(std::size_t cycles, std::size_t components, std::size_t pairs,
                            std::size_t runs);

/// Checks that `text` (read from `source`) is a view_json document of this version: its header,
/// no character a view never writes, well-formed JSON throughout, and the view's fields as the
/// page reads them (every key with its type, every per-cycle array of the size the cycle,
/// component and pair counts give, cycle times finite and increasing, every index and reason in
/// range); throws InputError naming source, the field (its path, "runs[0].stop") and what is wrong.
void check_view_json(const std::string& text, const std::string& source);

/// Where the page's three.js and its license come from (found when capwatch was configured).
std::string three_js_path();
std::string three_js_license_path();

/// Throws the InputError of view_html when three.js or its license is missing (to fail before a
/// long replay rather than after it).
void check_view_assets();

/// The page: the embedded template and viewer script, three.js and its license inlined, and the
/// data. Throws InputError naming the three.js file (or its license) when it is missing.
std::string view_html(std::string_view view_json, const std::string& title);
/// The same with three.js and its license read from the given paths.
std::string view_html(std::string_view view_json, const std::string& title,
                      const std::string& three_js, const std::string& three_js_license);

/// One row of an index page: a link and what it shows.
struct IndexRow {
  std::string href;   ///< the view's file name
  std::string label;  ///< "trajectory 63 (seed 64)"
  /// Per column (one per replayed watchdog): outcome words and the lead time.
  std::vector<std::string> outcome;
  std::vector<double> lead_time_s;
  std::vector<bool> false_stop;
  std::optional<double> first_contact_t_s;
};

/// An index page (no script): one row per view, one column per watchdog (`columns`).
std::string index_html(const std::string& title, const std::vector<std::string>& columns,
                       const std::vector<IndexRow>& rows);

}  // namespace capwatch::viewer
