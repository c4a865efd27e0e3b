#pragma once
// Registers every backend this build compiled, in a fixed order (the order `capwatch backends`
// prints), and the guard (backends/guarded) that BackendOptions::guard selects.

#include "capwatch/core/registry.hpp"

namespace capwatch {

void register_compiled_backends(Registry& registry);

/// A registry holding every compiled backend.
Registry make_registry();

}  // namespace capwatch
