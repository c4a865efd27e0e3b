#pragma once
// Capsules for tests, written as their two endpoints and radius.

#include "capwatch/core/capsule.hpp"

#include <Eigen/Core>

namespace capwatch::testing {

/// The capsule from p0 to p1 (world frame, m) with radius r (m; 0: a bare segment).
inline Capsule seg(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r = 0.0) {
  Capsule c;
  c.p0_W = p0;
  c.p1_W = p1;
  c.radius_m = r;
  return c;
}

}  // namespace capwatch::testing
