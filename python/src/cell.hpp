#pragma once
// The Python Cell: a loaded cell with its candidate pairs and the pairs a watchdog watches, loaded
// through the CLI's own load_watched_cell (--cell, --candidates, --pairs).

#include "watchdog_flags.hpp"

namespace capwatch::python {

struct PyCell {
  cli::WatchedCell watched;
  std::string path;
};

/// True when every robot of the cell has `joints` joints: only then can one configuration be
/// given as (robots, joints) (Cell.fk, CellWatchdog.step).
bool uniform_joints(const kinematics::Cell& cell, long joints);

}  // namespace capwatch::python
