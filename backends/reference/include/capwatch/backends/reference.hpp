#pragma once
// The oracle: segment distance in quad precision (__float128). Slow by design; it is the ground truth
// of every accuracy figure capwatch reports.

#include "capwatch/core/backend.hpp"
#include "capwatch/core/registry.hpp"

namespace capwatch {

class ReferenceBackend final : public DistanceBackend {
 public:
  std::string_view name() const override { return "reference"; }
  BackendCapabilities capabilities() const override {
    BackendCapabilities c;
    c.exact_arithmetic = true;
    return c;
  }
  std::unique_ptr<DistanceBackend> clone() const override;

 protected:
  DistanceResult do_distance(const Capsule& a, const Capsule& b) override;
};

void register_reference(Registry& registry);

}  // namespace capwatch
