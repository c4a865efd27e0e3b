#pragma once
// The invariant the model-file harnesses (fuzz_dh, fuzz_urdf) share: a chain a loader returns
// accepts its mid-range joint vector and runs forward kinematics on it. (Finite results for huge
// lengths are the geometry domain's business, checked where capsules enter a backend.)

#include "fuzz_support.hpp"

#include "capwatch/kinematics/model_loading.hpp"

#include <cmath>
#include <vector>

namespace capwatch::fuzz {

/// Mid-range of every joint (0 where a limit is not finite), a vector that passes the limit check;
/// check_joint_values throwing InputError on it is the harness's business to let through.
inline void check_chain_runs(const kinematics::SerialChain& chain) {
  std::vector<double> q;
  for (const auto& j : chain.joints()) {
    const double mid = 0.5 * (j.lower + j.upper);
    q.push_back(std::isfinite(mid) ? mid : 0.0);
  }
  chain.check_joint_values(q, true, "fuzz", "q");
  kinematics::FkResult fk = chain.make_result();
  chain.forward(q, fk);
  check(fk.p_RJ.size() == chain.num_joints(), "forward gave the wrong joint count");
}

}  // namespace capwatch::fuzz
