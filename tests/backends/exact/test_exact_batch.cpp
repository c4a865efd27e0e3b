// The exact backend's batch kernel on every SIMD target compiled in and supported by this CPU
// (forced one after the other with exact_simd_force), against the scalar exact method and the
// quad-precision reference:
//  - 10^6 seeded random pairs and 10^5 of each adversarial set: |batch - scalar| <= 1e-12 m, and
//    bit-identical on the targets without FMA (the same arithmetic, see segment_kernel.hpp);
//  - a subset of every set against `reference`: within 1e-12 m and not below it by more than that
//    (the answer is a real pair of points, an upper bound up to rounding: a few ulp of the pair's
//    size);
//  - witness points on their segments, |point_a - point_b| equal to the axis distance;
//  - the clamp-and-reproject selection (exact.cpp) is the constrained minimum: never above the
//    full candidate set (four edge projections and the polished interior point) in long double,
//    and right on hand-made configurations of each of its cases;
//  - the lean API's defaults on the other backends, argument checks, partial vectors, and the
//    CAPWATCH_SIMD variable.
// No timing in here: speed is measured by capwatch_bench_distance.
#include "capwatch/testing/capsules.hpp"
#include "capwatch/backends/all.hpp"
#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/exact_simd.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/pair_sets.hpp"
#include "capwatch/core/rng.hpp"

#include "exact_batch.hpp"        // backends/exact/src: the kernel behind ExactBackend's batches
#include "result_check_fast.hpp"  // core/src: the fast test the fused check must decide alike

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <numeric>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace capwatch {
namespace {

constexpr double kTolerance_m = 1e-12;

// Every target this build and CPU offer ("scalar" in a build without SIMD), best first.
std::vector<std::string> targets() {
  std::vector<std::string> t = exact_simd_targets();
  if (t.empty()) t.push_back("scalar");
  return t;
}

// Targets whose MulAdd is a fused multiply-add: they round differently from the scalar path.
bool fuses(const std::string& target) { return target.rfind("AVX", 0) == 0; }

using testing::seg;

// Runs f with the kernel forced onto each target in turn, then restores the best one.
void for_each_target(const std::function<void(const std::string&)>& f) {
  for (const std::string& t : targets()) {
    exact_simd_force(t);
    SCOPED_TRACE("SIMD target " + t);
    EXPECT_EQ(exact_simd_target(), exact_simd_targets().empty() ? std::string("none") : t);
    f(t);
  }
  exact_simd_force("");
}

// One buffer holding the set's capsules at shuffled positions, so that the kernel sees arbitrary
// indices; pairs[i] is set[i].
struct Batch {
  CapsuleBuffer buffer;
  std::vector<PairIndex> pairs;
};

Batch make_batch(const std::vector<CapsulePair>& set, std::uint64_t seed) {
  std::vector<std::uint32_t> slot(2 * set.size());
  std::iota(slot.begin(), slot.end(), 0u);
  Rng rng(seed);
  for (std::size_t i = slot.size(); i > 1; --i) std::swap(slot[i - 1], slot[rng.below(i)]);
  std::vector<Capsule> capsules(slot.size());
  Batch b;
  for (std::size_t i = 0; i < set.size(); ++i) {
    capsules[slot[2 * i]] = set[i].a;
    capsules[slot[2 * i + 1]] = set[i].b;
    b.pairs.push_back({slot[2 * i], slot[2 * i + 1]});
  }
  b.buffer.assign(capsules);
  return b;
}

std::vector<double> batch_distances(const Batch& b) {
  ExactBackend exact;
  std::vector<double> out(b.pairs.size());
  exact.signed_distance_batch(b.buffer, b.pairs, out);
  return out;
}

// The size of a configuration: differences of its coordinates are exact to about eps times this.
double scale_m(const CapsulePair& p) {
  return std::max({(p.a.p1_W - p.a.p0_W).norm(), (p.b.p1_W - p.b.p0_W).norm(),
                   (p.b.p0_W - p.a.p0_W).norm(), 1e-300});
}

struct Agreement {
  double worst_abs_m = 0.0;       ///< max |batch - scalar|
  double worst_rel_scale = 0.0;   ///< max |batch - scalar| / scale_m
  std::size_t not_identical = 0;  ///< pairs whose two distances differ in any bit
};

Agreement compare(const std::vector<CapsulePair>& set, const std::vector<double>& batch,
                  const std::vector<double>& scalar) {
  Agreement a;
  for (std::size_t i = 0; i < set.size(); ++i) {
    const double diff = std::abs(batch[i] - scalar[i]);
    a.worst_abs_m = std::max(a.worst_abs_m, diff);
    a.worst_rel_scale = std::max(a.worst_rel_scale, diff / scale_m(set[i]));
    if (batch[i] != scalar[i]) ++a.not_identical;
  }
  return a;
}

std::vector<double> scalar_distances(const std::vector<CapsulePair>& set) {
  ExactBackend exact;
  std::vector<double> out;
  out.reserve(set.size());
  for (const auto& p : set) out.push_back(exact.distance(p.a, p.b).distance_m);
  return out;
}

void expect_agreement(const std::string& target, const std::string& what, const Agreement& a,
                      std::size_t n) {
  std::printf(
      "%-7s %-14s n=%-8zu worst |batch - scalar| = %.3g m, / scale = %.3g, %zu not "
      "bit-identical\n",
      target.c_str(), what.c_str(), n, a.worst_abs_m, a.worst_rel_scale, a.not_identical);
  EXPECT_LE(a.worst_abs_m, kTolerance_m) << what;
  // The same selection and arithmetic: a few roundings of the configuration's size apart.
  EXPECT_LE(a.worst_rel_scale, 1e-15) << what;
  if (!fuses(target)) {
    EXPECT_EQ(a.not_identical, 0u) << what << ": same operations, same roundings";
  }
}

// Pairs per chunk of the million-pair comparison: 10^5, or 10^4 in a sanitizer or coverage build
// (CAPWATCH_INSTRUMENTED_BUILD, tests/CMakeLists.txt), where the same code runs ten times slower.
#ifdef CAPWATCH_INSTRUMENTED_BUILD
constexpr std::size_t kChunkPairs = 10000;
#else
constexpr std::size_t kChunkPairs = 100000;
#endif

TEST(ExactBatch, MatchesScalarExactOnAMillionRandomPairs) {
  // Ten seeded chunks of 10^5 pairs: 10^6 pairs without holding them all at once.
  std::vector<std::vector<CapsulePair>> sets;
  std::vector<std::vector<double>> scalar;
  for (std::uint64_t chunk = 0; chunk < 10; ++chunk) {
    sets.push_back(random_pairs(kChunkPairs, 1000 + chunk));
    scalar.push_back(scalar_distances(sets.back()));
  }
  for_each_target([&](const std::string& target) {
    Agreement all;
    for (std::size_t c = 0; c < sets.size(); ++c) {
      const Agreement a = compare(sets[c], batch_distances(make_batch(sets[c], c)), scalar[c]);
      all.worst_abs_m = std::max(all.worst_abs_m, a.worst_abs_m);
      all.worst_rel_scale = std::max(all.worst_rel_scale, a.worst_rel_scale);
      all.not_identical += a.not_identical;
    }
    expect_agreement(target, "random", all, 10 * kChunkPairs);
  });
}

class ExactBatchSets : public ::testing::TestWithParam<std::string> {};

TEST_P(ExactBatchSets, MatchesScalarExact) {
  const auto set = pair_set(GetParam(), 100000, 7);
  const auto scalar = scalar_distances(set);
  const Batch batch = make_batch(set, 8);
  for_each_target([&](const std::string& target) {
    expect_agreement(target, GetParam(), compare(set, batch_distances(batch), scalar), set.size());
  });
}

TEST_P(ExactBatchSets, MatchesReferenceAndIsAnUpperBound) {
  const auto set = pair_set(GetParam(), 20000, 9);
  ReferenceBackend reference;
  std::vector<double> truth;
  for (const auto& p : set) truth.push_back(reference.distance(p.a, p.b).distance_m);
  const Batch batch = make_batch(set, 10);
  for_each_target([&](const std::string& target) {
    const std::vector<double> d = batch_distances(batch);
    double worst = 0.0, lowest = 0.0;  // lowest: most negative batch - reference
    for (std::size_t i = 0; i < set.size(); ++i) {
      worst = std::max(worst, std::abs(d[i] - truth[i]));
      lowest = std::min(lowest, d[i] - truth[i]);
    }
    std::printf("%-7s %-14s worst |batch - reference| = %.3g m, batch - reference >= %.3g m\n",
                target.c_str(), GetParam().c_str(), worst, lowest);
    EXPECT_LE(worst, kTolerance_m);
    EXPECT_GE(lowest, -kTolerance_m) << "the batch distance is a real pair of points (up to rounding)";
  });
}

// Distance of x from the segment c, in long double (x87: 64-bit significand).
long double distance_to_segment(const Eigen::Vector3d& x, const Capsule& c) {
  long double d[3], w[3], dd = 0, wd = 0;
  for (int k = 0; k < 3; ++k) {
    d[k] = static_cast<long double>(c.p1_W[k]) - c.p0_W[k];
    w[k] = static_cast<long double>(x[k]) - c.p0_W[k];
    dd += d[k] * d[k];
    wd += w[k] * d[k];
  }
  const long double t = dd == 0 ? 0 : std::clamp(wd / dd, 0.0L, 1.0L);
  long double e2 = 0;
  for (int k = 0; k < 3; ++k) e2 += (w[k] - t * d[k]) * (w[k] - t * d[k]);
  return std::sqrt(e2);
}

TEST_P(ExactBatchSets, WitnessPointsLieOnTheSegmentsAndSpanTheAxisDistance) {
  const auto set = pair_set(GetParam(), 20000, 11);
  ExactBackend exact;
  const Batch batch = make_batch(set, 12);
  for_each_target([&](const std::string& target) {
    std::vector<double> d(set.size());
    std::vector<Eigen::Vector3d> pa(set.size()), pb(set.size());
    exact.closest_points_batch(batch.buffer, batch.pairs, d, pa, pb);
    const std::vector<double> lean = batch_distances(batch);
    double off_segment = 0.0, span = 0.0;
    std::size_t not_identical = 0;
    for (std::size_t i = 0; i < set.size(); ++i) {
      const CapsulePair& p = set[i];
      off_segment = std::max({off_segment, static_cast<double>(distance_to_segment(pa[i], p.a)),
                              static_cast<double>(distance_to_segment(pb[i], p.b))});
      const double axis = d[i] + p.a.radius_m + p.b.radius_m;
      span = std::max(span, std::abs((pa[i] - pb[i]).norm() - axis));
      EXPECT_EQ(d[i], lean[i]) << "both entry points compute the same distance";
      const DistanceResult s = exact.distance(p.a, p.b);
      if (pa[i] != s.point_a_W || pb[i] != s.point_b_W) ++not_identical;
    }
    std::printf(
        "%-7s %-14s points: off segment <= %.3g m, ||pa - pb| - axis| <= %.3g m, %zu "
        "not bit-identical to scalar\n",
        target.c_str(), GetParam().c_str(), off_segment, span, not_identical);
    EXPECT_LE(off_segment, kTolerance_m);
    EXPECT_LE(span, kTolerance_m);
    // Without FMA the same operations give the same points, endpoints included. With FMA the
    // points can differ where the closest pair is not unique or nearly so (parallel segments: a
    // whole family of pairs is at the same distance); the distances agree (MatchesScalarExact).
    if (!fuses(target)) {
      EXPECT_EQ(not_identical, 0u);
    }
  });
}

TEST(ExactBatch, EndpointsAreReportedBitExactly) {
  // Far from the origin, where p0 + (p1 - p0) is not p1: the answer is the pair (a1, b0).
  const std::vector<Capsule> capsules = {seg({1000.1, 2000.2, -3000.3}, {1001.7, 2000.9, -3000.0}),
                                         seg({1003.0, 2003.0, -2999.0}, {1004.0, 2005.0, -2998.0})};
  const CapsuleBuffer buffer(capsules);
  const std::vector<PairIndex> pairs(13, PairIndex{0, 1});  // full vectors and a tail
  ExactBackend exact;
  for_each_target([&](const std::string&) {
    std::vector<double> d(pairs.size());
    std::vector<Eigen::Vector3d> pa(pairs.size()), pb(pairs.size());
    exact.closest_points_batch(buffer, pairs, d, pa, pb);
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      EXPECT_EQ(pa[i], capsules[0].p1_W);
      EXPECT_EQ(pb[i], capsules[1].p0_W);
    }
  });
}

// The full candidate set in long double: the four endpoint-to-segment distances and the interior
// stationary point when it lies in the square, polished by two projections. The old selection of
// `exact`, as an independent check that clamp and reproject loses nothing.
long double full_candidate_distance(const Capsule& a, const Capsule& b) {
  using L = long double;
  L da[3], db[3], r[3];
  for (int k = 0; k < 3; ++k) {
    da[k] = L(a.p1_W[k]) - a.p0_W[k];
    db[k] = L(b.p1_W[k]) - b.p0_W[k];
    r[k] = L(b.p0_W[k]) - a.p0_W[k];
  }
  auto dot = [](const L* x, const L* y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; };
  const L aa = dot(da, da), bb = dot(db, db), ab = dot(da, db), ra = dot(r, da), rb = dot(r, db);
  auto clamp01 = [](L x) { return std::clamp(x, L(0), L(1)); };
  auto T = [&](L s) { return bb == 0 ? L(0) : clamp01((s * ab - rb) / bb); };
  auto S = [&](L t) { return aa == 0 ? L(0) : clamp01((t * ab + ra) / aa); };
  auto q = [&](L s, L t) {
    L e2 = 0;
    for (int k = 0; k < 3; ++k)
      e2 += (s * da[k] - t * db[k] - r[k]) * (s * da[k] - t * db[k] - r[k]);
    return e2;
  };
  L best = std::min({q(0, T(0)), q(1, T(1)), q(S(0), 0), q(S(1), 1)});
  const L den = aa * bb - ab * ab;
  if (den > 0) {
    const L s = (bb * ra - ab * rb) / den;
    const L t = (ab * ra - aa * rb) / den;
    if (s >= 0 && s <= 1 && t >= 0 && t <= 1) {
      const L tp = T(s), sp = S(tp);
      best = std::min({best, q(s, t), q(s, tp), q(sp, T(sp))});
    }
  }
  return std::sqrt(best);
}

TEST_P(ExactBatchSets, ClampAndReprojectIsNeverAboveTheFullCandidateSet) {
  const auto set = pair_set(GetParam(), 20000, 13);
  const Batch batch = make_batch(set, 14);
  std::vector<long double> full;
  for (const auto& p : set) full.push_back(full_candidate_distance(p.a, p.b));
  for_each_target([&](const std::string& target) {
    const std::vector<double> d = batch_distances(batch);
    double above = 0.0;  // max of batch axis distance - full candidate distance
    for (std::size_t i = 0; i < set.size(); ++i) {
      const double axis = d[i] + set[i].a.radius_m + set[i].b.radius_m;
      above = std::max(above, static_cast<double>(axis - full[i]));
    }
    std::printf("%-7s %-14s batch - full candidate set <= %.3g m\n", target.c_str(),
                GetParam().c_str(), above);
    EXPECT_LE(above, kTolerance_m);
  });
}

INSTANTIATE_TEST_SUITE_P(Sets, ExactBatchSets,
                         ::testing::Values("random", "near_parallel", "crossing", "touching",
                                           "zero_length", "far", "overlapping"));

// Hand-made pairs for each case of the proof in exact.cpp, with their distances.
TEST(ExactBatch, EachCaseOfTheSelection) {
  struct Case {
    const char* what;
    Capsule a, b;
    double axis_m;
  };
  const std::vector<Case> cases = {
      // (a) interior: skew segments crossing at a distance of 2 along z.
      {"interior", seg({-1, 0, 0}, {1, 0, 0}), seg({0, -1, 2}, {0, 1, 2}), 2.0},
      // (a) with s_line < 0 clamped to 0, T(0) inside: a0 against the middle of b.
      {"s clamped, t free", seg({1, 0, 0}, {3, 0, 0}), seg({0, -1, 1}, {0, 1, 1}), std::sqrt(2.0)},
      // (b) T(s1) > 1: the line-line point is beyond b1, the answer is b1 against a.
      {"t clamped to 1", seg({-1, 0, 0}, {1, 0, 0}), seg({0, -3, 1}, {0, -1, 1}), std::sqrt(2.0)},
      // (c) T(s1) < 0: beyond b0.
      {"t clamped to 0", seg({-1, 0, 0}, {1, 0, 0}), seg({0, 1, 1}, {0, 3, 1}), std::sqrt(2.0)},
      // Both clamped: corner a1 - b0.
      {"corner", seg({-2, 0, 0}, {-1, 0, 0}), seg({0, 1, 0}, {0, 2, 0}), std::sqrt(2.0)},
      // Parallel overlapping (any s is a line-line point), anti-parallel, collinear with a gap.
      {"parallel", seg({0, 0, 0}, {2, 0, 0}), seg({1, 1, 0}, {3, 1, 0}), 1.0},
      {"anti-parallel", seg({0, 0, 0}, {2, 0, 0}), seg({3, 1, 0}, {1, 1, 0}), 1.0},
      {"collinear gap", seg({0, 0, 0}, {1, 0, 0}), seg({1.5, 0, 0}, {3, 0, 0}), 0.5},
      {"parallel disjoint", seg({0, 0, 0}, {1, 0, 0}), seg({2, 1, 0}, {3, 1, 0}), std::sqrt(2.0)},
      // Zero-length segments: a point against a segment (foot beyond an end), two points.
      {"point-segment", seg({3, 4, 0}, {3, 4, 0}), seg({0, 0, 0}, {0, 1, 0}), std::hypot(3.0, 3.0)},
      {"segment-point", seg({0, 0, 0}, {0, 1, 0}), seg({3, 4, 0}, {3, 4, 0}), std::hypot(3.0, 3.0)},
      {"point-point", seg({1, 2, 3}, {1, 2, 3}), seg({4, 6, 3}, {4, 6, 3}), 5.0},
  };
  std::vector<Capsule> capsules;
  std::vector<PairIndex> pairs;
  for (const Case& c : cases) {
    pairs.push_back({static_cast<std::uint32_t>(capsules.size()),
                     static_cast<std::uint32_t>(capsules.size() + 1)});
    capsules.push_back(c.a);
    capsules.push_back(c.b);
  }
  const CapsuleBuffer buffer(capsules);
  ExactBackend exact;
  for_each_target([&](const std::string&) {
    std::vector<double> d(pairs.size());
    exact.signed_distance_batch(buffer, pairs, d);
    for (std::size_t i = 0; i < cases.size(); ++i) {
      EXPECT_NEAR(d[i], cases[i].axis_m, 4e-16 * cases[i].axis_m) << cases[i].what;
      EXPECT_NEAR(exact.distance(cases[i].a, cases[i].b).axis_distance_m, cases[i].axis_m,
                  4e-16 * cases[i].axis_m)
          << cases[i].what;
    }
  });
}

TEST(CapsuleBufferRefill, TheVectorRefillStoresTheBitsOfSetOnEveryTarget) {
  // Proves that CapsuleBuffer::assign, which on a SIMD target refills a vector of capsules at a
  // time in registers (core/src/capsule_fill.cpp), stores exactly what set() of each capsule
  // (the scalar store, derive_quantities and record) does: every array entry, the padding
  // included, and every record, bit for bit, and the same validity count. Seeded: buffers of 0 to
  // 21 capsules (every tail length of every target), filled after a larger buffer (so that a
  // shrink's padding must be zeros again), with points, directions whose 1/|d|^2 overflows,
  // non-finite and out-of-domain values among them. This test lives here because forcing a
  // target is exact_simd_force's; the kernel is core's.
  Rng rng(57);
  auto random_capsule = [&] {
    Capsule c;
    for (int k = 0; k < 3; ++k) {
      c.p0_W[k] = rng.uniform(-3.0, 3.0);
      c.p1_W[k] = c.p0_W[k] + rng.uniform(-1.0, 1.0);
    }
    c.radius_m = rng.uniform(0.0, 0.2);
    const double kind = rng.uniform(0.0, 1.0);
    if (kind < 0.1) {
      c.p1_W = c.p0_W;  // a point: 1/|d|^2 = 0
    } else if (kind < 0.2) {
      c.p0_W.x() = 0.0;  // |d|^2 > 0 and 1/|d|^2 overflows: stored as 0
      c.p1_W = c.p0_W + Eigen::Vector3d(1e-160, 0.0, 0.0);
    } else if (kind < 0.3) {
      const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                            -std::numeric_limits<double>::infinity(), 2.0 * kMaxCoordinate_m,
                            -1e-300};
      const double value = bad[static_cast<int>(rng.uniform(0.0, 4.0))];
      const int field = static_cast<int>(rng.uniform(0.0, 7.0));
      if (field < 3) c.p0_W[field] = value;
      else if (field < 6) c.p1_W[field - 3] = value;
      else c.radius_m = value;
    }
    return c;
  };
  const auto same_bits = [](const double* a, const double* b, std::size_t n) {
    return n == 0 || std::memcmp(a, b, n * sizeof(double)) == 0;  // an empty buffer's are null
  };
  std::size_t compared = 0, invalid_seen = 0;
  for_each_target([&](const std::string&) {
    CapsuleBuffer refilled;
    for (int round = 0; round < 3; ++round) {
      for (std::size_t n = 0; n <= 21; ++n) {
        std::vector<Capsule> larger(24);
        for (Capsule& c : larger) c = random_capsule();
        refilled.assign(larger);
        std::vector<Capsule> capsules(n);
        for (Capsule& c : capsules) c = random_capsule();
        refilled.assign(capsules);
        CapsuleBuffer one_by_one;
        one_by_one.resize(n);
        for (std::size_t i = 0; i < n; ++i) one_by_one.set(i, capsules[i]);
        const std::size_t padded = CapsuleBuffer::padded_size(n);
        SCOPED_TRACE("n = " + std::to_string(n));
        ASSERT_EQ(refilled.all_valid(), one_by_one.all_valid());
        for (int axis = 0; axis < 3; ++axis) {
          ASSERT_TRUE(same_bits(refilled.p0_W(axis), one_by_one.p0_W(axis), padded));
          ASSERT_TRUE(same_bits(refilled.p1_W(axis), one_by_one.p1_W(axis), padded));
          ASSERT_TRUE(same_bits(refilled.d_W(axis), one_by_one.d_W(axis), padded));
        }
        ASSERT_TRUE(same_bits(refilled.length_sq_m2(), one_by_one.length_sq_m2(), padded));
        ASSERT_TRUE(
            same_bits(refilled.inv_length_sq_per_m2(), one_by_one.inv_length_sq_per_m2(), padded));
        ASSERT_TRUE(same_bits(refilled.radius_m(), one_by_one.radius_m(), padded));
        ASSERT_TRUE(same_bits(refilled.records(), one_by_one.records(),
                              n * CapsuleBuffer::kRecordDoubles));
        for (std::size_t i = 0; i < n; ++i) invalid_seen += is_valid(capsules[i]) ? 0 : 1;
        compared += n;
      }
    }
  });
  EXPECT_EQ(compared, 3 * 231 * targets().size());  // 0 + 1 + ... + 21 = 231 per round
  EXPECT_GT(invalid_seen, 50u);
}

TEST(ExactBatch, PartialVectorsGiveTheSameAnswers) {
  const auto set = random_pairs(40, 21);
  const Batch batch = make_batch(set, 22);
  ExactBackend exact;
  for_each_target([&](const std::string&) {
    const std::vector<double> full = batch_distances(batch);
    for (std::size_t n = 0; n <= 19; ++n) {
      // A sub-span starting at an odd offset: unaligned pairs and every tail length.
      const std::span<const PairIndex> pairs(batch.pairs.data() + 3, n);
      std::vector<double> d(n, -1.0);
      std::vector<Eigen::Vector3d> pa(n), pb(n);
      exact.signed_distance_batch(batch.buffer, pairs, d);
      for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(d[i], full[i + 3]) << n;
      exact.closest_points_batch(batch.buffer, pairs, d, pa, pb);
      for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(d[i], full[i + 3]) << n;
    }
  });
}

TEST(ExactBatch, TheFusedCheckHandsOnExactlyThePairsTheFastTestDoesNotPass) {
  // Proves that the result check's fast test fused into the kernel (the path signed_distance_batch
  // takes for exact) leaves the kernel's own answers bit for bit and hands check_result exactly the
  // pairs, in increasing order, that result_check_fast.hpp's segment test does not pass: on every
  // target, for 1003 pairs (a partial last vector) of each set and of the random set 3e5 m from the
  // origin, at the production tolerance and at tolerances so small that the rounding of
  // d + r_a + r_b alone fails many pairs (so the handing-on is exercised, not only its absence).
  std::vector<std::vector<CapsulePair>> sets;
  for (const std::string name : {"random", "near_parallel", "overlapping"}) {
    sets.push_back(pair_set(name, 1003, 31));
  }
  sets.push_back(pair_set("random", 1003, 32));
  for (CapsulePair& p : sets.back()) {
    for (Capsule* c : {&p.a, &p.b}) {
      c->p0_W += Eigen::Vector3d(3e5, -2e5, 1e5);
      c->p1_W += Eigen::Vector3d(3e5, -2e5, 1e5);
    }
  }
  const double production = ExactBackend().capabilities().check_tolerance;
  std::size_t handed_on_total = 0;
  for_each_target([&](const std::string& target) {
    // The fast test as the target rounds it: its MulAdd is fused on the AVX targets.
    const auto passes = fuses(target) ? check_detail::passes_segment_test<true>
                                      : check_detail::passes_segment_test<false>;
    for (std::size_t k = 0; k < sets.size(); ++k) {
      const Batch b = make_batch(sets[k], 40 + k);
      const std::size_t n = b.pairs.size();
      const exact_batch::Arrays arrays = exact_batch::arrays_of(b.buffer);
      std::vector<double> alone(n);
      exact_batch::run(arrays, b.pairs.data(), n, {alone.data(), nullptr, nullptr, nullptr});
      for (const double ct : {production, 1e-15, 1e-30}) {
        SCOPED_TRACE("set " + std::to_string(k) + ", check_tolerance " + std::to_string(ct));
        std::vector<std::size_t> handed;
        const FusedCheck check{
            ct, [](void* c, std::size_t i) { static_cast<std::vector<std::size_t>*>(c)->push_back(i); },
            &handed};
        std::vector<double> fused(n, -7.0);
        // ExactBackend::do_signed_distance_batch_fused is this call.
        if (!exact_batch::run_fused(arrays, b.pairs.data(), n, fused.data(), check)) {
          EXPECT_TRUE(exact_simd_targets().empty()) << "only a build without SIMD has no fused kernel";
          return;
        }
        std::vector<std::size_t> expected;
        using RF = CapsuleBuffer::RecordField;
        for (std::size_t i = 0; i < n; ++i) {
          EXPECT_EQ(fused[i], alone[i]) << i;
          const double* ra = b.buffer.records() + RF::kRecordDoubles * b.pairs[i].a;
          const double* rb = b.buffer.records() + RF::kRecordDoubles * b.pairs[i].b;
          const double radius_a = ra[RF::kRecordRadius], radius_b = rb[RF::kRecordRadius];
          const double h = check_detail::half_tolerance_m(ct, radius_a, radius_b);
          const double d = fused[i];
          if (!passes(ra + RF::kRecordP0x, ra + RF::kRecordDx, radius_a, rb + RF::kRecordP0x,
                      rb + RF::kRecordDx, radius_b, d, d + radius_a + radius_b, h)) {
            expected.push_back(i);
          }
        }
        EXPECT_EQ(handed, expected);
        if (ct == production) {
          EXPECT_TRUE(handed.empty()) << "exact's answers pass the fast test";
        }
        handed_on_total += handed.size();
      }
    }
  });
  if (!exact_simd_targets().empty()) {
    EXPECT_GT(handed_on_total, 100u) << "the tiny tolerances must fail some pairs";
  }
}

TEST(ExactBatch, DistanceBatchResultsMatchDistance) {
  const auto set = pair_set("near_parallel", 3000, 23);
  std::vector<Capsule> capsules;
  std::vector<PairIndex> pairs;
  for (const auto& p : set) {
    pairs.push_back({static_cast<std::uint32_t>(capsules.size()),
                     static_cast<std::uint32_t>(capsules.size() + 1)});
    capsules.push_back(p.a);
    capsules.push_back(p.b);
  }
  ExactBackend exact;
  for_each_target([&](const std::string& target) {
    std::vector<DistanceResult> out(pairs.size());
    exact.distance_batch(capsules, pairs, out);
    exact.distance_batch(capsules, pairs, out);  // second call: the scratch is reused
    for (std::size_t i = 0; i < set.size(); ++i) {
      const DistanceResult s = exact.distance(set[i].a, set[i].b);
      ASSERT_EQ(out[i].status, Status::ok);
      EXPECT_NEAR(out[i].distance_m, s.distance_m, kTolerance_m);
      EXPECT_NEAR(out[i].axis_distance_m, s.axis_distance_m, kTolerance_m);
      EXPECT_DOUBLE_EQ(out[i].distance_m,
                       out[i].axis_distance_m - set[i].a.radius_m - set[i].b.radius_m);
      EXPECT_LE(distance_to_segment(out[i].point_a_W, set[i].a), kTolerance_m);
      EXPECT_LE(distance_to_segment(out[i].point_b_W, set[i].b), kTolerance_m);
      EXPECT_NEAR((out[i].point_a_W - out[i].point_b_W).norm(), out[i].axis_distance_m,
                  kTolerance_m);
      if (!fuses(target)) {  // see WitnessPointsLieOnTheSegmentsAndSpanTheAxisDistance
        EXPECT_EQ(out[i].point_a_W, s.point_a_W);
        EXPECT_EQ(out[i].point_b_W, s.point_b_W);
        EXPECT_EQ(out[i].distance_m, s.distance_m);
      }
    }
  });
}

TEST(ExactBatch, CheckedArguments) {
  const CapsuleBuffer buffer(std::vector<Capsule>(3));
  const std::vector<PairIndex> pairs = {{0, 1}, {1, 2}};
  std::vector<double> d(2), short_d(1);
  std::vector<Eigen::Vector3d> p(2), short_p(1);
  const std::vector<PairIndex> outside = {{0, 1}, {2, 3}};
  const Registry registry = make_registry();
  for (const std::string name : {"exact", "reference"}) {  // the override and the default
    auto backend = registry.create(name);
    EXPECT_THROW(backend->signed_distance_batch(buffer, pairs, short_d), std::invalid_argument);
    EXPECT_THROW(backend->closest_points_batch(buffer, pairs, d, short_p, p),
                 std::invalid_argument);
    EXPECT_THROW(backend->signed_distance_batch(buffer, outside, d), std::out_of_range);
    EXPECT_THROW(backend->closest_points_batch(buffer, outside, d, p, p), std::out_of_range);
    EXPECT_NO_THROW(backend->signed_distance_batch(buffer, {}, std::span<double>{}));
  }
}

// The defaults in DistanceBackend, on the oracle and on the paper backend (which declines some
// near-parallel pairs: NaN).
TEST(ExactBatch, DefaultsOfTheOtherBackendsLoopOverDistance) {
  const auto set = pair_set("near_parallel", 500, 24);
  std::vector<Capsule> capsules;
  std::vector<PairIndex> pairs;
  for (const auto& p : set) {
    pairs.push_back({static_cast<std::uint32_t>(capsules.size()),
                     static_cast<std::uint32_t>(capsules.size() + 1)});
    capsules.push_back(p.a);
    capsules.push_back(p.b);
  }
  const CapsuleBuffer buffer(capsules);
  const Registry registry = make_registry();
  for (const std::string name : {"reference", "paper"}) {
    auto backend = registry.create(name);
    std::vector<double> d(pairs.size());
    std::vector<Eigen::Vector3d> pa(pairs.size()), pb(pairs.size());
    backend->signed_distance_batch(buffer, pairs, d);
    std::vector<double> d2(pairs.size());
    backend->closest_points_batch(buffer, pairs, d2, pa, pb);
    for (std::size_t i = 0; i < set.size(); ++i) {
      const DistanceResult r = backend->distance(set[i].a, set[i].b);
      if (r.ok()) {
        EXPECT_EQ(d[i], r.distance_m) << name;
        EXPECT_EQ(d2[i], r.distance_m) << name;
        EXPECT_EQ(pa[i], r.point_a_W) << name;
      } else {
        EXPECT_TRUE(std::isnan(d[i]) && std::isnan(d2[i])) << name << ": no answer is NaN";
      }
    }
  }
}

TEST(ExactSimd, TargetsCanBeForcedAndReported) {
  const std::vector<std::string> available = exact_simd_targets();
  if (available.empty()) {
    EXPECT_EQ(exact_simd_target(), "none");
    EXPECT_NO_THROW(exact_simd_force("scalar"));
    EXPECT_THROW(exact_simd_force("AVX2"), InputError);
    return;
  }
  const std::string& fallback = available.back();
  EXPECT_TRUE(fallback == "SCALAR" || fallback == "EMU128") << fallback;
  for (const std::string& t : available) {
    exact_simd_force(t);
    EXPECT_EQ(exact_simd_target(), t);
  }
  std::string lower = available.front();
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  exact_simd_force(lower);
  EXPECT_EQ(exact_simd_target(), available.front()) << "names are case-insensitive";
  exact_simd_force("Scalar");
  EXPECT_EQ(exact_simd_target(), fallback);
  try {
    exact_simd_force("AVX9000");
    ADD_FAILURE() << "an unknown target must throw";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("AVX9000"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(available.front()), std::string::npos) << e.what();
  }
  exact_simd_force("");
  EXPECT_EQ(exact_simd_target(), available.front()) << "\"\" restores the best target";
  std::printf("targets: ");
  for (const std::string& t : available) std::printf("%s ", t.c_str());
  std::printf("(best %s)\n", available.front().c_str());
}

// CAPWATCH_SIMD is read once per process, at the first use of the kernel: each check runs in a
// fresh process (the "threadsafe" death-test style re-executes this binary for the one test, and
// nothing in these tests touches the kernel before the statement).
TEST(ExactSimdDeathTest, AnUnknownTargetInTheEnvironmentIsAClearError) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        setenv("CAPWATCH_SIMD", "no-such-target", 1);
        try {
          ExactBackend exact;
        } catch (const InputError& e) {
          std::fprintf(stderr, "%s\n", e.what());
          std::exit(3);
        }
        std::exit(0);
      },
      ::testing::ExitedWithCode(3), "CAPWATCH_SIMD: 'no-such-target' is not a SIMD target");
}

TEST(ExactSimdDeathTest, TheEnvironmentForcesTheScalarFallback) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        setenv("CAPWATCH_SIMD", "scalar", 1);
        const std::string now = exact_simd_target();
        const std::vector<std::string> all = exact_simd_targets();
        std::fprintf(stderr, "target %s\n", now.c_str());
        std::exit(now == (all.empty() ? std::string("none") : all.back()) ? 0 : 4);
      },
      ::testing::ExitedWithCode(0), "target (SCALAR|EMU128|none)");
}

}  // namespace
}  // namespace capwatch
