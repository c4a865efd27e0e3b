#include "capwatch/kinematics/cell_generator.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/kinematics/cell.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

namespace capwatch::kinematics {

const char* to_string(CellLayout layout) {
  return layout == CellLayout::ring ? "ring" : "line";
}

std::string generated_cell_ini(std::size_t robots, CellLayout layout, double spacing_m,
                               std::string_view model, std::string_view capsules,
                               std::string_view header_comment) {
  if (robots < 1 || robots > kMaxCellRobots) {
    throw InputError("", 0, "robots",
                     std::to_string(robots) + " robots (1 to " + std::to_string(kMaxCellRobots) +
                         ")");
  }
  if (!(spacing_m > 0.0) || !std::isfinite(spacing_m)) {
    throw InputError("", 0, "spacing", "must be finite and positive");
  }
  std::ostringstream out;
  std::istringstream comment{std::string(header_comment)};
  for (std::string line; std::getline(comment, line);) out << "# " << line << '\n';
  const double pi = std::numbers::pi;
  // Neighbours on the ring are a chord 2 R sin(pi / N) apart.
  const double ring_radius_m =
      robots > 1 ? spacing_m / (2.0 * std::sin(pi / static_cast<double>(robots))) : 0.0;
  for (std::size_t k = 0; k < robots; ++k) {
    double x = 0.0, y = 0.0, yaw = 0.0;
    if (layout == CellLayout::ring) {
      const double angle = 2.0 * pi * static_cast<double>(k) / static_cast<double>(robots);
      x = ring_radius_m * std::cos(angle);
      y = ring_radius_m * std::sin(angle);
      yaw = angle + pi;  // facing the centre
      if (yaw > pi) yaw -= 2.0 * pi;
    } else {
      x = spacing_m * static_cast<double>(k);
      yaw = pi / 2.0;  // side by side, every robot facing +y
    }
    // Rounding noise of cos/sin near zero printed as a clean 0.
    if (std::abs(x) < 1e-12) x = 0.0;
    if (std::abs(y) < 1e-12) y = 0.0;
    out << "\n[robot]\nname = r" << k + 1 << "\nmodel = " << model << "\ncapsules = " << capsules
        << "\nbase_xyz_m = " << format_double(x) << ", " << format_double(y)
        << ", 0\nbase_rpy_rad = 0, 0, " << format_double(yaw) << '\n';
  }
  return out.str();
}

}  // namespace capwatch::kinematics
