#include "capwatch/kinematics/serial_chain.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/limits.hpp"

#include <cmath>
#include <sstream>

namespace capwatch::kinematics {

namespace {

/// A pose between consecutive joints must be finite and its offset at most kMaxJointOffset_m.
void check_offset(const std::string& source, const std::string& field, const Eigen::Isometry3d& X) {
  if (!X.matrix().allFinite()) throw InputError(source, 0, field, "pose is not finite");
  // hypot: the plain norm overflows to inf for a component of 1e308, a finite offset.
  const Eigen::Vector3d& t = X.translation();
  const double offset_m = std::hypot(t.x(), t.y(), t.z());
  if (!(offset_m <= kMaxJointOffset_m)) {
    throw InputError(source, 0, field,
                     "offset of " + format_double(offset_m) + " m (at most " +
                         format_double(kMaxJointOffset_m) + " m between joints)");
  }
}

}  // namespace

const char* to_string(JointType t) {
  switch (t) {
    case JointType::revolute: return "revolute";
    case JointType::continuous: return "continuous";
    case JointType::prismatic: return "prismatic";
  }
  return "unknown";
}

SerialChain::SerialChain(std::string source, std::vector<Joint> joints,
                         const Eigen::Isometry3d& X_JF)
    : source_(std::move(source)), joints_(std::move(joints)), X_JF_(X_JF) {
  if (joints_.empty()) throw InputError(source_, 0, "joints", "the chain has no movable joint");
  if (joints_.size() > kMaxChainJoints) {
    throw InputError(source_, 0, "joints",
                     std::to_string(joints_.size()) + " movable joints (at most " +
                         std::to_string(kMaxChainJoints) + ")");
  }
  check_offset(source_, "flange", X_JF_);
  for (Joint& j : joints_) {
    const double n = j.axis_J.norm();
    if (!(n > 0.0) || !j.axis_J.allFinite()) {
      throw InputError(source_, 0, "joint '" + j.name + "' axis", "zero or non-finite axis");
    }
    j.axis_J /= n;
    if (j.type == JointType::continuous) {
      j.lower = -std::numeric_limits<double>::infinity();
      j.upper = std::numeric_limits<double>::infinity();
    } else if (!(j.lower < j.upper) || !std::isfinite(j.lower) || !std::isfinite(j.upper)) {
      throw InputError(source_, 0, "joint '" + j.name + "' limits",
                       "need finite lower < upper for a " + std::string(to_string(j.type)) +
                           " joint");
    } else {
      const SourceRef where{source_, 0, "joint '" + j.name + "' limits"};
      check_joint_limits_in_range(j, where, where);
    }
    check_offset(source_, "joint '" + j.name + "' origin", j.X_PJ);
    if (!(j.velocity > 0.0)) {
      throw InputError(source_, 0, "joint '" + j.name + "' velocity", "must be positive");
    }
    Step step;
    step.R_PJ = j.X_PJ.linear();
    step.p_PJ = j.X_PJ.translation();
    step.rotates = !step.R_PJ.isIdentity(0.0);
    for (int k = 0; k < 3; ++k) {
      if (std::abs(j.axis_J[k]) == 1.0) {
        step.axis_index = k;
        step.axis_sign = j.axis_J[k];
      }
    }
    steps_.push_back(step);
  }
}

FkResult SerialChain::make_result() const {
  FkResult r;
  r.p_RJ.assign(joints_.size(), Eigen::Vector3d::Zero());
  r.axis_R.assign(joints_.size(), Eigen::Vector3d::UnitZ());
  return r;
}

void SerialChain::forward(std::span<const double> q, const Eigen::Isometry3d& X_RB,
                          FkResult& out) const {
  out.X_RB = X_RB;
  // The running frame, joint i after its motion, as rotation R_RJ and origin p_RJ.
  Eigen::Matrix3d R_RJ = X_RB.linear();
  Eigen::Vector3d p_RJ = X_RB.translation();
  for (std::size_t i = 0; i < steps_.size(); ++i) {
    const Step& s = steps_[i];
    p_RJ += R_RJ * s.p_PJ;
    if (s.rotates) R_RJ = R_RJ * s.R_PJ;
    const Eigen::Vector3d axis_R =
        s.axis_index >= 0 ? Eigen::Vector3d(s.axis_sign * R_RJ.col(s.axis_index))
                          : Eigen::Vector3d(R_RJ * joints_[i].axis_J);
    out.p_RJ[i] = p_RJ;
    out.axis_R[i] = axis_R;
    if (joints_[i].type == JointType::prismatic) {
      p_RJ += q[i] * axis_R;
    } else if (s.axis_index >= 0) {
      // R Rk(q) for a coordinate axis k only mixes the two other columns.
      const double angle = s.axis_sign * q[i];
      const double c = std::cos(angle), sn = std::sin(angle);
      const int u = (s.axis_index + 1) % 3, v = (s.axis_index + 2) % 3;
      const Eigen::Vector3d a = R_RJ.col(u), b = R_RJ.col(v);
      R_RJ.col(u) = c * a + sn * b;
      R_RJ.col(v) = c * b - sn * a;
    } else {
      R_RJ = R_RJ * Eigen::AngleAxisd(q[i], joints_[i].axis_J).toRotationMatrix();
    }
  }
  out.X_RF.linear() = R_RJ * X_JF_.linear();
  out.X_RF.translation() = p_RJ + R_RJ * X_JF_.translation();
}

void SerialChain::check_joint_values(std::span<const double> q, bool enforce_limits,
                                     const std::string& source, const std::string& field) const {
  if (q.size() != joints_.size()) {
    throw InputError(source, 0, field,
                     "expected " + std::to_string(joints_.size()) + " joint values, got " +
                         std::to_string(q.size()));
  }
  for (std::size_t i = 0; i < q.size(); ++i) {
    check_joint_value(joints_[i], q[i], enforce_limits, source,
                      field + "[" + std::to_string(i) + "] (" + joints_[i].name + ")");
  }
}

void check_joint_limits_in_range(const Joint& j, const SourceRef& lower, const SourceRef& upper) {
  if (j.type != JointType::revolute) return;
  check_limit(j.lower, limits::joint_angle, lower);
  check_limit(j.upper, limits::joint_angle, upper);
}

std::pair<double, double> joint_value_range(const Joint& j) {
  if (j.type == JointType::prismatic) return {j.lower, j.upper};
  return {std::max(j.lower, limits::joint_angle.min), std::min(j.upper, limits::joint_angle.max)};
}

void check_joint_value(const Joint& j, double q, bool enforce_limits, const std::string& source,
                       const std::string& field, long line) {
  if (!std::isfinite(q)) throw InputError(source, line, field, "joint value is not finite");
  if (enforce_limits && (q < j.lower || q > j.upper)) {
    std::ostringstream msg;
    msg.precision(17);
    msg << q << " is outside the joint limits [" << j.lower << ", " << j.upper << "]"
        << (j.type == JointType::prismatic ? " m" : " rad");
    throw InputError(source, line, field, msg.str());
  }
  // Held to joint_value_range whether or not the joint's own limits are (a continuous joint has
  // none): beyond it, the value is outside the limit joint_angle, which names itself.
  const auto [lo, hi] = joint_value_range(j);
  if (j.type != JointType::prismatic && (q < lo || q > hi)) {
    check_limit(q, limits::joint_angle, {source, line, field});
  }
}

Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy_rad) {
  return (Eigen::AngleAxisd(rpy_rad.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy_rad.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy_rad.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Isometry3d pose_from_xyz_rpy(const Eigen::Vector3d& xyz_m, const Eigen::Vector3d& rpy_rad) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = rotation_from_rpy(rpy_rad);
  X.translation() = xyz_m;
  return X;
}

}  // namespace capwatch::kinematics
