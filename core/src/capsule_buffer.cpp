// CapsuleBuffer's per-capsule quantities and validity, compiled per CPU level. With
// -ffp-contract=off (no fused a*b + c), -fno-math-errno and -fno-trapping-math (core/CMakeLists.txt)
// every level vectorises the loop and rounds every operation as written.
#include "capwatch/core/capsule_buffer.hpp"

#include "capwatch/core/cpu_clones.hpp"

namespace capwatch::detail {

CAPWATCH_CPU_CLONES
std::size_t derive_quantities(std::size_t begin, std::size_t end, const double* __restrict p0x,
                              const double* __restrict p0y, const double* __restrict p0z,
                              const double* __restrict p1x, const double* __restrict p1y,
                              const double* __restrict p1z, const double* __restrict radius,
                              double* __restrict dx, double* __restrict dy,
                              double* __restrict dz, double* __restrict length_sq,
                              double* __restrict inv_length_sq) {
  std::size_t invalid = 0;
  for (std::size_t i = begin; i < end; ++i) {
    const double x = p1x[i] - p0x[i];
    const double y = p1y[i] - p0y[i];
    const double z = p1z[i] - p0z[i];
    const double dd = x * x + y * y + z * z;
    dx[i] = x;
    dy[i] = y;
    dz[i] = z;
    length_sq[i] = dd;
    inv_length_sq[i] = CapsuleBuffer::inverse_length_sq(dd);
    const bool valid =
        is_valid_capsule(p0x[i], p0y[i], p0z[i], p1x[i], p1y[i], p1z[i], radius[i]);
    invalid += valid ? 0 : 1;
  }
  return invalid;
}

}  // namespace capwatch::detail
