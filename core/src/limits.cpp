#include "capwatch/core/limits.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>

namespace capwatch {
namespace {

constexpr std::array kAll{
    limits::threads,        limits::trajectories,  limits::sweep_count,
    limits::trajectory_count, limits::grid_steps,  limits::grid_points,  limits::trajectory_runs,
    limits::pair_count,     limits::samples,       limits::cell_robots,    limits::substeps,
    limits::max_cycles,     limits::shards,        limits::shard_index,        limits::seed,
    limits::duration,       limits::period,        limits::trajectory_samples,
    limits::sample_time,    limits::sample_step,
    limits::response_time,  limits::time_window,   limits::stale_after,
    limits::identify_within, limits::guard_timeout,
    limits::rate,           limits::distance,      limits::reach,      limits::tolerance,
    limits::scale,          limits::slowest_factor, limits::fraction,
    limits::kappa_max,      limits::base_angle,   limits::model_angle, limits::joint_angle, limits::output_bytes, limits::input_bytes,
    limits::line_bytes,
};

// Integers as integers, other values in the shortest text that reads back the same: limits and
// the values checked against them are short decimals, and "%.17g" would print 0.1 as
// 0.10000000000000001.
std::string number_text(double v) {
  char buf[64];
  if (std::isfinite(v) && v == std::trunc(v) && std::abs(v) < 1e16) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
    return buf;
  }
  if (!std::isfinite(v)) return format_double(v);
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc{} ? std::string(buf, end) : format_double(v);
}

[[noreturn]] void fail(const SourceRef& where, const std::string& message) {
  throw InputError(where.source, where.line, where.field, message);
}

}  // namespace

std::span<const Limit> all_limits() { return kAll; }

std::string limit_number_text(double value) { return number_text(value); }

std::string range_text(const Limit& limit) {
  std::string out = "[" + number_text(limit.min) + ", " + number_text(limit.max) + "]";
  if (!limit.unit.empty()) out += " " + std::string(limit.unit);
  return out;
}

double check_limit(double value, const Limit& limit, const SourceRef& where) {
  if (!(std::isfinite(value) && value >= limit.min && value <= limit.max)) {
    fail(where, number_text(value) + " is outside the limit " + std::string(limit.name) + " = " +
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
  throw InputError(what, "the output is estimated at " + number_text(std::ceil(estimated_bytes)) +
                             " bytes, above the limit output_bytes = " +
                             range_text(limits::output_bytes) + "; give --force to write it");
}

}  // namespace capwatch
