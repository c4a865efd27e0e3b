#pragma once
// The statistics every experiment table is made of: percentiles, the signed error split against the
// reference, run lengths along trajectories and their histogram. Pure functions on plain vectors, so
// that each is checked on a hand-worked input.

#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace capwatch::stats {

/// Nearest-rank percentile of values already sorted ascending: the smallest value v such that at
/// least p % of the values are <= v (p in (0, 100]). NaN when empty. Nearest rank, not interpolation:
/// every reported percentile is a value that was measured.
double percentile_sorted(std::span<const double> sorted, double p);

/// The summary a latency or condition column is reported with.
struct Distribution {
  std::size_t count = 0;
  double p50 = 0.0, p99 = 0.0, p999 = 0.0, max = 0.0;  ///< NaN when count == 0
};
/// Sorts `values` in place and describes them. NaN entries must have been removed by the caller.
Distribution describe(std::vector<double>& values);

/// One backend's distances against the reference, both signed surface distances in metres. A pair
/// whose backend gave no number (NaN distance) is counted in `unanswered` and in nothing else.
struct ErrorSplit {
  std::size_t pairs = 0;       ///< every pair offered
  std::size_t unanswered = 0;  ///< no number from the backend (status != ok)
  std::size_t compared = 0;    ///< pairs == unanswered + compared
  /// error = distance - reference. |error| <= tolerance counts as agreement; beyond it an error is an
  /// under-estimate (error < 0: the false-alarm side) or an over-estimate (error > 0: the unsafe side).
  std::size_t under = 0, over = 0;
  double abs_max_m = 0.0, abs_p99_m = 0.0, abs_median_m = 0.0;  ///< over compared; NaN when none
  double under_max_m = 0.0;  ///< largest reference - distance among under-estimates (0 when none)
  double over_max_m = 0.0;   ///< largest distance - reference among over-estimates (0 when none)
  /// Over-estimates that turn a real overlap (reference <= 0) into "no collision" (distance > 0).
  std::size_t overlap_called_clear = 0;
};
ErrorSplit split_errors(std::span<const double> distance_m, std::span<const double> reference_m,
                        double tolerance_m);

/// A maximal run of consecutive true flags.
struct Run {
  std::size_t start = 0;
  std::size_t length = 0;
  friend bool operator==(const Run&, const Run&) = default;
};
std::vector<Run> runs(std::span<const bool> flags);

/// Histogram over the fixed bins of streak_bin_labels(): lengths 1, 2, 3-4, 5-9, 10-99, 100-999,
/// >= 1000. A length of 0 is not a streak and is rejected (std::invalid_argument).
std::size_t streak_bin(std::size_t length);
const std::vector<std::string>& streak_bin_labels();

}  // namespace capwatch::stats
