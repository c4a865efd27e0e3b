// CapsuleBuffer::assign's refill without SIMD (CAPWATCH_WITH_SIMD=OFF): no capsule in vectors,
// assign's own loops store them all.
#include "capwatch/core/capsule_buffer.hpp"

namespace capwatch::detail {

std::size_t fill_capsule_vectors(const Capsule*, std::size_t, const CapsuleArrays&, double*,
                                 std::size_t& invalid) {
  invalid = 0;
  return 0;
}

}  // namespace capwatch::detail
