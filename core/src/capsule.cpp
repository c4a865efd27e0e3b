#include "capwatch/core/capsule.hpp"

#include <algorithm>

#include <cmath>

namespace capwatch {

bool is_valid(const Capsule& c) {
  return c.p0_W.allFinite() && c.p1_W.allFinite() && std::isfinite(c.radius_m) && c.radius_m >= 0.0;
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
