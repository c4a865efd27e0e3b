// A build without SIMD (CAPWATCH_WITH_SIMD=OFF) has no lane kernel: configuration batches take
// their scalar path (Cell::capsules_W and the backend's lean batch).
#include "config_lanes.hpp"

#include <stdexcept>

namespace capwatch::kinematics::config_lanes {

bool available() { return false; }

bool forward(const Plan&, const double*, std::size_t, double*) { return false; }

void signed_distances(const Plan&, const PairIndex*, std::size_t, const double*, std::size_t,
                      double*) {
  throw std::logic_error("config_lanes::signed_distances: no lane kernel in this build");
}

void forward_robots(const RobotGroup&, const double*, const double*, const double*, Capsule*) {
  throw std::logic_error("config_lanes::forward_robots: no lane kernel in this build");
}

}  // namespace capwatch::kinematics::config_lanes
