// DH INI models (README "Robot models").
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/ini.hpp"
#include "capwatch/core/limits.hpp"
#include "capwatch/kinematics/model_loading.hpp"
#include "capwatch/kinematics/serial_chain.hpp"

#include <cmath>
#include <utility>

namespace capwatch::kinematics {

namespace {

Eigen::Isometry3d rot_x(double a) {
  return Eigen::Isometry3d(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()));
}
Eigen::Isometry3d rot_z(double a) {
  return Eigen::Isometry3d(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()));
}
Eigen::Isometry3d trans(double x, double y, double z) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

struct DhRow {
  double a_m, alpha_rad, d_m, theta_rad;
};

Joint read_joint(const IniSectionView& s, std::size_t index, DhRow& row) {
  Joint j;
  j.name = s.has("name") ? s.text("name") : "joint" + std::to_string(index + 1);
  const std::string& type = s.text("type");
  if (type == "revolute") {
    j.type = JointType::revolute;
    s.require_keys_in({"name", "type", "a_m", "alpha_rad", "d_m", "theta_rad", "lower_rad",
                       "upper_rad", "velocity_rad_s"});
    j.lower = s.number("lower_rad");
    j.upper = s.number("upper_rad");
    j.velocity = s.number("velocity_rad_s");
  } else if (type == "continuous") {
    j.type = JointType::continuous;
    s.require_keys_in({"name", "type", "a_m", "alpha_rad", "d_m", "theta_rad", "velocity_rad_s"});
    j.velocity = s.number("velocity_rad_s");
  } else if (type == "prismatic") {
    j.type = JointType::prismatic;
    s.require_keys_in({"name", "type", "a_m", "alpha_rad", "d_m", "theta_rad", "lower_m", "upper_m",
                       "velocity_m_s"});
    j.lower = s.number("lower_m");
    j.upper = s.number("upper_m");
    j.velocity = s.number("velocity_m_s");
  } else {
    const SourceRef w = s.where("type");
    throw InputError(w.source, w.line, w.field,
                     "'" + type + "' is not one of revolute, continuous, prismatic");
  }
  check_joint_limits_in_range(j, s.where("lower_rad"), s.where("upper_rad"));
  if (j.type != JointType::continuous && !(j.lower < j.upper)) {
    const SourceRef w = s.where(j.type == JointType::prismatic ? "upper_m" : "upper_rad");
    throw InputError(w.source, w.line, w.field, "upper limit must be above the lower limit");
  }
  if (!(j.velocity > 0.0)) {
    const SourceRef w = s.where(j.type == JointType::prismatic ? "velocity_m_s" : "velocity_rad_s");
    throw InputError(w.source, w.line, w.field, "velocity limit must be positive");
  }
  row = {s.number("a_m"), s.number("alpha_rad"), s.number("d_m"), s.number("theta_rad")};
  // The row's fixed angles: 90 given in degrees was read as 90 rad, a silently different robot.
  check_limit(row.alpha_rad, limits::model_angle, s.where("alpha_rad"));
  check_limit(row.theta_rad, limits::model_angle, s.where("theta_rad"));
  // The row's offset, a along x and d along z: checked here, at the row's own lines, because the
  // chain sees it as the origin of the next joint (or the flange) in the standard convention and
  // would name that instead.
  for (const auto& [key, v] : {std::pair<const char*, double>{"a_m", row.a_m}, {"d_m", row.d_m}}) {
    if (!(std::abs(v) <= kMaxJointOffset_m)) {
      const SourceRef w = s.where(key);
      throw InputError(w.source, w.line, w.field,
                       format_double(v) + " m is beyond the largest joint offset, " +
                           format_double(kMaxJointOffset_m) + " m (kMaxJointOffset_m)");
    }
  }
  const double offset_m = std::hypot(row.a_m, row.d_m);
  if (!(offset_m <= kMaxJointOffset_m)) {
    const SourceRef w = s.where("d_m");
    throw InputError(w.source, w.line, w.field,
                     "with a_m, an offset of " + format_double(offset_m) +
                         " m, beyond the largest joint offset, " +
                         format_double(kMaxJointOffset_m) + " m (kMaxJointOffset_m)");
  }
  return j;
}

}  // namespace

SerialChain load_dh_chain(const std::string& path) {
  const IniFile file = IniFile::read(path);
  file.require_sections_in({"robot", "joint", "flange"});
  const IniSection* robot = nullptr;
  const IniSection* flange = nullptr;
  std::vector<const IniSection*> joint_sections;
  for (const IniSection& s : file.sections()) {
    const IniSection** single = s.name == "robot" ? &robot : s.name == "flange" ? &flange : nullptr;
    if (single == nullptr) {
      joint_sections.push_back(&s);
    } else if (*single != nullptr) {
      throw InputError(path, s.line, "[" + s.name + "]", "section given twice");
    } else {
      *single = &s;
    }
  }
  if (robot == nullptr) throw InputError(path, 0, "[robot]", "missing section");
  const IniSectionView robot_view(file, *robot);
  robot_view.require_keys_in({"name", "convention"});
  const std::string& convention_text = robot_view.text("convention");
  DhConvention convention;
  if (convention_text == "standard") {
    convention = DhConvention::standard;
  } else if (convention_text == "modified") {
    convention = DhConvention::modified;
  } else {
    const SourceRef w = robot_view.where("convention");
    throw InputError(w.source, w.line, w.field,
                     "'" + convention_text + "' is not one of standard, modified");
  }
  if (joint_sections.empty()) throw InputError(path, 0, "[joint]", "the model has no joint");

  Eigen::Isometry3d X_flange = Eigen::Isometry3d::Identity();
  if (flange != nullptr) {
    const IniSectionView v(file, *flange);
    v.require_keys_in({"xyz_m", "rpy_rad"});
    X_flange = pose_from_xyz_rpy(v.has("xyz_m") ? v.vec3("xyz_m") : Eigen::Vector3d::Zero(),
                                 v.has("rpy_rad") ? v.vec3("rpy_rad") : Eigen::Vector3d::Zero());
  }

  std::vector<Joint> joints;
  // Standard DH: the terms of row i act after joint i's rotation about z_{i-1} (theta and d commute
  // with it), so they become the parent-to-joint pose of joint i+1, and of the flange after the last.
  Eigen::Isometry3d after_previous = Eigen::Isometry3d::Identity();
  for (std::size_t i = 0; i < joint_sections.size(); ++i) {
    DhRow row{};
    const IniSectionView view(file, *joint_sections[i]);
    Joint j = read_joint(view, i, row);
    for (const Joint& earlier : joints) {
      if (earlier.name == j.name) {  // names a trajectory's columns and a cell's components
        const SourceRef w = view.has("name") ? view.where("name")
                                             : SourceRef{path, joint_sections[i]->line, "[joint]"};
        throw InputError(w.source, w.line, w.field,
                         "joint name " + quoted_excerpt(j.name) + " given twice");
      }
    }
    j.axis_J = Eigen::Vector3d::UnitZ();
    if (convention == DhConvention::standard) {
      j.X_PJ = after_previous;
      after_previous = rot_z(row.theta_rad) * trans(0, 0, row.d_m) * trans(row.a_m, 0, 0) *
                       rot_x(row.alpha_rad);
    } else {
      j.X_PJ = rot_x(row.alpha_rad) * trans(row.a_m, 0, 0) * rot_z(row.theta_rad) *
               trans(0, 0, row.d_m);
    }
    joints.push_back(std::move(j));
  }
  const Eigen::Isometry3d X_JF =
      convention == DhConvention::standard ? after_previous * X_flange : X_flange;
  return SerialChain(path, std::move(joints), X_JF);
}

}  // namespace capwatch::kinematics
