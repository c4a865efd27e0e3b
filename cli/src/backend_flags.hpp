#pragma once
// The backend flags of `capwatch pair` and `pairs` (--backend, --kappa-max, --guard,
// --guard-timeout) and the backend they create; the Python module's Backend uses the same.

#include "capwatch/core/backend.hpp"
#include "cli_support.hpp"

#include <memory>

namespace capwatch::cli {

/// Declares --backend (required), --kappa-max and the guard flags.
void add_backend_options(po::options_description& desc);
/// The backend those flags name, created from the registry with their options.
std::unique_ptr<DistanceBackend> make_backend(const po::variables_map& vm);

}  // namespace capwatch::cli
