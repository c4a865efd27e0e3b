// The batch result check, vectorised: result_check_fast.hpp's fast test, operation for operation
// (the segment test in capwatch/core/simd/result_check_lanes-inl.h, which the exact kernel fuses
// into its own loop), one pair per lane, over the buffer's 64-byte records (loaded and transposed
// as the exact kernel loads them: capwatch/core/simd/capsule_records-inl.h). hwy/foreach_target.h
// compiles this file once per target, and the check runs on the target Highway's dispatch chooses
// (the one the exact kernel runs on; CAPWATCH_SIMD forces both, see exact_simd.hpp). It has no
// data-dependent branch but one per vector: whether every lane passed. It allocates nothing.

#ifndef HWY_DISABLED_TARGETS
#define HWY_DISABLED_TARGETS HWY_SSSE3  // as in the exact kernel: SSE4 or the fallback instead
#endif

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "check_batch.cpp"  // this file, found through the private include path
#include <hwy/foreach_target.h>               // must come before highway.h

#include <hwy/highway.h>

#include "capwatch/core/simd/capsule_records-inl.h"
#include "capwatch/core/simd/result_check_lanes-inl.h"

#include "check_batch.hpp"
#include "result_check_fast.hpp"

#include <cstddef>
#include <cstdint>

HWY_BEFORE_NAMESPACE();
namespace capwatch {
namespace check_batch {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;
using simd_records::HWY_NAMESPACE::kFields;
using simd_records::HWY_NAMESPACE::LoadRecords;

// The fast test of the Lanes(d) pairs at `pairs` with answers `distance_m` (and points): the
// lanes that pass, as a mask.
template <class D>
HWY_INLINE hn::Mask<D> PassLanes(D d, const double* HWY_RESTRICT records,
                                 const PairIndex* HWY_RESTRICT pairs,
                                 const double* HWY_RESTRICT distance_m,
                                 const double* HWY_RESTRICT point_a_W,
                                 const double* HWY_RESTRICT point_b_W, hn::Vec<D> half_ct) {
  hn::Vec<D> fa[kFields], fb[kFields];
  LoadRecords(d, records, pairs, &PairIndex::a, fa);
  LoadRecords(d, records, pairs, &PairIndex::b, fb);
  const auto zero = hn::Zero(d);
  hn::Vec<D> axis, h;
  auto ok = simd_check::HWY_NAMESPACE::SegmentPassLanes(d, fa, fb, hn::LoadU(d, distance_m),
                                                        half_ct, axis, h);
  if (point_a_W != nullptr) {
    hn::Vec<D> pax, pay, paz, pbx, pby, pbz;
    hn::LoadInterleaved3(d, point_a_W, pax, pay, paz);
    hn::LoadInterleaved3(d, point_b_W, pbx, pby, pbz);
    const auto ex = hn::Sub(pax, pbx), ey = hn::Sub(pay, pby), ez = hn::Sub(paz, pbz);
    const auto pp = hn::Add(hn::Add(hn::Mul(ex, ex), hn::Mul(ey, ey)), hn::Mul(ez, ez));
    // Finite: x - x is 0 for a finite x and NaN for an infinite or NaN one.
    auto sum = hn::Add(hn::Add(pax, pay), hn::Add(paz, pbx));
    sum = hn::Add(sum, hn::Add(pby, pbz));
    const auto finite = hn::Eq(hn::Sub(sum, sum), zero);
    const auto plim = hn::Sub(axis, h);
    ok = hn::And(ok, finite);
    ok = hn::AndNot(hn::And(hn::Gt(plim, zero), hn::Gt(hn::Mul(plim, plim), pp)), ok);
  }
  return ok;
}

static_assert(sizeof(PairIndex) == 2 * sizeof(std::uint32_t), "a pair is two uint32 indices");

// The largest capsule index of `pairs` (0 for none): the index check of the lean batches,
// one vector Max per Lanes / 2 pairs where a scalar loop would cost a sizeable part of the kernel.
HWY_NOINLINE std::uint32_t MaxPairIndex(const PairIndex* HWY_RESTRICT pairs, std::size_t count) {
  const hn::ScalableTag<std::uint32_t> du;
  const std::size_t lanes = hn::Lanes(du);
  // The pairs as one array of uint32: a, b, a, b, ... (the static_assert above).
  const std::uint32_t* HWY_RESTRICT indices = reinterpret_cast<const std::uint32_t*>(pairs);
  auto max = hn::Zero(du);
  std::size_t i = 0;
  for (; i + lanes <= 2 * count; i += lanes) max = hn::Max(max, hn::LoadU(du, indices + i));
  std::uint32_t result = hn::GetLane(hn::MaxOfLanes(du, max));
  for (std::size_t k = i / 2; k < count; ++k) {
    result = HWY_MAX(result, HWY_MAX(pairs[k].a, pairs[k].b));
  }
  return result;
}

// The answers are not restrict: decide overwrites the ones it refuses.
HWY_NOINLINE void Run(const double* HWY_RESTRICT records, const PairIndex* HWY_RESTRICT pairs,
                      std::size_t count, const double* distance_m, const double* point_a_W,
                      const double* point_b_W, double check_tolerance, Decide decide,
                      void* context) {
  if (!(check_tolerance >= check_detail::kMinFastCheckTolerance)) {
    for (std::size_t i = 0; i < count; ++i) decide(context, i);
    return;
  }
  const hn::ScalableTag<double> d;
  const std::size_t lanes = hn::Lanes(d);
  const auto half_ct = hn::Set(d, 0.5 * check_tolerance);
  constexpr std::size_t kMaxLanes = HWY_MAX_BYTES / sizeof(double);
  const auto decide_failed = [&](hn::Mask<decltype(d)> ok, std::size_t first, std::size_t n) {
    simd_check::HWY_NAMESPACE::ForEachFailedLane(d, ok, first, n,
                                                 [&](std::size_t i) { decide(context, i); });
  };
  std::size_t i = 0;
  for (; i + lanes <= count; i += lanes) {
    const auto ok = PassLanes(d, records, pairs + i, distance_m + i,
                              point_a_W != nullptr ? point_a_W + 3 * i : nullptr,
                              point_b_W != nullptr ? point_b_W + 3 * i : nullptr, half_ct);
    decide_failed(ok, i, lanes);
  }
  if (i == count) return;
  // The last, partial vector: padded with copies of its last pair, as the exact kernel does.
  const std::size_t rest = count - i;
  PairIndex tail_pairs[kMaxLanes];
  HWY_ALIGN double tail_distance[kMaxLanes];
  HWY_ALIGN double tail_a[3 * kMaxLanes];
  HWY_ALIGN double tail_b[3 * kMaxLanes];
  for (std::size_t k = 0; k < lanes; ++k) {
    const std::size_t j = i + (k < rest ? k : rest - 1);
    tail_pairs[k] = pairs[j];
    tail_distance[k] = distance_m[j];
    for (std::size_t c = 0; c < 3 && point_a_W != nullptr; ++c) {
      tail_a[3 * k + c] = point_a_W[3 * j + c];
      tail_b[3 * k + c] = point_b_W[3 * j + c];
    }
  }
  const auto ok = PassLanes(d, records, tail_pairs, tail_distance,
                            point_a_W != nullptr ? tail_a : nullptr,
                            point_b_W != nullptr ? tail_b : nullptr, half_ct);
  decide_failed(ok, i, rest);
}

// NOLINTNEXTLINE(google-readability-namespace-comments)
}  // namespace HWY_NAMESPACE
}  // namespace check_batch
}  // namespace capwatch
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace capwatch::check_batch {

HWY_EXPORT(Run);
HWY_EXPORT(MaxPairIndex);

std::uint32_t max_pair_index(const PairIndex* pairs, std::size_t count) {
  return HWY_DYNAMIC_DISPATCH(MaxPairIndex)(pairs, count);
}

void run(const double* records, const PairIndex* pairs, std::size_t count, const double* distance_m,
         const double* point_a_W, const double* point_b_W, double check_tolerance, Decide decide,
         void* context) {
  HWY_DYNAMIC_DISPATCH(Run)(records, pairs, count, distance_m, point_a_W, point_b_W,
                            check_tolerance, decide, context);
}

}  // namespace capwatch::check_batch
#endif  // HWY_ONCE
