#include "capwatch/core/registry.hpp"

#include "capwatch/core/error.hpp"

#include <stdexcept>

namespace capwatch {

void Registry::add(BackendInfo info, Factory factory) {
  if (contains(info.name)) {
    throw std::logic_error("backend registered twice: " + info.name);
  }
  entries_.push_back({std::move(info), std::move(factory)});
}

std::unique_ptr<DistanceBackend> Registry::create(std::string_view name,
                                                  const BackendOptions& options) const {
  for (const auto& e : entries_) {
    if (e.info.name == name) return e.factory(options);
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
