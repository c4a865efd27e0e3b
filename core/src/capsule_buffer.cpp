// CapsuleBuffer's per-capsule quantities, compiled per CPU level. With -ffp-contract=off (no fused
// a*b + c), -fno-math-errno and -fno-trapping-math (core/CMakeLists.txt) every level vectorises the
// loop and rounds every operation as written.
#include "capwatch/core/capsule_buffer.hpp"

#include "capwatch/core/cpu_clones.hpp"

namespace capwatch::detail {

CAPWATCH_CPU_CLONES
void derive_quantities(std::size_t begin, std::size_t end, const double* __restrict p0x,
                       const double* __restrict p0y, const double* __restrict p0z,
                       const double* __restrict p1x, const double* __restrict p1y,
                       const double* __restrict p1z, double* __restrict dx,
                       double* __restrict dy, double* __restrict dz,
                       double* __restrict length_sq, double* __restrict inv_length_sq) {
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
  }
}

}  // namespace capwatch::detail
