// The exact batch kernel without SIMD (CAPWATCH_WITH_SIMD=OFF): the same arithmetic as the Highway
// kernel, one pair at a time, over the same structure-of-arrays buffer.
#include "capwatch/backends/exact_simd.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"

#include "exact_batch.hpp"
#include "segment_kernel.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <string>

namespace capwatch {
namespace exact_batch {
namespace {

// Only the scalar loop exists: CAPWATCH_SIMD may name it, anything else is an error.
void check_target(std::string_view name, const char* field) {
  std::string wanted(name);
  for (char& c : wanted) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (wanted.empty() || wanted == "scalar") return;
  throw InputError(field, quoted_excerpt(name) +
                              " is not a SIMD target of this build (built with "
                              "CAPWATCH_WITH_SIMD=OFF: only scalar)");
}

void check_environment() {
  static const bool checked = [] {
    const char* env = std::getenv("CAPWATCH_SIMD");
    if (env != nullptr) check_target(env, "CAPWATCH_SIMD");
    return true;
  }();
  (void)checked;
}

}  // namespace

void run(const Arrays& arr, const PairIndex* pairs, std::size_t count, const Outputs& out) {
  check_environment();
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint32_t a = pairs[i].a, b = pairs[i].b;
    const double rx = arr.p0_W[0][b] - arr.p0_W[0][a];
    const double ry = arr.p0_W[1][b] - arr.p0_W[1][a];
    const double rz = arr.p0_W[2][b] - arr.p0_W[2][a];
    const exact_detail::ClosestParameters c = exact_detail::closest_parameters(
        rx, ry, rz, arr.d_W[0][a], arr.d_W[1][a], arr.d_W[2][a], arr.inv_length_sq_per_m2[a],
        arr.d_W[0][b], arr.d_W[1][b], arr.d_W[2][b], arr.inv_length_sq_per_m2[b]);
    const double axis_m = std::sqrt(c.distance_sq_m2);
    out.distance_m[i] = axis_m - arr.radius_m[a] - arr.radius_m[b];
    if (out.point_a_W == nullptr) continue;
    if (out.axis_distance_m != nullptr) out.axis_distance_m[i] = axis_m;
    for (int k = 0; k < 3; ++k) {
      out.point_a_W[3 * i + k] = c.s >= 1.0 ? arr.p1_W[k][a] : arr.p0_W[k][a] + c.s * arr.d_W[k][a];
      out.point_b_W[3 * i + k] = c.t >= 1.0 ? arr.p1_W[k][b] : arr.p0_W[k][b] + c.t * arr.d_W[k][b];
    }
  }
}

bool run_fused(const Arrays&, const PairIndex*, std::size_t, double*,
               const FusedCheck&) {
  return false;  // the fast test exists on SIMD lanes only: the check pass runs it
}

}  // namespace exact_batch

std::string exact_simd_target() {
  exact_batch::check_environment();
  return "none";
}

std::vector<std::string> exact_simd_targets() { return {}; }

void exact_simd_force(std::string_view target) {
  exact_batch::check_target(target, "exact_simd_force");
}

}  // namespace capwatch
