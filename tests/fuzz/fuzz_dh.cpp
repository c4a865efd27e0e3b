// DH model files (load_dh_chain): any bytes give a chain or one InputError, and a chain it returns
// accepts its mid-range joint vector and runs forward kinematics on it. (Finite results for huge
// lengths are the geometry domain's business, checked where capsules enter a backend.)
#include "fuzz_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/model_loading.hpp"

#include <cmath>
#include <vector>

namespace {

// Mid-range of every joint (0 where a limit is not finite), a vector that passes the limit check.
std::vector<double> mid_range(const capwatch::kinematics::SerialChain& chain) {
  std::vector<double> q;
  for (const auto& j : chain.joints()) {
    const double mid = 0.5 * (j.lower + j.upper);
    q.push_back(std::isfinite(mid) ? mid : 0.0);
  }
  return q;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  const std::string path = fuzz::write_scratch("fuzz_dh.ini", fuzz::as_text(data, size));
  try {
    const kinematics::SerialChain chain = kinematics::load_dh_chain(path);
    const std::vector<double> q = mid_range(chain);
    chain.check_joint_values(q, true, "fuzz", "q");
    kinematics::FkResult fk = chain.make_result();
    chain.forward(q, fk);
    fuzz::check(fk.p_RJ.size() == chain.num_joints(), "forward gave the wrong joint count");
  } catch (const InputError&) {
  }
  return 0;
}
