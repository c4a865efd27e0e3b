#pragma once
// Generated cells of many identical robots, for the scaling benchmarks and the service tests.

#include <string>
#include <string_view>

namespace capwatch::kinematics {

enum class CellLayout {
  /// Robot k of N at angle 2 pi k / N on a circle about the world origin, facing the centre, so
  /// that neighbours are `spacing_m` apart (N = 2: two robots facing each other).
  ring,
  /// Robot k at x = k * spacing_m on the x axis, every robot facing +y (side by side), so that
  /// every two neighbours stand alike.
  line,
};
const char* to_string(CellLayout layout);

/// The text of a cell file (README "Cell files") of `robots` robots r1..rN, each with the model
/// and capsule files given as written into the file (relative to the cell file or absolute).
/// Throws InputError for robots outside [1, kMaxCellRobots] or a spacing that is not finite and
/// positive.
std::string generated_cell_ini(std::size_t robots, CellLayout layout, double spacing_m,
                               std::string_view model, std::string_view capsules,
                               std::string_view header_comment);

}  // namespace capwatch::kinematics
