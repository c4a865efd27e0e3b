#include "capwatch/kinematics/serial_chain.hpp"

#include "capwatch/core/error.hpp"

#include <cmath>
#include <sstream>

namespace capwatch::kinematics {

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
  for (Joint& j : joints_) {
    const double n = j.axis_J.norm();
    if (!(n > 0.0) || !j.axis_J.allFinite()) {
      throw InputError(source_, 0, "joint '" + j.name + "' axis", "zero or non-finite axis");
    }
    j.axis_J /= n;
    if (j.type == JointType::continuous) {
      j.lower = -std::numeric_limits<double>::infinity();
      j.upper = std::numeric_limits<double>::infinity();
    } else if (!(j.lower <= j.upper) || !std::isfinite(j.lower) || !std::isfinite(j.upper)) {
      throw InputError(source_, 0, "joint '" + j.name + "' limits",
                       "need finite lower <= upper for a " + std::string(to_string(j.type)) +
                           " joint");
    }
    if (!(j.velocity > 0.0)) {
      throw InputError(source_, 0, "joint '" + j.name + "' velocity", "must be positive");
    }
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
  Eigen::Isometry3d X_RJ = X_RB;  // the running frame: joint i after its motion
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Joint& j = joints_[i];
    X_RJ = X_RJ * j.X_PJ;
    const Eigen::Vector3d axis_R = X_RJ.linear() * j.axis_J;
    out.p_RJ[i] = X_RJ.translation();
    out.axis_R[i] = axis_R;
    if (j.type == JointType::prismatic) {
      X_RJ.translation() += q[i] * axis_R;
    } else {
      X_RJ.linear() = X_RJ.linear() * Eigen::AngleAxisd(q[i], j.axis_J).toRotationMatrix();
    }
  }
  out.X_RF = X_RJ * X_JF_;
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

void check_joint_value(const Joint& j, double q, bool enforce_limits, const std::string& source,
                       const std::string& field) {
  if (!std::isfinite(q)) throw InputError(source, 0, field, "joint value is not finite");
  if (enforce_limits && (q < j.lower || q > j.upper)) {
    std::ostringstream msg;
    msg.precision(17);
    msg << q << " is outside the joint limits [" << j.lower << ", " << j.upper << "]"
        << (j.type == JointType::prismatic ? " m" : " rad");
    throw InputError(source, 0, field, msg.str());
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
