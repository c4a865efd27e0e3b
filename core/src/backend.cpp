#include "capwatch/core/backend.hpp"

#include <stdexcept>

namespace capwatch {

bool DistanceBackend::intersects(const Capsule& a, const Capsule& b, double inflate_m) {
  const DistanceResult r = distance(a, b);
  if (!r.ok()) return true;  // unknown is treated as contact
  return r.distance_m <= inflate_m;
}

void DistanceBackend::distance_batch(std::span<const Capsule> capsules,
                                     std::span<const PairIndex> pairs,
                                     std::span<DistanceResult> out) {
  if (out.size() != pairs.size()) {
    throw std::invalid_argument("distance_batch: out.size() != pairs.size()");
  }
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    out[i] = distance(capsules[pairs[i].a], capsules[pairs[i].b]);
  }
}

}  // namespace capwatch
