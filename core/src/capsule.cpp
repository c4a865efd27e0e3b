#include "capwatch/core/capsule.hpp"

#include "capwatch/core/format.hpp"

#include <algorithm>
#include <cmath>

namespace capwatch {

std::string coordinate_domain_error(double x) {
  if (coordinate_in_domain(x)) return {};
  return "coordinate " + format_double(x) + " is outside [" + format_double(-kMaxCoordinate_m) +
         ", " + format_double(kMaxCoordinate_m) + "] m";
}

std::string radius_domain_error(double r) {
  if (radius_in_domain(r)) return {};
  if (r < 0.0) return "radius " + format_double(r) + " is negative";
  return "radius " + format_double(r) + " is outside [0, " + format_double(kMaxRadius_m) + "] m";
}

Eigen::Vector3d closest_point_on_segment(const Eigen::Vector3d& x_W, const Capsule& c) {
  const Eigen::Vector3d d_W = c.p1_W - c.p0_W;
  const double dd = d_W.squaredNorm();
  if (dd == 0.0) return c.p0_W;
  const double t = std::clamp((x_W - c.p0_W).dot(d_W) / dd, 0.0, 1.0);
  if (t == 0.0) return c.p0_W;
  if (t == 1.0) return c.p1_W;
  return c.p0_W + t * d_W;
}

}  // namespace capwatch
