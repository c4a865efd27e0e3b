#include "capwatch/kinematics/cell.hpp"

#include "capwatch/core/capsule.hpp"
#include "capwatch/core/capsule_buffer.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/core/io/ini.hpp"
#include "capwatch/core/limits.hpp"
#include "capwatch/kinematics/sin_cos.hpp"

#include "config_lanes.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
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
  if (const auto problem = input_file_problem(path)) {
    // A folder or a device is named at the cell's line too, not by the reader (which named only
    // the path: "/dev/zero: is not a regular file").
    const SourceRef w = s.where(key);
    throw InputError(w.source, w.line, w.field,
                     problem->missing
                         ? "no such file " + quoted_excerpt(text) + " (looked for " +
                               escape_nonprintable(path) + ")"
                         : quoted_excerpt(text) + " " + problem->text);
  }
  return path;
}

// Bit for bit (so that -0 and +0, which == calls equal, are told apart: a walk of one robot's
// values for another must give that robot's bits).
bool same_bits(const double* x, const double* y, std::size_t n) {
  return n == 0 || std::memcmp(x, y, n * sizeof(double)) == 0;
}
bool same_bits(double x, double y) { return same_bits(&x, &y, 1); }
template <int kRows, int kCols>
bool same_bits(const Eigen::Matrix<double, kRows, kCols>& x,
               const Eigen::Matrix<double, kRows, kCols>& y) {
  return same_bits(x.data(), y.data(), static_cast<std::size_t>(kRows * kCols));
}
bool same_bits(const std::vector<double>& x, const std::vector<double>& y) {
  return x.size() == y.size() && same_bits(x.data(), y.data(), x.size());
}

// Whether two robots walk the same chain (everything but the base pose and the base capsule),
// bit for bit.
bool same_walk(const auto& a, const auto& b) {
  if (a.joints.size() != b.joints.size()) return false;
  for (std::size_t i = 0; i < a.joints.size(); ++i) {
    const auto &x = a.joints[i], &y = b.joints[i];
    if (!same_bits(x.R_PJ, y.R_PJ) || !same_bits(x.p_PJ, y.p_PJ) ||
        !same_bits(x.axis_J, y.axis_J) || x.rotates != y.rotates ||
        x.translates != y.translates || x.prismatic != y.prismatic ||
        x.axis_index != y.axis_index || !same_bits(x.axis_sign, y.axis_sign)) {
      return false;
    }
  }
  return same_bits(a.p_JF, b.p_JF) && a.flange_translates == b.flange_translates &&
         a.skip_last_turn == b.skip_last_turn &&
         same_bits(a.last_link_extension_m, b.last_link_extension_m) &&
         same_bits(a.link_radius_m, b.link_radius_m) && a.tool == b.tool &&
         same_bits(a.tool_length_m, b.tool_length_m) &&
         same_bits(a.tool_radius_m, b.tool_radius_m) && a.base == b.base;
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
      const auto [lo, hi] = joint_value_range(j);
      value_lower_.push_back(lo);
      value_upper_.push_back(hi);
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
    f.last_link_extension_m = spec.last_link_extension_m;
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
    for (const FastJoint& j : f.joints) {
      turn_sign_.push_back(j.axis_index >= 0 && !j.prismatic ? j.axis_sign : 0.0);
    }
    // Every capsule point lies within `reach` of the world origin in every configuration inside
    // the limits: rotations keep lengths, so the base's position, the chain's fixed offsets, the
    // prismatic joints' travel, the flange, the last link's extension and the tool add up to a
    // bound (and a coordinate is at most the distance).
    double reach = f.p_W0.norm() + f.p_JF.norm() + std::abs(f.last_link_extension_m) +
                   f.tool_length_m;
    for (std::size_t k = 0; k < f.joints.size(); ++k) {
      if (k > 0) reach += f.joints[k].p_PJ.norm();
      if (f.joints[k].prismatic) {
        const std::size_t j = robot.first_joint + k;
        reach += std::max(std::abs(lower_[j]), std::abs(upper_[j]));
      }
    }
    reach_m_.push_back(reach);
    if (!(reach <= kMaxCoordinate_m) || (f.base && !is_valid(f.base_W))) {
      capsules_stay_in_domain_ = false;
    }
    fast_.push_back(std::move(f));
  }
  // Robots that share their walk (same_walk) form a model. Of a model the lanes can walk, whole
  // blocks of kLaneBlock robots go side by side in SIMD lanes; fewer robots walk faster without
  // them (the lanes' gathering and scattering cost more than they save for two robots; see
  // docs/design.md). The others walk two by two (one loop advances both, so that their dependent
  // products overlap), an odd one alone.
  struct Model {
    bool lanes = false;
    config_lanes::Chain chain;  // the lane chain its robots share, when lanes
    std::vector<std::size_t> members;
  };
  std::vector<Model> models;
  for (std::size_t r = 0; r < robots_.size(); ++r) {
    const auto same = std::find_if(models.begin(), models.end(), [&](const Model& m) {
      return same_walk(fast_[m.members.front()], fast_[r]);
    });
    if (same != models.end()) {
      same->members.push_back(r);
      continue;
    }
    Model m;
    m.lanes = config_lanes::available() && lane_chain(r, m.chain);
    m.members = {r};
    models.push_back(std::move(m));
  }
  auto groups = std::make_shared<std::vector<config_lanes::RobotGroup>>();
  constexpr std::size_t kBlock = config_lanes::kLaneBlock;
  for (Model& model : models) {
    std::vector<std::size_t>& members = model.members;
    const std::size_t in_blocks = model.lanes ? members.size() / kBlock * kBlock : 0;
    for (std::size_t k = in_blocks; k + 1 < members.size(); k += 2) {
      walked_in_twos_.push_back({members[k], members[k + 1]});
    }
    if ((members.size() - in_blocks) % 2 == 1) walked_one_by_one_.push_back(members.back());
    if (in_blocks == 0) continue;
    members.resize(in_blocks);
    config_lanes::RobotGroup g;
    g.chain = std::move(model.chain);
    const std::size_t blocks = in_blocks / kBlock;
    g.R_W0.assign(blocks * 9 * kBlock, 0.0);
    g.p_W0.assign(blocks * 3 * kBlock, 0.0);
    for (std::size_t m = 0; m < in_blocks; ++m) {
      const std::size_t r = members[m];
      const std::size_t block = m / kBlock, lane = m % kBlock;
      for (int i = 0; i < 3; ++i) {
        for (int k = 0; k < 3; ++k) {
          g.R_W0[(block * 9 + 3 * i + k) * kBlock + lane] = fast_[r].R_W0(i, k);
        }
        g.p_W0[(block * 3 + i) * kBlock + lane] = fast_[r].p_W0[i];
      }
    }
    for (const std::size_t r : members) {
      g.first_joint.push_back(robots_[r].first_joint);
      g.first_component.push_back(robots_[r].first_component);
      g.base_W.push_back(fast_[r].base_W);
    }
    g.radius_m = fast_[members.front()].radii();  // the base's, last, goes unread (base_W)
    groups->push_back(std::move(g));
  }
  if (!groups->empty()) robot_lanes_ = std::move(groups);
}

bool Cell::lane_chain(std::size_t r, config_lanes::Chain& c) const {
  const FastChain& f = fast_[r];
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) c.R_W0[i][k] = f.R_W0(i, k);
    c.p_W0[i] = f.p_W0[i];
    c.p_JF[i] = f.p_JF[i];
  }
  c.joints.clear();
  for (const FastJoint& fj : f.joints) {
    if (fj.axis_index < 0) return false;  // a general axis: the scalar walk only
    config_lanes::Joint j;
    for (int i = 0; i < 3; ++i) {
      for (int k = 0; k < 3; ++k) j.R_PJ[i][k] = fj.R_PJ(i, k);
      j.p_PJ[i] = fj.p_PJ[i];
    }
    j.rotates = fj.rotates;
    j.translates = fj.translates;
    j.prismatic = fj.prismatic;
    j.axis_index = fj.axis_index;
    j.axis_sign = fj.axis_sign;
    c.joints.push_back(j);
  }
  c.flange_translates = f.flange_translates;
  c.skip_last_turn = f.skip_last_turn;
  c.last_link_extension_m = f.last_link_extension_m;
  c.tool = f.tool;
  c.tool_length_m = f.tool_length_m;
  c.base = f.base;
  c.base_W = f.base_W;
  c.first_joint = robots_[r].first_joint;
  c.first_component = robots_[r].first_component;
  return true;
}

Cell Cell::load(const std::string& path) {
  const IniFile file = IniFile::read(path);
  file.require_sections_in({"robot"});
  std::vector<CellRobot> robots;
  // Each file's contents as the cell is read, not later: a run that takes hours names the files
  // it was computed from even when they are edited meanwhile.
  std::vector<CellInput> inputs{{std::filesystem::path(path).filename().string(), path,
                                 fingerprint(read_text_file(path))}};
  const auto read_from = [&inputs](const std::string& name, const std::string& file_path) {
    const bool listed = std::any_of(inputs.begin(), inputs.end(),
                                    [&](const CellInput& i) { return i.name == name; });
    if (!listed) inputs.push_back({name, file_path, fingerprint(read_text_file(file_path))});
  };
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
    // A robot's name is on every protocol line, CSV header and log line of it: printable ASCII, so
    // that no control or direction-changing character can hide or reorder what those lines say.
    if (!std::all_of(name.begin(), name.end(), [](char c) { return c > 0x20 && c < 0x7f; })) {
      const SourceRef w = s.where("name");
      throw InputError(w.source, w.line, w.field,
                       quoted_excerpt(name) + " must be printable ASCII");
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
    const std::string model_path = named_file(s, path, "model");
    const std::string capsules_path = named_file(s, path, "capsules");
    // Required: a robot left at the origin by a forgotten key would share its base with another.
    const Eigen::Vector3d xyz = s.vec3("base_xyz_m");
    for (int i = 0; i < 3; ++i) {  // a base outside the capsule domain of core/capsule.hpp
      const std::string why = coordinate_domain_error(xyz[i]);
      if (!why.empty()) {
        const SourceRef w = s.where("base_xyz_m");
        throw InputError(w.source, w.line, w.field + "[" + std::to_string(i) + "]", why);
      }
    }
    const Eigen::Vector3d rpy =
        s.has("base_rpy_rad") ? s.vec3("base_rpy_rad") : Eigen::Vector3d::Zero();
    for (int i = 0; i < 3; ++i) {
      const SourceRef w = s.where("base_rpy_rad");
      check_limit(rpy[i], limits::base_angle, {w.source, w.line, w.field + "[" + std::to_string(i) + "]"});
    }
    robots.push_back(CellRobot{name,
                               RobotModel::load(model_path, capsules_path, base_link, tip_link),
                               pose_from_xyz_rpy(xyz, rpy)});
    read_from(s.text("model"), model_path);
    read_from(s.text("capsules"), capsules_path);
  }
  Cell cell(path, std::move(robots));
  cell.inputs_ = std::move(inputs);
  return cell;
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
                              const std::string& source, const std::string& field,
                              long line) const {
  if (q.size() != num_joints_) {
    throw InputError(source, line, field,
                     "expected " + std::to_string(num_joints_) + " joint values for the cell, got " +
                         std::to_string(q.size()));
  }
  for (const CellRobot& robot : robots_) {
    const auto joints = robot.model.chain().joints();
    for (std::size_t i = 0; i < joints.size(); ++i) {
      const std::size_t cell_index = robot.first_joint + i;
      check_joint_value(joints[i], q[cell_index], enforce_limits, source,
                        field + "[" + std::to_string(cell_index) + "] (" + robot.name + "." +
                            joints[i].name + ")",
                        line);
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
  const std::size_t padded = CapsuleBuffer::padded_size(num_joints_);
  s.angle_.assign(padded, 0.0);
  s.sn_.assign(padded, 0.0);
  s.cs_.assign(padded, 0.0);
  return s;
}

void Cell::joint_turns(std::span<const double> q, CellState& state) const {
  // Padded to whole vectors of 8 (angles 0), so that sin_cos() runs no scalar remainder. A state
  // made by make_state() has the room; another one gets it here, once.
  const std::size_t padded = CapsuleBuffer::padded_size(num_joints_);
  if (state.angle_.size() < padded) {
    state.angle_.assign(padded, 0.0);
    state.sn_.assign(padded, 0.0);
    state.cs_.assign(padded, 0.0);
  }
  // Only the turns about a coordinate axis use their sine and cosine; the other angles are +-0.
  for (std::size_t j = 0; j < num_joints_; ++j) state.angle_[j] = turn_sign_[j] * q[j];
  sin_cos(std::span<const double>(state.angle_.data(), padded),
          std::span<double>(state.sn_.data(), padded), std::span<double>(state.cs_.data(), padded));
}

void Cell::capsules_W(std::span<const double> q, CellState& state, std::span<Capsule> out) const {
  joint_turns(q, state);
  if (robot_lanes_) {
    for (const config_lanes::RobotGroup& g : *robot_lanes_) {
      config_lanes::forward_robots(g, q.data(), state.sn_.data(), state.cs_.data(), out.data());
    }
  }
  for (const auto& two : walked_in_twos_) {
    chain_capsules(two, q.data(), state.sn_.data(), state.cs_.data(), out.data());
  }
  for (const std::size_t r : walked_one_by_one_) {
    chain_capsules(std::array{r}, q.data(), state.sn_.data(), state.cs_.data(), out.data());
  }
}

void Cell::capsules_W_scalar(std::span<const double> q, CellState& state,
                             std::span<Capsule> out) const {
  joint_turns(q, state);
  for (std::size_t r = 0; r < robots_.size(); ++r) {
    chain_capsules(std::array{r}, q.data(), state.sn_.data(), state.cs_.data(), out.data());
  }
}

namespace {

// The values of a walk: one robot's, a plain double (K = 1), or K robots' side by side, one per
// lane of a GCC vector (K = 2, 128 bits: one SSE register). Every operation of the walk is an IEEE
// operation on each lane (no lane reads another, nothing is fused: -ffp-contract=off for this
// file), so a robot gets the same bits in a lane as alone, and two robots cost one operation.
template <std::size_t K>
struct WalkValues;
template <>
struct WalkValues<1> {
  using T = double;
  template <class F>
  static T each(F&& value_of) {
    return value_of(std::size_t{0});
  }
  static double lane(T x, std::size_t) { return x; }
};
template <>
struct WalkValues<2> {
  typedef double T __attribute__((vector_size(16)));
  // In registers (two values, one vector): not through memory, whose two stores and one load of
  // both would wait for the stores to reach the cache.
  template <class F>
  static T each(F&& value_of) {
    return T{value_of(std::size_t{0}), value_of(std::size_t{1})};
  }
  static double lane(T x, std::size_t k) { return x[k]; }
};

// sum_k row[k] * c[k], the terms added in order of k (c: constants, or one value per lane).
template <class T, class C>
T row_times(const T (&row)[3], const C& c0, const C& c1, const C& c2) {
  return row[0] * c0 + row[1] * c1 + row[2] * c2;
}

// R = R * M, M's entry (a, col) given by m(a, col): a constant or one value per lane.
template <class T, class M>
void times(T (&R)[3][3], M&& m) {
  T turned[3][3];
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) {
      turned[r][col] = row_times(R[r], m(0, col), m(1, col), m(2, col));
    }
  }
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) R[r][col] = turned[r][col];
  }
}

// The two rare steps of a walk, out of its loop, whose registers they would otherwise crowd:
// R * R_PJ of a fixed joint rotation (the URDF IRB 120 of the paper's cell has none; a DH chain
// has one per joint), and R * each robot's turn of joint i about the general axis `axis`.
template <std::size_t K>
[[gnu::noinline]] void fixed_turn(typename WalkValues<K>::T (&R)[3][3],
                                  const Eigen::Matrix3d& R_PJ) {
  times(R, [&](int a, int col) { return R_PJ(a, col); });
}

template <std::size_t K>
[[gnu::noinline]] void general_turn(typename WalkValues<K>::T (&R)[3][3],
                                    const Eigen::Vector3d& axis, const double* q,
                                    const std::array<std::size_t, K>& first_joint, std::size_t i) {
  std::array<Eigen::Matrix3d, K> turn;
  for (std::size_t k = 0; k < K; ++k) {
    turn[k] = Eigen::AngleAxisd(q[first_joint[k] + i], axis).toRotationMatrix();
  }
  times(R, [&](int a, int col) {
    return WalkValues<K>::each([&](std::size_t k) { return turn[k](a, col); });
  });
}

// The turn of R about coordinate axis A by an angle of this cosine and sine: it turns the other
// two columns. A is a constant: indexed at run time, R's columns are loads and stores through
// memory on the walk's chain of dependent products; indexed by constants, they are registers.
template <int A, class T>
void coordinate_turn(T (&R)[3][3], T cosine, T sine) {
  constexpr int u = (A + 1) % 3, v = (A + 2) % 3;
  for (int r = 0; r < 3; ++r) {
    const T a = R[r][u], b = R[r][v];
    R[r][u] = cosine * a + sine * b;
    R[r][v] = cosine * b - sine * a;
  }
}

// Column A of R, negated for a negative sign: a joint's axis in W.
template <int A, class T>
void coordinate_axis(const T (&R)[3][3], double sign, T (&axis)[3]) {
  for (int r = 0; r < 3; ++r) axis[r] = sign < 0.0 ? -R[r][A] : R[r][A];
}

}  // namespace

template <std::size_t K>
void Cell::chain_capsules(const std::array<std::size_t, K>& rs, const double* q, const double* sn,
                          const double* cs, Capsule* out) const {
  // The robots share their walk (same_walk): the chain of rs[0] gives the joints, each robot its
  // base frame, joint offset and capsules. The K walks advance joint by joint together in the
  // lanes of WalkValues<K>, each with the operations of a walk alone (so the same values): every
  // product of a row and a vector adds its three terms in order (row_times), as the robot lanes
  // do (config_lanes-inl.h, which drop the zero terms: the same values but for the sign of a zero).
  using W = WalkValues<K>;
  using T = typename W::T;
  const FastChain& f = fast_[rs[0]];
  const std::size_t n = f.joints.size();
  std::array<std::size_t, K> first_joint{};
  std::array<Capsule*, K> c{};
  for (std::size_t k = 0; k < K; ++k) {
    first_joint[k] = robots_[rs[k]].first_joint;
    c[k] = out + robots_[rs[k]].first_component;
  }
  const auto joint_value = [&](const double* values, std::size_t i) {
    return W::each([&](std::size_t k) { return values[first_joint[k] + i]; });
  };
  // Point x of every robot's lane into its capsule i's end (&Capsule::p0_W or &Capsule::p1_W).
  const auto store = [&](const T (&x)[3], Eigen::Vector3d Capsule::*end, std::size_t i) {
    for (std::size_t k = 0; k < K; ++k) {
      c[k][i].*end = Eigen::Vector3d(W::lane(x[0], k), W::lane(x[1], k), W::lane(x[2], k));
    }
  };
  // The running frame, joint i after its motion (as SerialChain::forward), row by row.
  T R[3][3], p[3], axis_W[3];
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) {
      R[r][col] = W::each([&](std::size_t k) { return fast_[rs[k]].R_W0(r, col); });
    }
    p[r] = W::each([&](std::size_t k) { return fast_[rs[k]].p_W0[r]; });
  }
  for (std::size_t i = 0; i < n; ++i) {
    const FastJoint& j = f.joints[i];
    if (i > 0) {
      if (j.translates) {
        for (int r = 0; r < 3; ++r) {
          p[r] = p[r] + row_times(R[r], j.p_PJ[0], j.p_PJ[1], j.p_PJ[2]);
        }
      }
      if (j.rotates) fixed_turn<K>(R, j.R_PJ);
    }
    switch (j.axis_index) {
      case 0:
        coordinate_axis<0>(R, j.axis_sign, axis_W);
        break;
      case 1:
        coordinate_axis<1>(R, j.axis_sign, axis_W);
        break;
      case 2:
        coordinate_axis<2>(R, j.axis_sign, axis_W);
        break;
      default:
        for (int r = 0; r < 3; ++r) {
          axis_W[r] = row_times(R[r], j.axis_J[0], j.axis_J[1], j.axis_J[2]);
        }
    }
    store(p, &Capsule::p0_W, i);
    if (i > 0) store(p, &Capsule::p1_W, i - 1);
    for (std::size_t k = 0; k < K; ++k) c[k][i].radius_m = f.link_radius_m[i];
    if (j.prismatic) {
      const T qi = joint_value(q, i);
      for (int r = 0; r < 3; ++r) p[r] = qi * axis_W[r] + p[r];
    } else if (i + 1 == n && f.skip_last_turn) {
      break;
    } else if (j.axis_index >= 0) {
      const T cosine = joint_value(cs, i), sine = joint_value(sn, i);
      if (j.axis_index == 0) {
        coordinate_turn<0>(R, cosine, sine);
      } else if (j.axis_index == 1) {
        coordinate_turn<1>(R, cosine, sine);
      } else {
        coordinate_turn<2>(R, cosine, sine);
      }
    } else {
      general_turn<K>(R, j.axis_J, q, first_joint, i);
    }
  }
  T flange[3] = {p[0], p[1], p[2]};
  if (f.flange_translates) {
    for (int r = 0; r < 3; ++r) {
      flange[r] = p[r] + row_times(R[r], f.p_JF[0], f.p_JF[1], f.p_JF[2]);
    }
  }
  // Link N ends at the flange, or beyond it along the last axis when it carries a tool segment
  // (RobotModel::capsules).
  if (f.last_link_extension_m != 0.0) {
    T end[3];
    for (int r = 0; r < 3; ++r) end[r] = f.last_link_extension_m * axis_W[r] + flange[r];
    store(end, &Capsule::p1_W, n - 1);
  } else {
    store(flange, &Capsule::p1_W, n - 1);
  }
  std::size_t next = n;
  if (f.tool) {
    T tip[3];
    for (int r = 0; r < 3; ++r) tip[r] = f.tool_length_m * axis_W[r] + flange[r];
    store(flange, &Capsule::p0_W, next);
    store(tip, &Capsule::p1_W, next);
    for (std::size_t k = 0; k < K; ++k) c[k][next].radius_m = f.tool_radius_m;
    ++next;
  }
  if (f.base) {
    for (std::size_t k = 0; k < K; ++k) c[k][next] = fast_[rs[k]].base_W;
  }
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
