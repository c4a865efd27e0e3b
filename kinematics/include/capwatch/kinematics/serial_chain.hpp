#pragma once
// A serial chain of revolute, continuous and prismatic joints, and its forward kinematics. Standard
// DH, modified DH and URDF models all load into this one form, so that FK, capsule chains, limits
// and the tests that compare the conventions share one code path.

#include "capwatch/core/parse.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <limits>
#include <numbers>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace capwatch::kinematics {

/// The longest offset between consecutive joint origins (or the last joint and the flange) a model
/// may have: far beyond any robot link, and a guard against a unit error or an absurd number that
/// would make every distance meaningless.
inline constexpr double kMaxJointOffset_m = 1000.0;
/// The most movable joints a chain may have: far beyond any manipulator, and a bound on the
/// components (and pairs) a cell built from it has.
inline constexpr std::size_t kMaxChainJoints = 64;

enum class JointType {
  revolute,    ///< rotation about the axis, position limits enforced
  continuous,  ///< rotation about the axis, no position limits
  prismatic,   ///< translation along the axis, position limits enforced
};
const char* to_string(JointType t);

/// One movable joint. The joint frame J is where the joint axis passes through the joint origin.
struct Joint {
  std::string name;
  JointType type = JointType::revolute;
  /// Pose of J in P, where P is the previous joint's frame after its motion (the robot base frame B
  /// for the first joint). Fixed joints and constant DH terms are folded in here.
  Eigen::Isometry3d X_PJ = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis_J = Eigen::Vector3d::UnitZ();  ///< unit axis, in J
  /// Position limits: rad (revolute), m (prismatic); +-infinity for continuous joints.
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
  /// Velocity limit: rad/s (revolute, continuous), m/s (prismatic); +infinity when the model has none.
  double velocity = std::numeric_limits<double>::infinity();
};

/// The range a value of joint j may take, which every check of a sample holds to (the watchdog's
/// samples, the service's states, check_joint_value): its limits, and for a revolute or
/// continuous joint at most the limit joint_angle (a continuous joint has no limits of its own,
/// and sin(1e300) is no pose).
std::pair<double, double> joint_value_range(const Joint& j);

/// Throws InputError at `lower` or `upper` when j is revolute and that limit lies outside the
/// limit joint_angle: the one rule of a revolute joint's limits, which each model reader applies
/// at the limit's own line and SerialChain again (without a line) for a chain built in code.
void check_joint_limits_in_range(const Joint& j, const SourceRef& lower, const SourceRef& upper);

/// The range a joint's values are drawn from when configurations are sampled (candidates, the
/// experiment's random configurations, the trajectory generator): its limits, and one turn
/// [-pi, pi] for a continuous joint (infinite limits), which covers every pose.
inline double sampling_lower(double lower) {
  return std::isfinite(lower) ? lower : -std::numbers::pi;
}
inline double sampling_upper(double upper) {
  return std::isfinite(upper) ? upper : std::numbers::pi;
}

/// Output of SerialChain::forward, sized once by SerialChain::make_result so that a call allocates
/// nothing. R is the frame the caller asked for: the base frame B (X_RB = identity) or the world W.
struct FkResult {
  Eigen::Isometry3d X_RB = Eigen::Isometry3d::Identity();  ///< the robot base in R
  std::vector<Eigen::Vector3d> p_RJ;                      ///< joint origins in R, chain order
  std::vector<Eigen::Vector3d> axis_R;                    ///< unit joint axes in R
  Eigen::Isometry3d X_RF = Eigen::Isometry3d::Identity();  ///< flange pose in R
};

class SerialChain {
 public:
  /// source: the model file, for error messages. X_JF: the flange in the last joint's frame after
  /// its motion. Throws InputError for an empty chain, more than kMaxChainJoints joints, a zero axis, limits without lower < upper, a
  /// non-finite pose or an offset beyond kMaxJointOffset_m.
  SerialChain(std::string source, std::vector<Joint> joints, const Eigen::Isometry3d& X_JF);

  const std::string& source() const { return source_; }
  std::size_t num_joints() const { return joints_.size(); }
  std::span<const Joint> joints() const { return joints_; }
  const Eigen::Isometry3d& X_JF() const { return X_JF_; }

  FkResult make_result() const;

  /// Forward kinematics for q (num_joints() values; rad or m) with the base at X_RB. out must come
  /// from make_result(). No checks and no allocation: validate q with check_joint_values first.
  void forward(std::span<const double> q, const Eigen::Isometry3d& X_RB, FkResult& out) const;
  void forward(std::span<const double> q, FkResult& out) const {
    forward(q, Eigen::Isometry3d::Identity(), out);
  }

  /// Throws InputError when q has the wrong size, a non-finite value or (enforce_limits) a value
  /// outside a joint's limits. The field is "<field>[i] (<joint name>)"; source names the input.
  void check_joint_values(std::span<const double> q, bool enforce_limits, const std::string& source,
                          const std::string& field) const;

 private:
  // The joints precomputed for forward(): most URDF origins have no rotation and most axes are a
  // coordinate axis, and skipping the general products for those halves the cost of a call.
  struct Step {
    Eigen::Matrix3d R_PJ;
    Eigen::Vector3d p_PJ;
    bool rotates = true;  // R_PJ is not the identity
    int axis_index = -1;  // 0, 1, 2 when axis_J is +-x, +-y, +-z; -1 for a general axis
    double axis_sign = 1.0;
  };

  std::string source_;
  std::vector<Joint> joints_;
  Eigen::Isometry3d X_JF_;
  std::vector<Step> steps_;
};

/// Throws InputError(source, line, field) when q is not finite or, when enforce_limits, outside
/// j's limits (line 0: none).
void check_joint_value(const Joint& j, double q, bool enforce_limits, const std::string& source,
                       const std::string& field, long line = 0);

/// Rotation from roll-pitch-yaw about fixed x, y, z (URDF's convention): R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy_rad);
Eigen::Isometry3d pose_from_xyz_rpy(const Eigen::Vector3d& xyz_m, const Eigen::Vector3d& rpy_rad);

}  // namespace capwatch::kinematics
