#include "capwatch/core/limits.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"

#include <array>
#include <charconv>
#include <cmath>

namespace capwatch {
namespace {

constexpr std::array kAll{
    limits::threads,        limits::trajectories,  limits::sweep_count,
    limits::trajectory_count, limits::grid_steps,  limits::grid_points,
    limits::pair_count,     limits::samples,       limits::substeps,
    limits::max_cycles,     limits::shards,        limits::shard_index,        limits::seed,
    limits::duration,       limits::period,        limits::trajectory_samples,
    limits::response_time,  limits::time_window,   limits::stale_after,
    limits::rate,           limits::distance,      limits::reach,      limits::tolerance,
    limits::scale,          limits::slowest_factor, limits::fraction,
    limits::kappa_max,      limits::output_bytes,
};

[[noreturn]] void fail(const SourceRef& where, const std::string& message) {
  throw InputError(where.source, where.line, where.field, message);
}

}  // namespace

std::span<const Limit> all_limits() { return kAll; }

std::string range_text(const Limit& limit) {
  std::string out = "[" + format_double(limit.min) + ", " + format_double(limit.max) + "]";
  if (!limit.unit.empty()) out += " " + std::string(limit.unit);
  return out;
}

double check_limit(double value, const Limit& limit, const SourceRef& where) {
  if (!(std::isfinite(value) && value >= limit.min && value <= limit.max)) {
    fail(where, format_double(value) + " is outside the limit " + std::string(limit.name) + " = " +
                    range_text(limit));
  }
  return value;
}

std::int64_t parse_limited_integer(std::string_view text, const Limit& limit,
                                   const SourceRef& where) {
  const std::string_view t = trim(text);
  std::int64_t value = 0;
  const char* begin = t.data();
  const char* end = t.data() + t.size();
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (t.empty() || ec != std::errc{} || ptr != end) {
    fail(where, quoted_excerpt(t) + " is not an integer in the limit " + std::string(limit.name) +
                    " = " + range_text(limit));
  }
  const double v = static_cast<double>(value);
  if (!(v >= limit.min && v <= limit.max)) {
    fail(where, quoted_excerpt(t) + " is outside the limit " + std::string(limit.name) + " = " +
                    range_text(limit));
  }
  return value;
}

double parse_limited_double(std::string_view text, const Limit& limit, const SourceRef& where) {
  return check_limit(parse_double(text, where), limit, where);
}

void check_output_size(double estimated_bytes, bool force, const std::string& what) {
  if (force || estimated_bytes <= limits::output_bytes.max) return;
  throw InputError(what, "the output is estimated at " + format_double(std::ceil(estimated_bytes)) +
                             " bytes, above the limit output_bytes = " +
                             range_text(limits::output_bytes) + "; give --force to write it");
}

}  // namespace capwatch
