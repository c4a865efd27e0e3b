#include "capwatch/core/capsule.hpp"

#include <cmath>

namespace capwatch {

bool is_valid(const Capsule& c) {
  return c.p0_W.allFinite() && c.p1_W.allFinite() && std::isfinite(c.radius_m) && c.radius_m >= 0.0;
}

}  // namespace capwatch
