#pragma once
// The one table of limits on what a user may ask for: every count, thread number, seed, duration,
// period and substep that comes from a flag or a config key is checked against a named Limit here,
// so that a typo cannot start unbounded work (a hang, a multi-gigabyte file, a wrapped "-1") and
// the error names the flag, the value and the limit. docs/experiments.md ("Limits") lists the same
// table; a test compares the two.

#include "capwatch/core/parse.hpp"

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace capwatch {

/// A closed range [min, max] of one kind of value. Integers are exact up to 2^53.
struct Limit {
  std::string_view name;  ///< the name errors and the docs table use
  double min;
  double max;
  std::string_view unit;  ///< "s", "m", "bytes", ... ("" for counts)
};

namespace limits {
// Work: counts and threads.
inline constexpr Limit threads{"threads", 1, 256, ""};
inline constexpr Limit trajectories{"trajectories", 1, 100000, ""};
/// A config count where 0 switches the sweep off (trajectories.count, pairs.count, ...).
inline constexpr Limit sweep_count{"sweep_count", 0, 100000000, ""};
inline constexpr Limit trajectory_count{"trajectory_count", 0, 100000, ""};
inline constexpr Limit grid_steps{"grid_steps", 2, 10000, ""};
inline constexpr Limit grid_points{"grid_points", 1, 10000000, ""};
/// Replays of an experiment's trajectory sweep: trajectories x axis sets x watchdog settings and
/// combinations (checked before anything is allocated; --force does not lift it).
inline constexpr Limit trajectory_runs{"trajectory_runs", 0, 10000000, ""};
inline constexpr Limit pair_count{"pair_count", 1, 100000000, ""};
inline constexpr Limit samples{"samples", 0, 100000000, ""};
inline constexpr Limit cell_robots{"cell_robots", 1, 32, ""};
inline constexpr Limit substeps{"substeps", 1, 1000, ""};
inline constexpr Limit max_cycles{"max_cycles", 0, 1e12, ""};
inline constexpr Limit realtime_priority{"realtime_priority", 0, 98, ""};
inline constexpr Limit shards{"shards", 1, 10000, ""};
inline constexpr Limit shard_index{"shard_index", 0, 9999, ""};
/// Seeds are integers a double holds exactly (and JSON numbers keep).
inline constexpr Limit seed{"seed", 0, 9007199254740991.0, ""};
// Time.
inline constexpr Limit duration{"duration", 0.001, 3600, "s"};
inline constexpr Limit period{"period", 0.0001, 10, "s"};
/// A trajectory's sample times: clock times, so absolute ones (Unix seconds) fit, where a double
/// still resolves 2e-6 s.
inline constexpr Limit sample_time{"sample_time", -1e10, 1e10, "s"};
/// The step from one sample to the next: at least the shortest period (eq. (4) divides by it), a
/// gap of any length up to the span of the sample times above.
inline constexpr Limit sample_step{"sample_step", 0.0001, 2e10, "s"};
/// Samples of one trajectory (duration / period + 1): a trajectory has at least two.
inline constexpr Limit trajectory_samples{"trajectory_samples", 2, 10000000, ""};
inline constexpr Limit response_time{"response_time", 0, 60, "s"};
inline constexpr Limit time_window{"time_window", 0, 3600, "s"};
inline constexpr Limit stale_after{"stale_after", 0.000001, 3600, "s"};
/// A connection to the service that has not said which robot it is, or that it only listens.
inline constexpr Limit identify_within{"identify_within", 0.001, 3600, "s"};
/// One round trip to a guarded backend's worker (below the minimum a healthy worker cannot answer).
inline constexpr Limit guard_timeout{"guard_timeout", 0.001, 600, "s"};
inline constexpr Limit rate{"rate", 0, 1000000, "Hz"};
// Geometry and motion.
inline constexpr Limit distance{"distance", 0, 100, "m"};
/// A reach that must not be zero (the shared-workspace radius).
inline constexpr Limit reach{"reach", 0.001, 100, "m"};
inline constexpr Limit tolerance{"tolerance", 0, 1, "m"};
inline constexpr Limit scale{"scale", 0.001, 1000, ""};
inline constexpr Limit slowest_factor{"slowest_factor", 1, 1000, ""};
inline constexpr Limit fraction{"fraction", 0, 1, ""};
inline constexpr Limit kappa_max{"kappa_max", 1, 1e300, ""};
/// A base's roll, pitch or yaw: every orientation lies within one turn each way; values beyond
/// 10 rad are most likely degrees.
inline constexpr Limit base_angle{"base_angle", -10, 10, "rad"};
/// A fixed angle of a robot model (a DH row's alpha or theta offset): as base_angle, one turn each
/// way is every angle, and beyond 10 rad is most likely degrees.
inline constexpr Limit model_angle{"model_angle", -10, 10, "rad"};
/// A revolute or continuous joint's limits and values: about 3.2 turns each way. The widest joint of
/// a real arm turns less (the IRB 120's sixth joint +-400 deg = 6.98 rad, a UR arm's +-360 deg =
/// 6.28 rad); a value beyond is most likely degrees, and at 1e300 rad sin and cos mean nothing.
inline constexpr Limit joint_angle{"joint_angle", -20, 20, "rad"};
// Output.
/// A file (or a results folder) estimated above this is refused unless --force is given.
inline constexpr Limit output_bytes{"output_bytes", 0, 1073741824.0, "bytes"};
/// A text input read whole (read_text_file): files, devices and pipes alike.
inline constexpr Limit input_bytes{"input_bytes", 0, 1073741824.0, "bytes"};
/// One line of a CSV or INI input.
inline constexpr Limit line_bytes{"line_bytes", 0, 16777216.0, "bytes"};
}  // namespace limits

/// Every limit above, in the order of the docs table.
std::span<const Limit> all_limits();

/// A limit or a value checked against one as text: integers in full, other numbers in the shortest
/// form that reads back the same ("0.004", "1e+300").
std::string limit_number_text(double value);

/// "[1, 256]" (with the unit when it has one: "[0.001, 3600] s").
std::string range_text(const Limit& limit);

/// Returns `value` when it is finite and within the limit; else throws InputError at `where`:
/// "<where>: <value> is outside the limit <name> = [min, max]".
double check_limit(double value, const Limit& limit, const SourceRef& where);

/// Parses the whole of `text` as a decimal integer (a sign allowed, no exponent, no fraction) and
/// checks it against the limit; "-1", "1e9" and "3.5" are errors naming `where` and the limit.
std::int64_t parse_limited_integer(std::string_view text, const Limit& limit,
                                   const SourceRef& where);

/// Parses a finite number and checks it against the limit.
double parse_limited_double(std::string_view text, const Limit& limit, const SourceRef& where);

/// Refuses to write an output estimated at `estimated_bytes` above limits::output_bytes unless
/// `force`; `what` names the output ("--out" or a file). The message says how to override.
void check_output_size(double estimated_bytes, bool force, const std::string& what);

}  // namespace capwatch
