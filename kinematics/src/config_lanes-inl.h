// The lane kernels of kinematics (config_lanes.hpp): configuration batches, one configuration per
// SIMD lane, and the cycle's FK of many robots of one model, one robot per lane. Compiled once per
// Highway target by config_lanes.cpp (hwy/foreach_target.h re-includes this file with a different
// HWY_TARGET each time, hence the toggling include guard).
//
// Both walk Cell::capsules_W's fast path, step for step (WalkChain), with several copies of one
// chain side by side: the fixed transforms are constants (a fixed rotation that is a signed
// permutation, as every joint frame of the IRB 120, costs no multiplication) and a joint about a
// coordinate axis turns two columns of the running rotation. In configuration batches the sine and
// cosine are Highway's vectorised ones (hwy/contrib/math: at most 3 ulp from the correctly rounded
// value, against libm's < 1 ulp) and products are fused; the robot lanes take sin_cos()'s and fuse
// nothing. The distances of configuration batches are the exact kernel's arithmetic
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
#include <cstdint>
#include <type_traits>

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
  hn::StoreU(simd_records::HWY_NAMESPACE::InverseLengthSq(d, dd), d, out.at(i, kInvLengthSq));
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

// a * b + c and a * b - c, fused (the configuration lanes) or as two roundings (the robot lanes,
// which must round as the scalar walk does).
template <bool kFused>
HWY_INLINE V MulAddAs(V a, V b, V c) {
  if constexpr (kFused) {
    return hn::MulAdd(a, b, c);
  } else {
    return hn::Add(hn::Mul(a, b), c);
  }
}
template <bool kFused>
HWY_INLINE V MulSubAs(V a, V b, V c) {
  if constexpr (kFused) {
    return hn::MulSub(a, b, c);
  } else {
    return hn::Sub(hn::Mul(a, b), c);
  }
}

// Column A of R, negated for a negative sign: a joint's axis in W. A is a constant, as in
// Cell::chain_capsules' coordinate_axis: indexed at run time, R would live in memory.
template <int A>
HWY_INLINE void AxisColumn(const V (&R)[3][3], double sign, Point& axis) {
  for (int r = 0; r < 3; ++r) axis.x[r] = sign < 0.0 ? hn::Neg(R[r][A]) : R[r][A];
}

// The turn of R about coordinate axis A by (cs, sn): it turns the other two columns.
template <int A, bool kFused>
HWY_INLINE void TurnAbout(V (&R)[3][3], V cs, V sn) {
  constexpr int u = (A + 1) % 3, v = (A + 2) % 3;
  for (int r = 0; r < 3; ++r) {
    const V a = R[r][u], b = R[r][v];
    R[r][u] = MulAddAs<kFused>(cs, a, hn::Mul(sn, b));
    R[r][v] = MulSubAs<kFused>(cs, b, hn::Mul(sn, a));
  }
}

// One chain in the lanes of one vector: the walk of Cell::chain_capsules, step for step. Lanes
// (a policy) says where the lanes start, what each joint's value, sine and cosine are, and where
// the capsules go: Start(R, p); Value(i); Turn(i, angle_sign, sn, cs); Capsule(k, p0, p1) for the
// chain's k-th capsule (links, then the tool); Base(k) for a base capsule; kFused.
template <class Lanes>
HWY_INLINE void WalkChain(D d, const Chain& f, Lanes& lanes) {
  constexpr bool kFused = Lanes::kFused;
  const std::size_t n = f.joints.size();
  V R[3][3];
  Point p;
  lanes.Start(R, p);
  Point axis_W;  // every joint sets it; zero before the first (which GCC cannot see)
  for (int r = 0; r < 3; ++r) axis_W.x[r] = hn::Zero(d);
  Point p0_prev = p;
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
      lanes.Capsule(i - 1, p0_prev, p);
      p0_prev = p;
    }
    if (j.axis_index == 0) {
      AxisColumn<0>(R, j.axis_sign, axis_W);
    } else if (j.axis_index == 1) {
      AxisColumn<1>(R, j.axis_sign, axis_W);
    } else {
      AxisColumn<2>(R, j.axis_sign, axis_W);
    }
    if (j.prismatic) {
      const V qi = lanes.Value(i);
      for (int r = 0; r < 3; ++r) p.x[r] = MulAddAs<kFused>(qi, axis_W.x[r], p.x[r]);
    } else if (i + 1 == n && f.skip_last_turn) {
      break;
    } else {
      V sn, cs;
      lanes.Turn(i, j.axis_sign, sn, cs);
      if (j.axis_index == 0) {
        TurnAbout<0, kFused>(R, cs, sn);
      } else if (j.axis_index == 1) {
        TurnAbout<1, kFused>(R, cs, sn);
      } else {
        TurnAbout<2, kFused>(R, cs, sn);
      }
    }
  }
  Point flange = p;
  if (f.flange_translates) {
    for (int r = 0; r < 3; ++r) flange.x[r] = hn::Add(p.x[r], RowTimesConstants(d, R[r], f.p_JF));
  }
  if (f.last_link_extension_m != 0.0) {  // link N carries a tool segment beyond the flange
    Point end;
    const V extension = hn::Set(d, f.last_link_extension_m);
    for (int r = 0; r < 3; ++r) end.x[r] = MulAddAs<kFused>(extension, axis_W.x[r], flange.x[r]);
    lanes.Capsule(n - 1, p0_prev, end);
  } else {
    lanes.Capsule(n - 1, p0_prev, flange);
  }
  std::size_t next = n;
  if (f.tool) {
    Point tip;
    const V length = hn::Set(d, f.tool_length_m);
    for (int r = 0; r < 3; ++r) tip.x[r] = MulAddAs<kFused>(length, axis_W.x[r], flange.x[r]);
    lanes.Capsule(next, flange, tip);
    ++next;
  }
  if (f.base) lanes.Base(next);
}

// The configuration lanes of one vector: one chain, the lanes' joints at q (the chain's first
// joint, lane offset applied), Highway's sine and cosine, capsules into the block's fields, every
// point checked against the capsule domain when `check`.
struct ConfigurationLanes {
  static constexpr bool kFused = true;
  D d;
  const Chain& f;
  const double* HWY_RESTRICT q;
  CapsuleLanes out;
  M ok;  // a value, copied back by the caller: kept in a register through the walk
  bool check;
  V max_angle = hn::Set(d, kMaxLaneAngle_rad);

  void Start(V (&R)[3][3], Point& p) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) R[r][c] = hn::Set(d, f.R_W0[r][c]);
      p.x[r] = hn::Set(d, f.p_W0[r]);
    }
    CheckPoint(d, p, ok, check);
  }
  V Value(std::size_t i) const { return hn::LoadU(d, q + i * kLaneBlock); }
  void Turn(std::size_t i, double axis_sign, V& sn, V& cs) {
    const V qi = Value(i);
    const V angle = axis_sign < 0.0 ? hn::Neg(qi) : qi;
    ok = hn::And(ok, hn::Le(hn::Abs(angle), max_angle));
    sn = hn::Sin(d, angle);
    cs = hn::Cos(d, angle);
  }
  void Capsule(std::size_t k, const Point& p0, const Point& p1) {
    StoreCapsule(d, out, f.first_component + k, p0, p1, ok, check);
  }
  void Base(std::size_t k) {
    Point b0, b1;
    for (int r = 0; r < 3; ++r) {
      b0.x[r] = hn::Set(d, f.base_W.p0_W[r]);
      b1.x[r] = hn::Set(d, f.base_W.p1_W[r]);
    }
    CheckPoint(d, b0, ok, check);
    StoreCapsule(d, out, f.first_component + k, b0, b1, ok, check);
  }
};

// The robot lanes of one vector (RobotGroup): the base poses from the group's lane arrays at the
// lane offset; each lane's joint values, sines and cosines gathered straight from the cell's
// arrays (its robot's first joint in `joint`), not copied into lane arrays first (whose vector
// loads would wait for the copy's scalar stores to reach the cache); each capsule transposed in
// registers and stored whole into its robot's Capsule (its seven doubles, a masked store).
// Nothing fused, no checks (the watchdog checks the capsules it is given).
struct RobotLanes {
  static constexpr bool kFused = false;
  D d;
  const double* HWY_RESTRICT R_W0;  // [3 * r + c][lane]
  const double* HWY_RESTRICT p_W0;  // [k][lane]
  const double* HWY_RESTRICT q;     // the cell's joint values, sines and cosines
  const double* HWY_RESTRICT sn;
  const double* HWY_RESTRICT cs;
  hn::Vec<hn::RebindToSigned<D>> joint;  // each lane's robot's first joint
  capwatch::Capsule* const* lane_out;    // each lane's robot's first capsule
  const double* radius_m;                // of the chain's capsules

  void Start(V (&R)[3][3], Point& p) const {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) R[r][c] = hn::LoadU(d, R_W0 + (3 * r + c) * kLaneBlock);
      p.x[r] = hn::LoadU(d, p_W0 + r * kLaneBlock);
    }
  }
  V Value(std::size_t i) const { return hn::GatherIndex(d, q + i, joint); }
  void Turn(std::size_t i, double, V& s, V& c) const {
    s = hn::GatherIndex(d, sn + i, joint);
    c = hn::GatherIndex(d, cs + i, joint);
  }
  void Capsule(std::size_t k, const Point& p0, const Point& p1) const {
    using simd_records::HWY_NAMESPACE::Transpose;
    constexpr std::size_t kN = hn::MaxLanes(D());
    constexpr std::size_t kDoubles = simd_records::HWY_NAMESPACE::kCapsuleDoubles;
    static_assert(kN <= 8 && 8 % kN == 0, "a Capsule's seven doubles and one more: whole vectors");
    // A Capsule's doubles in its order, one vector each (the eighth unused).
    const V field[8] = {p0.x[0], p0.x[1], p0.x[2], p1.x[0], p1.x[1], p1.x[2],
                        hn::Set(d, radius_m[k]), hn::Zero(d)};
    for (std::size_t c = 0; c < 8 / kN; ++c) {
      if (c * kN >= kDoubles) break;
      V v[kN];
      for (std::size_t m = 0; m < kN; ++m) v[m] = field[c * kN + m];
      Transpose(d, v);  // v[l]: lane l's doubles c * kN, ...
      const auto stored = hn::FirstN(d, kDoubles - c * kN < kN ? kDoubles - c * kN : kN);
      for (std::size_t l = 0; l < kN; ++l) {
        hn::BlendedStore(v[l], stored, d, reinterpret_cast<double*>(lane_out[l] + k) + c * kN);
      }
    }
  }
  void Base(std::size_t) const {}  // each robot's own, copied by ForwardRobots
};

HWY_NOINLINE void ForwardRobots(const RobotGroup& g, const double* HWY_RESTRICT q,
                                const double* HWY_RESTRICT sn, const double* HWY_RESTRICT cs,
                                capwatch::Capsule* HWY_RESTRICT out) {
  const D d;
  const hn::RebindToSigned<D> di;
  const std::size_t lanes = hn::Lanes(d);
  const Chain& f = g.chain;
  const std::size_t moving = f.joints.size() + (f.tool ? 1 : 0);  // the capsules the walk computes
  const std::size_t robots = g.first_joint.size();
  static_assert(std::is_same_v<std::size_t, std::uint64_t>, "joint indices as 64-bit lanes");
  for (std::size_t first = 0; first < robots; first += kLaneBlock) {  // whole blocks
    const std::size_t block = first / kLaneBlock;
    capwatch::Capsule* lane_out[kLaneBlock];
    for (std::size_t l = 0; l < kLaneBlock; ++l) lane_out[l] = out + g.first_component[first + l];
    for (std::size_t o = 0; o < kLaneBlock; o += lanes) {
      const auto joint = hn::BitCast(
          di, hn::LoadU(hn::RebindToUnsigned<D>(),
                        reinterpret_cast<const std::uint64_t*>(g.first_joint.data() + first + o)));
      RobotLanes walk{d,      g.R_W0.data() + block * 9 * kLaneBlock + o,
                      g.p_W0.data() + block * 3 * kLaneBlock + o,
                      q,      sn,
                      cs,     joint,
                      lane_out + o, g.radius_m.data()};
      WalkChain(d, f, walk);
    }
    if (f.base) {
      for (std::size_t l = 0; l < kLaneBlock; ++l) lane_out[l][moving] = g.base_W[first + l];
    }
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
        ConfigurationLanes walk{d, f, qb + f.first_joint * kLaneBlock + g, out, ok,
                                plan.check_points};
        WalkChain(d, f, walk);
        ok = walk.ok;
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
      // A last, partial vector of pairs is a masked store (a copy through memory, one call of
      // memcpy per configuration, cost as much as the configuration's other stores together).
      const M first_cols = hn::FirstN(d, cols);
      for (std::size_t m = 0; m < rows; ++m) {
        hn::BlendedStore(v[m], first_cols, d, distance_m + (c0 + m) * num_pairs + k0);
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
