#include "capwatch/kinematics/cell.hpp"

#include "capwatch/core/capsule.hpp"
#include "capwatch/core/capsule_buffer.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/ini.hpp"
#include "capwatch/kinematics/sin_cos.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>

namespace capwatch::kinematics {

namespace {

std::string relative_to(const std::string& file, const std::string& path) {
  const std::filesystem::path p(path);
  if (p.is_absolute()) return path;
  return (std::filesystem::path(file).parent_path() / p).lexically_normal().string();
}

/// The file `key` names, relative to the cell file; a missing one is an error at the cell's line.
std::string named_file(const IniSectionView& s, const std::string& cell_path,
                       const std::string& key) {
  const std::string& text = s.text(key);
  const std::string path = relative_to(cell_path, text);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    const SourceRef w = s.where(key);
    throw InputError(w.source, w.line, w.field,
                     "no such file " + quoted_excerpt(text) + " (looked for " +
                         escape_nonprintable(path) + ")");
  }
  return path;
}

}  // namespace

Cell::Cell(std::string source, std::vector<CellRobot> robots)
    : source_(std::move(source)), robots_(std::move(robots)) {
  if (robots_.empty()) throw InputError(source_, 0, "[robot]", "the cell has no robot");
  if (robots_.size() > kMaxCellRobots) {
    throw InputError(source_, 0, "[robot]",
                     std::to_string(robots_.size()) + " robots (at most " +
                         std::to_string(kMaxCellRobots) + ")");
  }
  for (std::size_t r = 0; r < robots_.size(); ++r) {
    CellRobot& robot = robots_[r];
    for (std::size_t o = 0; o < r; ++o) {
      if (robots_[o].name == robot.name) {
        throw InputError(source_, 0, "[robot] name",
                         "robot name " + quoted_excerpt(robot.name) + " given twice");
      }
    }
    robot.first_joint = num_joints_;
    robot.first_component = names_.size();
    const SerialChain& chain = robot.model.chain();
    num_joints_ += chain.num_joints();
    for (const Joint& j : chain.joints()) {
      lower_.push_back(j.lower);
      upper_.push_back(j.upper);
      velocity_.push_back(j.velocity);
    }
    for (const std::string& c : robot.model.capsule_names()) {
      names_.push_back(robot.name + "." + c);
      robot_of_.push_back(r);
    }
    for (const auto& [a, b] : robot.model.adjacent_capsules()) {
      adjacent_.push_back({static_cast<std::uint32_t>(robot.first_component + a),
                           static_cast<std::uint32_t>(robot.first_component + b)});
    }
  }
  std::sort(adjacent_.begin(), adjacent_.end(), [](const PairIndex& x, const PairIndex& y) {
    return x.a != y.a ? x.a < y.a : x.b < y.b;
  });
  for (const CellRobot& robot : robots_) {
    const SerialChain& chain = robot.model.chain();
    const CapsuleSpec& spec = robot.model.capsule_spec();
    FastChain f;
    for (const Joint& j : chain.joints()) {
      FastJoint fj;
      fj.R_PJ = j.X_PJ.linear();
      fj.p_PJ = j.X_PJ.translation();
      fj.axis_J = j.axis_J;
      fj.rotates = !fj.R_PJ.isIdentity(0.0);
      fj.translates = !fj.p_PJ.isZero(0.0);
      fj.prismatic = j.type == JointType::prismatic;
      for (int k = 0; k < 3; ++k) {
        if (std::abs(j.axis_J[k]) == 1.0) {
          fj.axis_index = k;
          fj.axis_sign = j.axis_J[k];
        }
      }
      f.joints.push_back(fj);
    }
    // The same products as SerialChain::forward's first step, done once.
    const FastJoint& first = f.joints.front();
    f.R_W0 = robot.X_WB.linear();
    f.p_W0 = robot.X_WB.translation();
    f.p_W0 += f.R_W0 * first.p_PJ;
    if (first.rotates) f.R_W0 = f.R_W0 * first.R_PJ;
    f.p_JF = chain.X_JF().translation();
    f.flange_translates = !f.p_JF.isZero(0.0);
    const FastJoint& last = f.joints.back();
    // A turn about the last axis moves no capsule point when the flange lies on that axis (the
    // tool runs along the axis, which the turn keeps).
    f.skip_last_turn = !last.prismatic && last.axis_J.cross(f.p_JF).isZero(0.0);
    f.link_radius_m = spec.link_radius_m;
    f.tool = spec.tool.has_value();
    if (spec.tool) {
      f.tool_length_m = spec.tool->length_m;
      f.tool_radius_m = spec.tool->radius_m;
    }
    f.base = spec.base.has_value();
    if (spec.base) {
      f.base_W.p0_W = robot.X_WB * spec.base->p0_B;
      f.base_W.p1_W = robot.X_WB * spec.base->p1_B;
      f.base_W.radius_m = spec.base->radius_m;
    }
    fast_.push_back(std::move(f));
  }
}

Cell Cell::load(const std::string& path) {
  const IniFile file = IniFile::read(path);
  file.require_sections_in({"robot"});
  std::vector<CellRobot> robots;
  for (const IniSection& section : file.sections()) {
    if (robots.size() == kMaxCellRobots) {
      throw InputError(path, section.line, "[robot]",
                       "more than " + std::to_string(kMaxCellRobots) + " robots");
    }
    const IniSectionView s(file, section);
    s.require_keys_in({"name", "model", "capsules", "base_xyz_m", "base_rpy_rad", "base_link",
                       "tip_link"});
    const std::string& name = s.text("name");
    if (name.find_first_of(".,# \t") != std::string::npos) {
      const SourceRef w = s.where("name");
      throw InputError(w.source, w.line, w.field,
                       quoted_excerpt(name) +
                           " must not contain '.', ',', '#' or blanks (component names are "
                           "<robot>.<capsule>)");
    }
    for (const CellRobot& other : robots) {
      if (other.name == name) {
        const SourceRef w = s.where("name");
        throw InputError(w.source, w.line, w.field,
                         "robot name " + quoted_excerpt(name) + " given twice");
      }
    }
    const std::string base_link = s.has("base_link") ? s.text("base_link") : std::string{};
    const std::string tip_link = s.has("tip_link") ? s.text("tip_link") : std::string{};
    const Eigen::Vector3d xyz = s.has("base_xyz_m") ? s.vec3("base_xyz_m") : Eigen::Vector3d::Zero();
    for (int i = 0; i < 3; ++i) {  // a base outside the capsule domain of core/capsule.hpp
      const std::string why = coordinate_domain_error(xyz[i]);
      if (!why.empty()) {
        const SourceRef w = s.where("base_xyz_m");
        throw InputError(w.source, w.line, w.field + "[" + std::to_string(i) + "]", why);
      }
    }
    const Eigen::Vector3d rpy =
        s.has("base_rpy_rad") ? s.vec3("base_rpy_rad") : Eigen::Vector3d::Zero();
    const std::string model_path = named_file(s, path, "model");
    const std::string capsules_path = named_file(s, path, "capsules");
    robots.push_back(CellRobot{name,
                               RobotModel::load(model_path, capsules_path, base_link, tip_link),
                               pose_from_xyz_rpy(xyz, rpy)});
  }
  return Cell(path, std::move(robots));
}

std::optional<std::uint32_t> Cell::component_index(std::string_view name) const {
  for (std::size_t i = 0; i < names_.size(); ++i) {
    if (names_[i] == name) return static_cast<std::uint32_t>(i);
  }
  return std::nullopt;
}

bool Cell::zero_length(std::uint32_t component) const {
  const CellRobot& r = robots_[robot_of_[component]];
  const std::size_t k = component - r.first_component;
  const std::vector<bool>& zero = r.model.zero_length_links();
  return k < zero.size() && zero[k];
}

bool Cell::adjacent(std::uint32_t a, std::uint32_t b) const {
  const PairIndex p{std::min(a, b), std::max(a, b)};
  return std::find(adjacent_.begin(), adjacent_.end(), p) != adjacent_.end();
}

void Cell::check_joint_values(std::span<const double> q, bool enforce_limits,
                              const std::string& source, const std::string& field) const {
  if (q.size() != num_joints_) {
    throw InputError(source, 0, field,
                     "expected " + std::to_string(num_joints_) + " joint values for the cell, got " +
                         std::to_string(q.size()));
  }
  for (const CellRobot& robot : robots_) {
    const auto joints = robot.model.chain().joints();
    for (std::size_t i = 0; i < joints.size(); ++i) {
      const std::size_t cell_index = robot.first_joint + i;
      check_joint_value(joints[i], q[cell_index], enforce_limits, source,
                        field + "[" + std::to_string(cell_index) + "] (" + robot.name + "." +
                            joints[i].name + ")");
    }
  }
}

std::vector<std::string> Cell::robot_names() const {
  std::vector<std::string> out;
  for (const CellRobot& r : robots_) out.push_back(r.name);
  return out;
}

std::vector<std::size_t> Cell::joints_per_robot() const {
  std::vector<std::size_t> out;
  for (const CellRobot& r : robots_) out.push_back(r.model.chain().num_joints());
  return out;
}

CellState Cell::make_state() const {
  CellState s;
  for (const CellRobot& r : robots_) s.fk_.push_back(r.model.chain().make_result());
  return s;
}

void Cell::capsules_W(std::span<const double> q, CellState&, std::span<Capsule> out) const {
  // Robots in groups whose joints fit one chunk: the sines and cosines of a group's joint angles in
  // one sin_cos() call (vector lanes), then each robot's walk along its chain.
  // A robot's joints always fit a chunk; the count is padded to whole vectors of 8 (angles 0), so
  // that sin_cos() runs no scalar remainder.
  constexpr std::size_t kChunk = kMaxChainJoints;
  constexpr std::size_t kSize = CapsuleBuffer::padded_size(kChunk);
  std::array<double, kSize> angle, sn, cs;  // not zeroed: every entry used is written
  std::size_t first = 0;
  while (first < robots_.size()) {
    std::size_t end = first, count = 0;
    while (end < robots_.size() && count + fast_[end].joints.size() <= kChunk) {
      const FastChain& f = fast_[end];
      const double* qr = q.data() + robots_[end].first_joint;
      // Only the turns about a coordinate axis use the chunk; the other entries are ignored.
      for (std::size_t i = 0; i < f.joints.size(); ++i) {
        const FastJoint& j = f.joints[i];
        angle[count + i] = j.axis_index >= 0 && !j.prismatic ? j.axis_sign * qr[i] : 0.0;
      }
      count += f.joints.size();
      ++end;
    }
    const std::size_t padded = CapsuleBuffer::padded_size(count);  // whole vectors of 8
    std::fill(angle.begin() + static_cast<std::ptrdiff_t>(count),
              angle.begin() + static_cast<std::ptrdiff_t>(padded), 0.0);
    sin_cos(std::span<const double>(angle.data(), padded), std::span<double>(sn.data(), padded),
            std::span<double>(cs.data(), padded));
    std::size_t offset = 0;
    for (std::size_t r = first; r < end; ++r) {
      chain_capsules(r, q.data() + robots_[r].first_joint, sn.data() + offset, cs.data() + offset,
                     out.data() + robots_[r].first_component);
      offset += fast_[r].joints.size();
    }
    first = end;
  }
}

void Cell::chain_capsules(std::size_t r, const double* qr, const double* sn, const double* cs,
                          Capsule* c) const {
  const FastChain& f = fast_[r];
  const std::size_t n = f.joints.size();
  // The running frame, joint i after its motion (as in SerialChain::forward, same products).
  Eigen::Matrix3d R = f.R_W0;
  Eigen::Vector3d p = f.p_W0;
  Eigen::Vector3d axis_W = Eigen::Vector3d::UnitZ();
  for (std::size_t i = 0; i < n; ++i) {
    const FastJoint& j = f.joints[i];
    if (i > 0) {
      if (j.translates) p += R * j.p_PJ;
      if (j.rotates) R = R * j.R_PJ;
    }
    axis_W = j.axis_index >= 0 ? Eigen::Vector3d(j.axis_sign * R.col(j.axis_index))
                               : Eigen::Vector3d(R * j.axis_J);
    c[i].p0_W = p;
    if (i > 0) c[i - 1].p1_W = p;
    c[i].radius_m = f.link_radius_m[i];
    if (j.prismatic) {
      p += qr[i] * axis_W;
    } else if (i + 1 == n && f.skip_last_turn) {
      break;
    } else if (j.axis_index >= 0) {
      const int u = (j.axis_index + 1) % 3, v = (j.axis_index + 2) % 3;
      const Eigen::Vector3d a = R.col(u), b = R.col(v);
      R.col(u) = cs[i] * a + sn[i] * b;
      R.col(v) = cs[i] * b - sn[i] * a;
    } else {
      R = R * Eigen::AngleAxisd(qr[i], j.axis_J).toRotationMatrix();
    }
  }
  const Eigen::Vector3d p_flange = f.flange_translates ? Eigen::Vector3d(p + R * f.p_JF) : p;
  c[n - 1].p1_W = p_flange;
  std::size_t next = n;
  if (f.tool) {
    c[next].p0_W = p_flange;
    c[next].p1_W = p_flange + f.tool_length_m * axis_W;
    c[next].radius_m = f.tool_radius_m;
    ++next;
  }
  if (f.base) c[next] = f.base_W;
}

void Cell::capsules_W_generic(std::span<const double> q, CellState& state,
                              std::span<Capsule> out) const {
  for (std::size_t r = 0; r < robots_.size(); ++r) {
    const CellRobot& robot = robots_[r];
    const std::size_t n = robot.model.chain().num_joints();
    robot.model.chain().forward(q.subspan(robot.first_joint, n), robot.X_WB, state.fk_[r]);
    robot.model.capsules(state.fk_[r],
                         out.subspan(robot.first_component, robot.model.num_capsules()));
  }
}

}  // namespace capwatch::kinematics
