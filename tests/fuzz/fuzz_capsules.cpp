// Capsule (radius) files (load_capsule_spec) for a six-link chain: any bytes give a spec or one
// InputError; a spec has six finite, non-negative link radii and finite tool and base values.
#include "fuzz_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/robot_model.hpp"

#include <cmath>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  const std::string path = fuzz::write_scratch("fuzz.capsules.ini", fuzz::as_text(data, size));
  try {
    const kinematics::CapsuleSpec spec = kinematics::load_capsule_spec(path, 6);
    fuzz::check(spec.link_radius_m.size() == 6, "a spec without six link radii was accepted");
    for (double r : spec.link_radius_m) {
      fuzz::check(std::isfinite(r) && r >= 0.0, "a bad link radius was accepted");
    }
    if (spec.tool) {
      fuzz::check(std::isfinite(spec.tool->length_m) && std::isfinite(spec.tool->radius_m) &&
                      spec.tool->radius_m >= 0.0,
                  "a bad tool was accepted");
    }
    if (spec.base) {
      fuzz::check(spec.base->p0_B.allFinite() && spec.base->p1_B.allFinite() &&
                      std::isfinite(spec.base->radius_m) && spec.base->radius_m >= 0.0,
                  "a bad base capsule was accepted");
    }
  } catch (const InputError&) {
  }
  return 0;
}
