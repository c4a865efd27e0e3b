#include "capwatch/core/frames.hpp"

#include <cmath>

namespace capwatch {

Eigen::Matrix3d rotation_with_z_along(const Eigen::Vector3d& z_W) {
  const double sign = std::copysign(1.0, z_W.z());
  const double a = -1.0 / (sign + z_W.z());
  const double b = z_W.x() * z_W.y() * a;
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(1.0 + sign * z_W.x() * z_W.x() * a, sign * b, -sign * z_W.x());
  R.col(1) = Eigen::Vector3d(b, sign + z_W.y() * z_W.y() * a, -z_W.y());
  R.col(2) = z_W;
  return R;
}

}  // namespace capwatch
