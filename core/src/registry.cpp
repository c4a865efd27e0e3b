#include "capwatch/core/registry.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"

#include <cmath>
#include <stdexcept>

namespace capwatch {

std::string_view to_string(GuardMode m) {
  switch (m) {
    case GuardMode::automatic: return "auto";
    case GuardMode::on: return "on";
    case GuardMode::off: return "off";
  }
  return "?";
}

std::optional<GuardMode> guard_mode_from_string(std::string_view s) {
  for (GuardMode m : {GuardMode::automatic, GuardMode::on, GuardMode::off}) {
    if (to_string(m) == s) return m;
  }
  return std::nullopt;
}

bool runs_guarded(const BackendInfo& info, GuardMode mode) {
  switch (mode) {
    case GuardMode::automatic: return !info.crash_safe;
    case GuardMode::on: return true;
    case GuardMode::off: return false;
  }
  return true;
}

void Registry::add(BackendInfo info, Factory factory) {
  if (contains(info.name)) {
    throw std::logic_error("backend registered twice: " + info.name);
  }
  entries_.push_back({std::move(info), std::move(factory)});
}

void check_guard_timeout(double t_s) {
  check_limit(t_s, limits::guard_timeout, {"--guard-timeout", 0, ""});
}

void Registry::set_guard(Guard guard) { guard_ = std::move(guard); }

std::unique_ptr<DistanceBackend> Registry::create(std::string_view name,
                                                  const BackendOptions& options) const {
  const Entry& e = entry(name);
  if (!runs_guarded(e.info, options.guard)) return e.factory(options);
  check_guard_timeout(options.guard_timeout_s);
  if (!guard_) {
    throw std::logic_error("backend '" + e.info.name + "' must run guarded, and this registry "
                           "has no guard (register_guard)");
  }
  return guard_(e.factory(options), options);
}

const BackendInfo& Registry::info(std::string_view name) const { return entry(name).info; }

const Registry::Entry& Registry::entry(std::string_view name) const {
  for (const auto& e : entries_) {
    if (e.info.name == name) return e;
  }
  std::string known;
  for (const auto& e : entries_) known += (known.empty() ? "" : ", ") + e.info.name;
  throw UnknownBackend("--backend",
                       "unknown backend '" + std::string(name) + "' (known: " + known + ")");
}

bool Registry::contains(std::string_view name) const {
  for (const auto& e : entries_) {
    if (e.info.name == name) return true;
  }
  return false;
}

std::vector<BackendInfo> Registry::list() const {
  std::vector<BackendInfo> out;
  for (const auto& e : entries_) out.push_back(e.info);
  return out;
}

std::vector<std::string> Registry::names() const {
  std::vector<std::string> out;
  for (const auto& e : entries_) out.push_back(e.info.name);
  return out;
}

}  // namespace capwatch
