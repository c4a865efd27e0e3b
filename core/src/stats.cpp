#include "capwatch/core/stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace capwatch::stats {

double percentile_sorted(std::span<const double> sorted, double p) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  if (!(p > 0.0 && p <= 100.0)) throw std::invalid_argument("percentile outside (0, 100]");
  // rank = ceil(p/100 * n), 1-based. The product is computed in long double so that p = 99.9 of
  // n = 1000 gives exactly 999 and not 999.0000000000001 rounded up to 1000.
  const long double exact = static_cast<long double>(p) / 100.0L * sorted.size();
  auto rank = static_cast<std::size_t>(std::ceil(exact - 1e-9L));
  rank = std::clamp<std::size_t>(rank, 1, sorted.size());
  return sorted[rank - 1];
}

Distribution describe(std::vector<double>& values) {
  std::sort(values.begin(), values.end());
  Distribution d;
  d.count = values.size();
  d.p50 = percentile_sorted(values, 50.0);
  d.p99 = percentile_sorted(values, 99.0);
  d.p999 = percentile_sorted(values, 99.9);
  d.max = values.empty() ? std::numeric_limits<double>::quiet_NaN() : values.back();
  return d;
}

ErrorSplit split_errors(std::span<const double> distance_m, std::span<const double> reference_m,
                        double tolerance_m) {
  if (distance_m.size() != reference_m.size()) throw std::invalid_argument("size mismatch");
  ErrorSplit s;
  s.pairs = distance_m.size();
  std::vector<double> abs_error;
  abs_error.reserve(distance_m.size());
  for (std::size_t i = 0; i < distance_m.size(); ++i) {
    if (std::isnan(distance_m[i])) {
      ++s.unanswered;
      continue;
    }
    const double error = distance_m[i] - reference_m[i];
    abs_error.push_back(std::abs(error));
    if (error < -tolerance_m) {
      ++s.under;
      s.under_max_m = std::max(s.under_max_m, -error);
    } else if (error > tolerance_m) {
      ++s.over;
      s.over_max_m = std::max(s.over_max_m, error);
      if (reference_m[i] <= 0.0 && distance_m[i] > 0.0) ++s.overlap_called_clear;
    }
  }
  s.compared = abs_error.size();
  std::sort(abs_error.begin(), abs_error.end());
  s.abs_median_m = percentile_sorted(abs_error, 50.0);
  s.abs_p99_m = percentile_sorted(abs_error, 99.0);
  s.abs_max_m = abs_error.empty() ? std::numeric_limits<double>::quiet_NaN() : abs_error.back();
  return s;
}

std::vector<Run> runs(std::span<const bool> flags) {
  std::vector<Run> out;
  for (std::size_t i = 0; i < flags.size(); ++i) {
    if (!flags[i]) continue;
    if (i == 0 || !flags[i - 1]) out.push_back({i, 0});
    ++out.back().length;
  }
  return out;
}

std::size_t streak_bin(std::size_t length) {
  if (length == 0) throw std::invalid_argument("a streak has at least one cycle");
  constexpr std::size_t kUpper[] = {1, 2, 4, 9, 99, 999};
  for (std::size_t b = 0; b < std::size(kUpper); ++b) {
    if (length <= kUpper[b]) return b;
  }
  return std::size(kUpper);
}

const std::vector<std::string>& streak_bin_labels() {
  static const std::vector<std::string> labels{"1", "2", "3-4", "5-9", "10-99", "100-999", ">=1000"};
  return labels;
}

}  // namespace capwatch::stats
