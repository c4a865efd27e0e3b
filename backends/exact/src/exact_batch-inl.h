// The SIMD kernel of the exact method, one pair per lane; compiled once per Highway target by
// exact_batch.cpp (hwy/foreach_target.h re-includes this file with a different HWY_TARGET each
// time, hence the toggling include guard instead of #pragma once).
//
// The arithmetic is segment_kernel.hpp's, operation for operation (capwatch/core/simd/
// segment_lanes-inl.h, which the configuration batch shares; see exact.cpp for why it is exact).
// It has no data-dependent branch at all. Per pair it reads the
// 64-byte record of each capsule (CapsuleBuffer::records: 8 doubles, one aligned load per lane
// width) and transposes the records of one vector of pairs in registers
// (capwatch/core/simd/capsule_records-inl.h), which is four times cheaper than gathering the same
// doubles from the arrays (see capsule_buffer.hpp). With the
// points it also gathers the p1 arrays, for endpoints that are bit-exact. It allocates nothing.

#if defined(CAPWATCH_BACKENDS_EXACT_BATCH_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef CAPWATCH_BACKENDS_EXACT_BATCH_INL_H_
#undef CAPWATCH_BACKENDS_EXACT_BATCH_INL_H_
#else
#define CAPWATCH_BACKENDS_EXACT_BATCH_INL_H_
#endif

#include "exact_batch.hpp"

#include "capwatch/core/simd/capsule_records-inl.h"
#include "capwatch/core/simd/result_check_lanes-inl.h"
#include "capwatch/core/simd/segment_lanes-inl.h"

#include <hwy/highway.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

HWY_BEFORE_NAMESPACE();
namespace capwatch {
namespace exact_batch {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

static_assert(sizeof(PairIndex) == sizeof(std::uint64_t) && alignof(PairIndex) == 4,
              "pairs are loaded as one 64-bit lane each: a in the low half, b in the high half");

using simd_records::HWY_NAMESPACE::kFields;
using simd_records::HWY_NAMESPACE::LoadRecords;
using simd_segment::HWY_NAMESPACE::AxisDistance;
using simd_segment::HWY_NAMESPACE::ClosestLanes;

// Pairs [i, i + Lanes(d)) of `pairs`: distances (and points) written to `out` at those entries.
// With kFused (distances only), the lanes that pass the result check's fast test, of the distances
// just stored, are returned as a mask (simd_check::SegmentPassLanes, on the records in registers);
// all lanes otherwise.
template <bool kWithPoints, bool kFused = false, class D>
HWY_INLINE hn::Mask<D> PairLanes(D d, const Arrays& arr, const PairIndex* HWY_RESTRICT pairs,
                                 std::size_t i, const Outputs& out, hn::Vec<D> half_ct) {
  static_assert(!(kWithPoints && kFused), "the fused check is for distances only");
  using RF = CapsuleBuffer::RecordField;
  hn::Vec<D> fa[kFields], fb[kFields];
  LoadRecords(d, arr.records, pairs + i, &PairIndex::a, fa);
  LoadRecords(d, arr.records, pairs + i, &PairIndex::b, fb);
  const auto a0x = fa[RF::kRecordP0x], a0y = fa[RF::kRecordP0y], a0z = fa[RF::kRecordP0z];
  const auto b0x = fb[RF::kRecordP0x], b0y = fb[RF::kRecordP0y], b0z = fb[RF::kRecordP0z];
  const auto dax = fa[RF::kRecordDx], day = fa[RF::kRecordDy], daz = fa[RF::kRecordDz];
  const auto dbx = fb[RF::kRecordDx], dby = fb[RF::kRecordDy], dbz = fb[RF::kRecordDz];
  const auto inv_aa = fa[RF::kRecordInvLengthSq];
  const auto inv_bb = fb[RF::kRecordInvLengthSq];

  // r = b0 - a0: the problem in the frame at a0.
  const auto rx = hn::Sub(b0x, a0x);
  const auto ry = hn::Sub(b0y, a0y);
  const auto rz = hn::Sub(b0z, a0z);
  const auto c = ClosestLanes(d, rx, ry, rz, dax, day, daz, inv_aa, dbx, dby, dbz, inv_bb);
  const auto s = c.s, t = c.t;
  const auto axis_m = AxisDistance(c);
  const auto dist = hn::Sub(hn::Sub(axis_m, fa[RF::kRecordRadius]), fb[RF::kRecordRadius]);
  hn::StoreU(dist, d, out.distance_m + i);
  if constexpr (kFused) {
    hn::Vec<D> check_axis, h;
    return simd_check::HWY_NAMESPACE::SegmentPassLanes(d, fa, fb, dist, half_ct, check_axis, h);
  }

  if constexpr (kWithPoints) {
    if (out.axis_distance_m != nullptr) hn::StoreU(axis_m, d, out.axis_distance_m + i);
    // World-frame points; an endpoint at parameter 1 is the stored p1 bit-exactly (at 0,
    // p0 + 0 * d is p0 already).
    const hn::RebindToUnsigned<D> du;
    const hn::RebindToSigned<D> di;
    // PairIndex {uint32 a, uint32 b} read as one little-endian uint64: a | b << 32.
    const auto packed = hn::LoadU(du, reinterpret_cast<const std::uint64_t*>(pairs + i));
    const auto ia = hn::BitCast(di, hn::And(packed, hn::Set(du, 0xFFFFFFFFull)));
    const auto ib = hn::BitCast(di, hn::ShiftRight<32>(packed));
    const auto one = hn::Set(d, 1.0);
    const auto s_is_1 = s == one;
    const auto t_is_1 = t == one;
    const auto pax =
        hn::IfThenElse(s_is_1, hn::GatherIndex(d, arr.p1_W[0], ia), hn::MulAdd(s, dax, a0x));
    const auto pay =
        hn::IfThenElse(s_is_1, hn::GatherIndex(d, arr.p1_W[1], ia), hn::MulAdd(s, day, a0y));
    const auto paz =
        hn::IfThenElse(s_is_1, hn::GatherIndex(d, arr.p1_W[2], ia), hn::MulAdd(s, daz, a0z));
    const auto pbx =
        hn::IfThenElse(t_is_1, hn::GatherIndex(d, arr.p1_W[0], ib), hn::MulAdd(t, dbx, b0x));
    const auto pby =
        hn::IfThenElse(t_is_1, hn::GatherIndex(d, arr.p1_W[1], ib), hn::MulAdd(t, dby, b0y));
    const auto pbz =
        hn::IfThenElse(t_is_1, hn::GatherIndex(d, arr.p1_W[2], ib), hn::MulAdd(t, dbz, b0z));
    hn::StoreInterleaved3(pax, pay, paz, d, out.point_a_W + 3 * i);
    hn::StoreInterleaved3(pbx, pby, pbz, d, out.point_b_W + 3 * i);
  }
  return hn::FirstN(d, hn::Lanes(d));
}

// Pairs [0, count) of `pairs`: every full vector, then the last, partial one. With kFused
// (distances only, run_fused in exact_batch.hpp), each vector's lanes that fail the fast test go to
// check->decide once their distances are stored; out.distance_m is not restrict: decide writes to
// it too.
template <bool kWithPoints, bool kFused = false>
HWY_INLINE void RunPairs(const Arrays& arr, const PairIndex* HWY_RESTRICT pairs, std::size_t count,
                         const Outputs& out, const FusedCheck* check = nullptr) {
  const hn::ScalableTag<double> d;
  const std::size_t lanes = hn::Lanes(d);
  const auto half_ct = hn::Set(d, kFused ? 0.5 * check->check_tolerance : 0.0);
  const auto decide_failed = [&](hn::Mask<decltype(d)> ok, std::size_t first, std::size_t n) {
    if constexpr (kFused) {
      simd_check::HWY_NAMESPACE::ForEachFailedLane(
          d, ok, first, n, [&](std::size_t k) { check->decide(check->context, k); });
    }
  };
  std::size_t i = 0;
  for (; i + lanes <= count; i += lanes) {
    decide_failed(PairLanes<kWithPoints, kFused>(d, arr, pairs, i, out, half_ct), i, lanes);
  }
  if (i == count) return;

  // The last, partial vector: run a full one on a copy padded with the last pair, into local
  // outputs, and copy back the lanes that exist (decided after the copy). Fixed-size stack arrays:
  // no allocation.
  constexpr std::size_t kMaxLanes = HWY_MAX_BYTES / sizeof(double);
  const std::size_t rest = count - i;
  PairIndex tail_pairs[kMaxLanes];
  HWY_ALIGN double tail_distance[kMaxLanes];
  HWY_ALIGN double tail_axis[kMaxLanes];
  HWY_ALIGN double tail_a[3 * kMaxLanes];
  HWY_ALIGN double tail_b[3 * kMaxLanes];
  for (std::size_t k = 0; k < lanes; ++k) tail_pairs[k] = pairs[i + (k < rest ? k : rest - 1)];
  const Outputs tail{tail_distance, out.axis_distance_m != nullptr ? tail_axis : nullptr, tail_a,
                     tail_b};
  const auto ok = PairLanes<kWithPoints, kFused>(d, arr, tail_pairs, 0, tail, half_ct);
  // A masked store: memcpy of a length known only at run time is a library call per batch.
  hn::BlendedStore(hn::Load(d, tail_distance), hn::FirstN(d, rest), d, out.distance_m + i);
  if constexpr (kWithPoints) {
    if (out.axis_distance_m != nullptr) {
      std::memcpy(out.axis_distance_m + i, tail_axis, rest * sizeof(double));
    }
    std::memcpy(out.point_a_W + 3 * i, tail_a, 3 * rest * sizeof(double));
    std::memcpy(out.point_b_W + 3 * i, tail_b, 3 * rest * sizeof(double));
  }
  decide_failed(ok, i, rest);
}

HWY_NOINLINE void RunFused(const Arrays& arr, const PairIndex* HWY_RESTRICT pairs,
                           std::size_t count, double* distance_m, const FusedCheck& check) {
  RunPairs<false, true>(arr, pairs, count, Outputs{distance_m, nullptr, nullptr, nullptr}, &check);
}

// The per-target entry points that exact_batch.cpp exports for dynamic dispatch.
HWY_NOINLINE void Run(const Arrays& arr, const PairIndex* HWY_RESTRICT pairs, std::size_t count,
                      const Outputs& out) {
  if (out.point_a_W != nullptr) {
    RunPairs<true>(arr, pairs, count, out);
  } else {
    RunPairs<false>(arr, pairs, count, out);
  }
}

HWY_NOINLINE const char* ActiveTargetName() { return hwy::TargetName(HWY_TARGET); }

// NOLINTNEXTLINE(google-readability-namespace-comments)
}  // namespace HWY_NAMESPACE
}  // namespace exact_batch
}  // namespace capwatch
HWY_AFTER_NAMESPACE();

#endif  // include guard toggle
