// URDF models (load_chain on a file starting with '<', i.e. urdfdom and capwatch's chain
// extraction): any bytes give a chain or one InputError, and a chain accepts its mid-range joint
// vector and runs forward kinematics on it.
#include "fuzz_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/model_loading.hpp"

#include <cmath>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  const std::string path = fuzz::write_scratch("fuzz.urdf", fuzz::as_text(data, size));
  try {
    const kinematics::SerialChain chain = kinematics::load_urdf_chain(path);
    std::vector<double> q;
    for (const auto& j : chain.joints()) {
      const double mid = 0.5 * (j.lower + j.upper);
      q.push_back(std::isfinite(mid) ? mid : 0.0);
    }
    chain.check_joint_values(q, true, "fuzz", "q");
    kinematics::FkResult fk = chain.make_result();
    chain.forward(q, fk);
    fuzz::check(fk.p_RJ.size() == chain.num_joints(), "forward gave the wrong joint count");
  } catch (const InputError&) {
  }
  return 0;
}
