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

#include "capwatch/core/simd/segment_lanes-inl.h"

#include <hwy/contrib/math/math-inl.h>
#include <hwy/highway.h>

#include <cstddef>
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

HWY_INLINE void CheckPoint(D d, const Point& p, M& ok) {
  const V limit = hn::Set(d, kMaxCoordinate_m);
  // |x| <= limit is false for NaN: one test for the domain and finiteness (as is_valid).
  for (int k = 0; k < 3; ++k) ok = hn::And(ok, hn::Le(hn::Abs(p.x[k]), limit));
}

// Component i from p0 to p1: its p0, d = p1 - p0 and 1/|d|^2 (CapsuleBuffer::set's quantities).
HWY_INLINE void StoreCapsule(D d, const CapsuleLanes& out, std::size_t i, const Point& p0,
                             const Point& p1, M& ok) {
  CheckPoint(d, p1, ok);  // p0 is the previous capsule's p1 or checked by the caller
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
                             const CapsuleLanes& out, M& ok) {
  const std::size_t n = f.joints.size();
  V R[3][3];
  Point p;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R[r][c] = hn::Set(d, f.R_W0[r][c]);
    p.x[r] = hn::Set(d, f.p_W0[r]);
  }
  CheckPoint(d, p, ok);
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
      StoreCapsule(d, out, first + i - 1, p0_prev, p, ok);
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
  StoreCapsule(d, out, first + n - 1, p0_prev, flange, ok);
  std::size_t next = first + n;
  if (f.tool) {
    Point tip;
    const V length = hn::Set(d, f.tool_length_m);
    for (int r = 0; r < 3; ++r) tip.x[r] = hn::MulAdd(length, axis_W.x[r], flange.x[r]);
    StoreCapsule(d, out, next, flange, tip, ok);
    ++next;
  }
  if (f.base) {
    Point b0, b1;
    for (int r = 0; r < 3; ++r) {
      b0.x[r] = hn::Set(d, f.base_W.p0_W[r]);
      b1.x[r] = hn::Set(d, f.base_W.p1_W[r]);
    }
    CheckPoint(d, b0, ok);
    StoreCapsule(d, out, next, b0, b1, ok);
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
        ForwardChain(d, f, qb + f.first_joint * kLaneBlock + g, out, ok);
      }
    }
  }
  return hn::AllTrue(d, ok);
}

HWY_NOINLINE void SignedDistances(const Plan& plan, const PairIndex* HWY_RESTRICT pairs,
                                  std::size_t num_pairs, const double* HWY_RESTRICT capsules,
                                  std::size_t blocks, double* HWY_RESTRICT distance_m) {
  using simd_segment::HWY_NAMESPACE::AxisDistance;
  using simd_segment::HWY_NAMESPACE::ClosestLanes;
  const D d;
  const std::size_t lanes = hn::Lanes(d);
  for (std::size_t b = 0; b < blocks; ++b) {
    const double* cb = capsules + b * plan.num_components * kLaneFields * kLaneBlock;
    double* ob = distance_m + b * num_pairs * kLaneBlock;
    for (std::size_t k = 0; k < num_pairs; ++k) {
      const double* fa = cb + pairs[k].a * kLaneFields * kLaneBlock;
      const double* fb = cb + pairs[k].b * kLaneFields * kLaneBlock;
      const V ra = hn::Set(d, plan.radius_m[pairs[k].a]);
      const V rb = hn::Set(d, plan.radius_m[pairs[k].b]);
      for (std::size_t g = 0; g < kLaneBlock; g += lanes) {
        auto load = [&](const double* field, std::size_t f) {
          return hn::LoadU(d, field + f * kLaneBlock + g);
        };
        // r = b0 - a0: the problem in the frame at a0.
        const V rx = hn::Sub(load(fb, kP0x), load(fa, kP0x));
        const V ry = hn::Sub(load(fb, kP0y), load(fa, kP0y));
        const V rz = hn::Sub(load(fb, kP0z), load(fa, kP0z));
        const auto c =
            ClosestLanes(d, rx, ry, rz, load(fa, kDx), load(fa, kDy), load(fa, kDz),
                         load(fa, kInvLengthSq), load(fb, kDx), load(fb, kDy), load(fb, kDz),
                         load(fb, kInvLengthSq));
        hn::StoreU(hn::Sub(hn::Sub(AxisDistance(c), ra), rb), d, ob + k * kLaneBlock + g);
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
