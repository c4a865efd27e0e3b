#pragma once
// Backends by name. Registration is an explicit register_<name>(Registry&) call per backend.

#include "capwatch/core/backend.hpp"
#include "capwatch/core/limits.hpp"

#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace capwatch {

/// Whether Registry::create runs a backend in a guarded worker process (backends/guarded): a crash,
/// an abort or a spin of the library then fails the query instead of taking the process down.
enum class GuardMode {
  automatic,  ///< guard exactly the backends whose BackendInfo::crash_safe is false ("auto")
  on,         ///< guard every backend
  off,        ///< call the backend in this process
};
/// CLI spelling: "auto", "on", "off".
std::string_view to_string(GuardMode m);
std::optional<GuardMode> guard_mode_from_string(std::string_view s);

/// Time box of one guarded round trip (one pair, or one whole batch), in seconds.
inline constexpr double kDefaultGuardTimeout_s = 1.0;
inline constexpr double kMinGuardTimeout_s = limits::guard_timeout.min;
inline constexpr double kMaxGuardTimeout_s = limits::guard_timeout.max;

/// Settings a backend may read when it is created. Unknown settings are ignored by backends that
/// have no use for them.
struct BackendOptions {
  /// Paper solver: a pair whose kappa_inf(A) (SI units) exceeds this is reported ill_conditioned.
  double kappa_max = 1e6;
  /// Off by default in the library, so that experiments and benchmarks measure the library call
  /// itself; the `pair`, `pairs` and `watchdog` commands default to automatic.
  GuardMode guard = GuardMode::off;
  /// Guarded backends: the time box of one round trip, within [kMinGuardTimeout_s,
  /// kMaxGuardTimeout_s] (checked by Registry::create).
  double guard_timeout_s = kDefaultGuardTimeout_s;
};

/// Throws InputError (field --guard-timeout) unless t_s is within [kMinGuardTimeout_s,
/// kMaxGuardTimeout_s].
void check_guard_timeout(double t_s);

struct BackendInfo {
  std::string name;         ///< --backend spelling
  std::string library;      ///< what it calls ("capwatch", "FCL", ...)
  std::string version;      ///< library version, from the library's own headers
  std::string description;  ///< one line
  /// True when no input that passes is_valid() can abort, crash or hang the calling process
  /// (capwatch's own code, or a library path that was probed on the extreme inputs). False, the
  /// default, for a library that asserts, faults or spins on some inputs: GuardMode::automatic
  /// runs it guarded, and the service refuses to run it unguarded.
  bool crash_safe = false;
  /// Non-empty for a backend known to abort the calling process on some inputs of the adversarial
  /// pair sets (pair_sets.hpp): why. The experiment runner, which calls backends unguarded so
  /// that it measures the library call itself, refuses to run it on them.
  std::string aborts_on_pair_sets;
  /// Non-empty for a backend whose answers have been measured to call capsules that overlap clear
  /// (a distance at or above zero where the reference's is negative), so that a watchdog on it can
  /// say GO to a contact: what was measured and where. The watchdogs that decide at run time (the
  /// service, Python's CellWatchdog) say it before they start; the backend still runs, because the
  /// experiments measure it.
  std::string watchdog_caveat;
};

/// True when a backend described by info, created with mode, runs guarded. The one place of that
/// decision.
bool runs_guarded(const BackendInfo& info, GuardMode mode);

class Registry {
 public:
  using Factory = std::function<std::unique_ptr<DistanceBackend>(const BackendOptions&)>;
  /// Wraps a backend in a guard: gets the unguarded backend, already created, and the options.
  using Guard = std::function<std::unique_ptr<DistanceBackend>(std::unique_ptr<DistanceBackend>,
                                                               const BackendOptions&)>;

  /// Adds a backend; a second backend of the same name is a programming error (throws).
  void add(BackendInfo info, Factory factory);

  /// Installs the guard that create() applies when runs_guarded() says so (register_guard in
  /// backends/guarded does this; register_compiled_backends calls it).
  void set_guard(Guard guard);

  /// Creates a backend by name; throws UnknownBackend (listing the registered names) if absent,
  /// InputError for a guard time box outside its limits, std::logic_error when the backend must
  /// run guarded and no guard is installed.
  std::unique_ptr<DistanceBackend> create(std::string_view name,
                                          const BackendOptions& options = {}) const;

  /// The backend's entry; throws UnknownBackend like create() if absent.
  const BackendInfo& info(std::string_view name) const;

  bool contains(std::string_view name) const;
  /// Registered backends in registration order.
  std::vector<BackendInfo> list() const;
  std::vector<std::string> names() const;

 private:
  struct Entry {
    BackendInfo info;
    Factory factory;
  };
  const Entry& entry(std::string_view name) const;

  std::vector<Entry> entries_;
  Guard guard_;
};

}  // namespace capwatch
