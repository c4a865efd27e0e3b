#pragma once
// The Python Cell: a loaded cell with its candidate pairs and the pairs a watchdog watches, loaded
// through the CLI's own load_watched_cell (--cell, --candidates, --pairs).

#include "watchdog_flags.hpp"

namespace capwatch::python {

struct PyCell {
  cli::WatchedCell watched;
  std::string path;
};

}  // namespace capwatch::python
