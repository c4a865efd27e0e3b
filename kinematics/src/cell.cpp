#include "capwatch/kinematics/cell.hpp"

#include "capwatch/core/capsule.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/ini.hpp"

#include <algorithm>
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

void Cell::capsules_W(std::span<const double> q, CellState& state, std::span<Capsule> out) const {
  for (std::size_t r = 0; r < robots_.size(); ++r) {
    const CellRobot& robot = robots_[r];
    const std::size_t n = robot.model.chain().num_joints();
    robot.model.chain().forward(q.subspan(robot.first_joint, n), robot.X_WB, state.fk_[r]);
    robot.model.capsules(state.fk_[r],
                         out.subspan(robot.first_component, robot.model.num_capsules()));
  }
}

}  // namespace capwatch::kinematics
