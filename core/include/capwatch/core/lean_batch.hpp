#pragma once
// Which batch query a caller of many pairs asks a backend: the lean one or the full results.

#include "capwatch/core/backend.hpp"

namespace capwatch {

/// Whether the lean batches (signed_distance_batch, closest_points_batch) tell a caller all it needs
/// of a backend: a separation distance, and no pair declined with a skip status. False for the
/// paper solver (paper_diagnostics), whose skip statuses and kappa only distance_batch's full
/// results carry, and for boolean backends; the watchdog cycle and the configuration batches then
/// ask for the full results (or intersects).
inline bool lean_batch_suffices(const BackendCapabilities& caps) {
  return caps.separation_distance && !caps.paper_diagnostics;
}

}  // namespace capwatch
