// The lane kernel of configuration batches (config_lanes.hpp): one configuration per SIMD lane.
// Compiled once per Highway target by config_lanes.cpp (hwy/foreach_target.h re-includes this file
// with a different HWY_TARGET each time, hence the toggling include guard).
//
// The forward kinematics is Cell::capsules_W's fast path, step for step, with the joints of
// several configurations side by side: the fixed transforms are constants (a fixed rotation that
// is a signed permutation, as every joint frame of the IRB 120, costs no multiplication), a joint
// about a coordinate axis turns two columns of the running rotation, and the sine and cosine are
// Highway's vectorised ones (hwy/contrib/math: at most 3 ulp from the correctly rounded value,
// against libm's < 1 ulp). The distances are the exact kernel's arithmetic
// (capwatch/core/simd/segment_lanes-inl.h) on one pair across the lanes: every load is a
// contiguous vector, and the per-capsule quantities (d, 1/|d|^2) are computed once per capsule.

#if defined(CAPWATCH_KINEMATICS_CONFIG_LANES_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef CAPWATCH_KINEMATICS_CONFIG_LANES_INL_H_
#undef CAPWATCH_KINEMATICS_CONFIG_LANES_INL_H_
#else
#define CAPWATCH_KINEMATICS_CONFIG_LANES_INL_H_
#endif

#include "config_lanes.hpp"

#include "capwatch/core/simd/capsule_records-inl.h"
#include "capwatch/core/simd/segment_lanes-inl.h"

#include <hwy/contrib/math/math-inl.h>
#include <hwy/highway.h>

#include <cstddef>
#include <cstring>
#include <limits>

HWY_BEFORE_NAMESPACE();
namespace capwatch {
namespace kinematics {
namespace config_lanes {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using D = hn::ScalableTag<double>;
using V = hn::Vec<D>;
using M = hn::Mask<D>;

static_assert(hn::MaxLanes(D()) <= kLaneBlock && kLaneBlock % hn::MaxLanes(D()) == 0,
              "a block is a whole number of vectors");

struct Point {
  V x[3];
};

// Where component i's field f of the current lanes is.
struct CapsuleLanes {
  double* base;  // component 0, field 0 of the current block, at the current lane offset
  double* at(std::size_t i, std::size_t f) const { return base + (i * kLaneFields + f) * kLaneBlock; }
};

HWY_INLINE void CheckPoint(D d, const Point& p, M& ok, bool check) {
  if (!check) return;
  const V limit = hn::Set(d, kMaxCoordinate_m);
  // |x| <= limit is false for NaN: one test for the domain and finiteness (as is_valid).
  for (int k = 0; k < 3; ++k) ok = hn::And(ok, hn::Le(hn::Abs(p.x[k]), limit));
}

// Component i from p0 to p1: its p0, d = p1 - p0 and 1/|d|^2 (CapsuleBuffer::set's quantities).
HWY_INLINE void StoreCapsule(D d, const CapsuleLanes& out, std::size_t i, const Point& p0,
                             const Point& p1, M& ok, bool check) {
  CheckPoint(d, p1, ok, check);  // p0 is the previous capsule's p1 or checked by the caller
  V dv[3];
  for (int k = 0; k < 3; ++k) {
    dv[k] = hn::Sub(p1.x[k], p0.x[k]);
    hn::StoreU(p0.x[k], d, out.at(i, kP0x + k));
    hn::StoreU(dv[k], d, out.at(i, kDx + k));
  }
  const V dd = hn::MulAdd(dv[2], dv[2], hn::MulAdd(dv[1], dv[1], hn::Mul(dv[0], dv[0])));
  // CapsuleBuffer::inverse_length_sq: 0 for a point and where 1/|d|^2 overflows.
  const V inv = hn::Div(hn::Set(d, 1.0), dd);
  const M usable = hn::And(hn::Gt(dd, hn::Zero(d)),
                           hn::Le(inv, hn::Set(d, std::numeric_limits<double>::max())));
  hn::StoreU(hn::IfThenElseZero(usable, inv), d, out.at(i, kInvLengthSq));
}

// c * x with a constant c, where c = +-1 costs nothing and 0 drops the term (an exact product).
// Returns false for a zero term (nothing to add).
HWY_INLINE bool ConstantTimes(D d, double c, V x, V& out) {
  if (c == 0.0) return false;
  out = c == 1.0 ? x : c == -1.0 ? hn::Neg(x) : hn::Mul(hn::Set(d, c), x);
  return true;
}

// sum_k row[k] * c[k] for constants c (zero terms dropped).
HWY_INLINE V RowTimesConstants(D d, const V (&row)[3], const double (&c)[3]) {
  V sum = hn::Zero(d);
  bool any = false;
  for (int k = 0; k < 3; ++k) {
    V term;
    if (!ConstantTimes(d, c[k], row[k], term)) continue;
    sum = any ? hn::Add(sum, term) : term;
    any = true;
  }
  return sum;
}

// One chain in the lanes of one vector; q points at the chain's first joint, lane offset applied.
HWY_INLINE void ForwardChain(D d, const Chain& f, const double* HWY_RESTRICT q,
                             const CapsuleLanes& out, M& ok, bool check) {
  const std::size_t n = f.joints.size();
  V R[3][3];
  Point p;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R[r][c] = hn::Set(d, f.R_W0[r][c]);
    p.x[r] = hn::Set(d, f.p_W0[r]);
  }
  CheckPoint(d, p, ok, check);
  Point axis_W;
  Point p0_prev = p;
  const V max_angle = hn::Set(d, kMaxLaneAngle_rad);
  const std::size_t first = f.first_component;
  for (std::size_t i = 0; i < n; ++i) {
    const Joint& j = f.joints[i];
    if (i > 0) {
      if (j.translates) {
        for (int r = 0; r < 3; ++r) p.x[r] = hn::Add(p.x[r], RowTimesConstants(d, R[r], j.p_PJ));
      }
      if (j.rotates) {
        V turned[3][3];
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) {
            const double col[3] = {j.R_PJ[0][c], j.R_PJ[1][c], j.R_PJ[2][c]};
            turned[r][c] = RowTimesConstants(d, R[r], col);
          }
        }
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) R[r][c] = turned[r][c];
        }
      }
      StoreCapsule(d, out, first + i - 1, p0_prev, p, ok, check);
      p0_prev = p;
    }
    for (int r = 0; r < 3; ++r) {
      const V col = R[r][j.axis_index];
      axis_W.x[r] = j.axis_sign < 0.0 ? hn::Neg(col) : col;
    }
    const V qi = hn::LoadU(d, q + i * kLaneBlock);
    if (j.prismatic) {
      for (int r = 0; r < 3; ++r) p.x[r] = hn::MulAdd(qi, axis_W.x[r], p.x[r]);
    } else if (i + 1 == n && f.skip_last_turn) {
      break;
    } else {
      const V angle = j.axis_sign < 0.0 ? hn::Neg(qi) : qi;
      ok = hn::And(ok, hn::Le(hn::Abs(angle), max_angle));
      const V sn = hn::Sin(d, angle);
      const V cs = hn::Cos(d, angle);
      const int u = (j.axis_index + 1) % 3, v = (j.axis_index + 2) % 3;
      for (int r = 0; r < 3; ++r) {
        const V a = R[r][u], b = R[r][v];
        R[r][u] = hn::MulAdd(cs, a, hn::Mul(sn, b));
        R[r][v] = hn::MulSub(cs, b, hn::Mul(sn, a));
      }
    }
  }
  Point flange = p;
  if (f.flange_translates) {
    for (int r = 0; r < 3; ++r) flange.x[r] = hn::Add(p.x[r], RowTimesConstants(d, R[r], f.p_JF));
  }
  StoreCapsule(d, out, first + n - 1, p0_prev, flange, ok, check);
  std::size_t next = first + n;
  if (f.tool) {
    Point tip;
    const V length = hn::Set(d, f.tool_length_m);
    for (int r = 0; r < 3; ++r) tip.x[r] = hn::MulAdd(length, axis_W.x[r], flange.x[r]);
    StoreCapsule(d, out, next, flange, tip, ok, check);
    ++next;
  }
  if (f.base) {
    Point b0, b1;
    for (int r = 0; r < 3; ++r) {
      b0.x[r] = hn::Set(d, f.base_W.p0_W[r]);
      b1.x[r] = hn::Set(d, f.base_W.p1_W[r]);
    }
    CheckPoint(d, b0, ok, check);
    StoreCapsule(d, out, next, b0, b1, ok, check);
  }
}

HWY_NOINLINE bool Forward(const Plan& plan, const double* HWY_RESTRICT q, std::size_t blocks,
                          double* HWY_RESTRICT capsules) {
  const D d;
  const std::size_t lanes = hn::Lanes(d);
  M ok = hn::FirstN(d, lanes);
  for (std::size_t b = 0; b < blocks; ++b) {
    const double* qb = q + b * plan.num_joints * kLaneBlock;
    double* cb = capsules + b * plan.num_components * kLaneFields * kLaneBlock;
    for (std::size_t g = 0; g < kLaneBlock; g += lanes) {
      const CapsuleLanes out{cb + g};
      for (const Chain& f : plan.chains) {
        ForwardChain(d, f, qb + f.first_joint * kLaneBlock + g, out, ok, plan.check_points);
      }
    }
  }
  return hn::AllTrue(d, ok);
}

// Pair k's signed distance in the lanes [g, g + Lanes) of block cb.
HWY_INLINE V PairDistance(D d, const Plan& plan, const PairIndex& pair, const double* cb,
                          std::size_t g) {
  using simd_segment::HWY_NAMESPACE::AxisDistance;
  using simd_segment::HWY_NAMESPACE::ClosestLanes;
  const double* fa = cb + pair.a * kLaneFields * kLaneBlock + g;
  const double* fb = cb + pair.b * kLaneFields * kLaneBlock + g;
  auto load = [&](const double* field, std::size_t f) {
    return hn::LoadU(d, field + f * kLaneBlock);
  };
  // r = b0 - a0: the problem in the frame at a0.
  const V rx = hn::Sub(load(fb, kP0x), load(fa, kP0x));
  const V ry = hn::Sub(load(fb, kP0y), load(fa, kP0y));
  const V rz = hn::Sub(load(fb, kP0z), load(fa, kP0z));
  const auto c = ClosestLanes(d, rx, ry, rz, load(fa, kDx), load(fa, kDy), load(fa, kDz),
                              load(fa, kInvLengthSq), load(fb, kDx), load(fb, kDy), load(fb, kDz),
                              load(fb, kInvLengthSq));
  return hn::Sub(hn::Sub(AxisDistance(c), hn::Set(d, plan.radius_m[pair.a])),
                 hn::Set(d, plan.radius_m[pair.b]));
}

HWY_NOINLINE void SignedDistances(const Plan& plan, const PairIndex* HWY_RESTRICT pairs,
                                  std::size_t num_pairs, const double* HWY_RESTRICT capsules,
                                  std::size_t count, double* HWY_RESTRICT distance_m) {
  using simd_records::HWY_NAMESPACE::Transpose;
  const D d;
  constexpr std::size_t kN = hn::MaxLanes(D());
  const std::size_t lanes = hn::Lanes(d);
  HWY_ALIGN double tail[kN];
  // Per vector of configurations, Lanes pairs at a time: their distances (one vector per pair,
  // configurations in lanes) transposed in registers into one vector per configuration (those
  // pairs in lanes), stored where that configuration's pairs are.
  for (std::size_t c0 = 0; c0 < count; c0 += lanes) {
    const double* cb =
        capsules + (c0 / kLaneBlock) * plan.num_components * kLaneFields * kLaneBlock;
    const std::size_t g = c0 % kLaneBlock;
    const std::size_t rows = count - c0 < lanes ? count - c0 : lanes;
    for (std::size_t k0 = 0; k0 < num_pairs; k0 += lanes) {
      const std::size_t cols = num_pairs - k0 < lanes ? num_pairs - k0 : lanes;
      hn::Vec<D> v[kN];
      // Past the last pair: zeros, transposed into lanes that are not stored.
      for (std::size_t m = 0; m < kN; ++m) {
        v[m] = m < cols ? PairDistance(d, plan, pairs[k0 + m], cb, g) : hn::Zero(d);
      }
      Transpose(d, v);
      for (std::size_t m = 0; m < rows; ++m) {
        double* to = distance_m + (c0 + m) * num_pairs + k0;
        if (cols == lanes) {
          hn::StoreU(v[m], d, to);
        } else {
          hn::Store(v[m], d, tail);
          std::memcpy(to, tail, cols * sizeof(double));
        }
      }
    }
  }
}

// NOLINTNEXTLINE(google-readability-namespace-comments)
}  // namespace HWY_NAMESPACE
}  // namespace config_lanes
}  // namespace kinematics
}  // namespace capwatch
HWY_AFTER_NAMESPACE();

#endif  // include guard toggle
