// The batch result check without SIMD (CAPWATCH_WITH_SIMD=OFF): the fast test pair by pair.
#include "check_batch.hpp"

#include "capwatch/core/capsule_buffer.hpp"
#include "result_check_fast.hpp"

#include <algorithm>

namespace capwatch::check_batch {

std::uint32_t max_pair_index(const PairIndex* pairs, std::size_t count) {
  std::uint32_t result = 0;
  for (std::size_t k = 0; k < count; ++k) result = std::max({result, pairs[k].a, pairs[k].b});
  return result;
}

void run(const double* records, const PairIndex* pairs, std::size_t count, const double* distance_m,
         const double* point_a_W, const double* point_b_W, double check_tolerance, Decide decide,
         void* context) {
  using RF = CapsuleBuffer::RecordField;
  constexpr std::size_t kN = CapsuleBuffer::kRecordDoubles;
  const bool fast = check_tolerance >= check_detail::kMinFastCheckTolerance;
  for (std::size_t i = 0; i < count; ++i) {
    const double* ra = records + kN * pairs[i].a;
    const double* rb = records + kN * pairs[i].b;
    const double d = distance_m[i];
    const double axis = d + ra[RF::kRecordRadius] + rb[RF::kRecordRadius];
    const double h =
        check_detail::half_tolerance_m(check_tolerance, ra[RF::kRecordRadius], rb[RF::kRecordRadius]);
    bool ok = fast && check_detail::passes_segment_test(
                          ra + RF::kRecordP0x, ra + RF::kRecordDx, ra[RF::kRecordRadius],
                          rb + RF::kRecordP0x, rb + RF::kRecordDx, rb[RF::kRecordRadius], d, axis, h);
    if (ok && point_a_W != nullptr) {
      ok = check_detail::passes_points_test(point_a_W + 3 * i, point_b_W + 3 * i, axis, h);
    }
    if (!ok) decide(context, i);
  }
}

}  // namespace capwatch::check_batch
