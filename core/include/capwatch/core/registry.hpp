#pragma once
// Backends by name. Registration is an explicit register_<name>(Registry&) call per backend.

#include "capwatch/core/backend.hpp"

#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace capwatch {

/// Settings a backend may read when it is created. Unknown settings are ignored by backends that
/// have no use for them.
struct BackendOptions {
  /// Paper solver: a pair whose kappa_inf(A) (SI units) exceeds this is reported ill_conditioned.
  double kappa_max = 1e6;
};

struct BackendInfo {
  std::string name;         ///< --backend spelling
  std::string library;      ///< what it calls ("capwatch", "FCL", ...)
  std::string version;      ///< library version, from the library's own headers
  std::string description;  ///< one line
};

class Registry {
 public:
  using Factory = std::function<std::unique_ptr<DistanceBackend>(const BackendOptions&)>;

  /// Adds a backend; a second backend of the same name is a programming error (throws).
  void add(BackendInfo info, Factory factory);

  /// Creates a backend by name; throws UnknownBackend (listing the registered names) if absent.
  std::unique_ptr<DistanceBackend> create(std::string_view name,
                                          const BackendOptions& options = {}) const;

  bool contains(std::string_view name) const;
  /// Registered backends in registration order.
  std::vector<BackendInfo> list() const;
  std::vector<std::string> names() const;

 private:
  struct Entry {
    BackendInfo info;
    Factory factory;
  };
  std::vector<Entry> entries_;
};

}  // namespace capwatch
