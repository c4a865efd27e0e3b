#pragma once
// The lane path of configuration batches (private to kinematics): forward kinematics of
// kLaneBlock configurations at once, one configuration per SIMD lane, and the exact signed
// distance of each pair across those lanes. config_lanes-inl.h is the kernel (compiled per
// Highway target by config_lanes.cpp); a build without SIMD has no lane path (available() is
// false) and the batch takes its scalar path.
//
// Data layout, everything structure of arrays across configurations (no transposition anywhere):
//  - joints: block b's joint j of its kLaneBlock configurations at q[(b * num_joints + j) * 8 ...];
//  - capsules: block b's component i, field f (LaneField) at
//    capsules[((b * num_components + i) * kLaneFields + f) * kLaneBlock ...];
//  - distances: as ConfigurationBatch::signed_distances gives them, configuration c's pair k at
//    distance_m[c * num_pairs + k] (transposed in registers).

#include "capwatch/core/capsule.hpp"
#include "capwatch/kinematics/serial_chain.hpp"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace capwatch::kinematics::config_lanes {

/// Configurations per block: the most doubles a vector holds (AVX-512); narrower targets run a
/// block as several vectors.
inline constexpr std::size_t kLaneBlock = 8;

/// The per-capsule quantities a pair needs, one lane vector each: as CapsuleBuffer's record.
enum LaneField : std::size_t { kP0x, kP0y, kP0z, kDx, kDy, kDz, kInvLengthSq, kLaneFields };

/// One joint of a chain as Cell's fast path holds it (see Cell::FastJoint), in plain arrays.
struct Joint {
  double R_PJ[3][3];  ///< [row][column]
  double p_PJ[3];
  bool rotates = false;
  bool translates = false;
  bool prismatic = false;
  int axis_index = 0;  ///< 0, 1, 2: the joint turns or slides about +-x, +-y, +-z of its frame
  double axis_sign = 1.0;
};

/// One robot's chain (see Cell::FastChain).
struct Chain {
  double R_W0[3][3];
  double p_W0[3];
  std::vector<Joint> joints;
  double p_JF[3];
  bool flange_translates = false;
  bool skip_last_turn = false;
  double last_link_extension_m = 0.0;  ///< link N ends this far beyond the flange, along its axis
  bool tool = false;
  double tool_length_m = 0.0;
  bool base = false;
  Capsule base_W;
  std::size_t first_joint = 0;
  std::size_t first_component = 0;
};

/// A cell as the lane kernel reads it.
struct Plan {
  std::vector<Chain> chains;
  std::size_t num_joints = 0;
  std::size_t num_components = 0;
  std::vector<double> radius_m;  ///< per component
  /// Whether forward() must check every capsule point against the capsule domain: false when no
  /// point can leave it for finite joint angles (revolute chains whose base distance plus the
  /// lengths of their fixed translations stays well inside it).
  bool check_points = true;
};

/// Whether this build has the lane kernel.
bool available();

/// FK of `blocks` blocks (q and capsules as in the file comment). False when a capsule point of
/// some lane is outside the capsule domain or not finite, or a joint angle is outside the range
/// the vectorised sine and cosine cover (|angle| <= kMaxLaneAngle_rad): the caller then takes the
/// scalar path.
bool forward(const Plan& plan, const double* q, std::size_t blocks, double* capsules);

/// Signed distance of every pair in the first `count` configurations of the capsules from
/// forward().
void signed_distances(const Plan& plan, const PairIndex* pairs, std::size_t num_pairs,
                      const double* capsules, std::size_t count, double* distance_m);

/// Highway's Sin and Cos (hwy/contrib/math) are documented to 3 ulp within this range.
inline constexpr double kMaxLaneAngle_rad = 39000.0;

/// Robots of one model side by side, one robot per lane: the cycle's FK of cells with many robots
/// (Cell::capsules_W). The walk is the configuration lanes' (one chain, lanes across copies of it),
/// but the lanes differ in their base pose and joint values, the sines and cosines come in
/// (sin_cos.hpp, the scalar walk's) and nothing is fused, so that every SIMD target computes the
/// same bits. For finite joint values they are the scalar walk's (Cell::chain_capsules) but for
/// the sign of a zero: both add a product's terms in order, and the lanes drop the terms of zero
/// constants (tests). A NaN or infinite joint value (which every caller refuses first) can leave
/// coordinates finite here that are NaN in the scalar walk, which multiplies it by those zeros.
struct RobotGroup {
  /// The model's chain. Its R_W0, p_W0, base_W, first_joint and first_component are unused: they
  /// are each robot's, below.
  Chain chain;
  /// Per robot of the group, a whole number of blocks of kLaneBlock robots.
  std::vector<std::size_t> first_joint, first_component;
  std::vector<Capsule> base_W;  ///< per robot, when chain.base
  /// Per block: the base rotation R_W0[r][c] of each lane's robot at
  /// R_W0[(block * 9 + 3 * r + c) * kLaneBlock + lane], its position at
  /// p_W0[(block * 3 + k) * kLaneBlock + lane].
  std::vector<double> R_W0, p_W0;
  /// The radius of each capsule of a robot in component order (FastChain::radii): links, the
  /// tool, the base; the walk reads the links' and the tool's, the base capsule is base_W.
  std::vector<double> radius_m;
};

/// The capsules of every robot of `group` (written to out at each robot's first_component), from
/// the cell joint vector q and sn[j] = sin(angle_j), cs[j] = cos(angle_j) of each joint's turn
/// (angle_j = axis_sign * q[j]). Only with available().
void forward_robots(const RobotGroup& group, const double* q, const double* sn, const double* cs,
                    Capsule* out);

}  // namespace capwatch::kinematics::config_lanes
