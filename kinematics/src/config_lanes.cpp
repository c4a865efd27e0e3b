// Dynamic dispatch of the configuration batch's lane kernel (config_lanes-inl.h). hwy/
// foreach_target.h compiles this file once per target, as the exact kernel's exact_batch.cpp, and
// the dispatch follows the same process-wide choice (CAPWATCH_SIMD or exact_simd_force, see
// capwatch/backends/exact_simd.hpp): the lanes run on the target the exact kernel runs on.

#ifndef HWY_DISABLED_TARGETS
#define HWY_DISABLED_TARGETS HWY_SSSE3  // as in the exact kernel: SSE4 or the fallback instead
#endif

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "config_lanes.cpp"  // this file, found through the private include path
#include <hwy/foreach_target.h>                // must come before highway.h

#include <hwy/highway.h>

#include "config_lanes-inl.h"

#if HWY_ONCE
namespace capwatch::kinematics::config_lanes {

HWY_EXPORT(Forward);
HWY_EXPORT(SignedDistances);
HWY_EXPORT(ForwardRobots);

bool available() { return true; }

bool forward(const Plan& plan, const double* q, std::size_t blocks, double* capsules) {
  return HWY_DYNAMIC_DISPATCH(Forward)(plan, q, blocks, capsules);
}

void signed_distances(const Plan& plan, const PairIndex* pairs, std::size_t num_pairs,
                      const double* capsules, std::size_t count, double* distance_m) {
  HWY_DYNAMIC_DISPATCH(SignedDistances)(plan, pairs, num_pairs, capsules, count, distance_m);
}

void forward_robots(const RobotGroup& group, const double* q, const double* sn, const double* cs,
                    Capsule* out) {
  HWY_DYNAMIC_DISPATCH(ForwardRobots)(group, q, sn, cs, out);
}

}  // namespace capwatch::kinematics::config_lanes
#endif  // HWY_ONCE
