#pragma once
// The parts of `capwatch replay` that the Python module (python/) calls too: the --substeps flag,
// the replay options read from the flags, and the summary JSON.

#include "capwatch/watchdog/replay.hpp"
#include "cli_support.hpp"

#include <string>

namespace capwatch::cli {

/// --substeps: the ground truth grid of a replay.
void add_substeps_flag(po::options_description& d);
/// The watchdog options (watchdog_options) and --substeps of a replay's flags.
ReplayOptions replay_options(const po::variables_map& vm);

}  // namespace capwatch::cli
