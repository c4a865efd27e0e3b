#pragma once
// A cell: several robots, each with a base pose in the world frame W, seen as one flat array of
// capsules ("components") that the watchdog and the distance backends consume.

#include "capwatch/core/capsule.hpp"
#include "capwatch/kinematics/robot_model.hpp"

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace capwatch::kinematics {

/// The most robots a cell may have, a bound (with kMaxChainJoints) on its components and pairs.
inline constexpr std::size_t kMaxCellRobots = 32;

struct CellRobot {
  std::string name;
  RobotModel model;
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();  ///< base pose in the world
  std::size_t first_joint = 0;      ///< index of this robot's first joint in a cell joint vector
  std::size_t first_component = 0;  ///< index of this robot's first capsule in the cell's array
};

/// A file Cell::load read: its name as the file that refers to it writes it (the cell file: its
/// own file name), and the path it was read from.
struct CellInput {
  std::string name;
  std::string path;
  std::string fingerprint;  ///< of its contents when load() read it (core/io/files.hpp)
};

class Cell;
class ConfigurationBatch;
namespace config_lanes {
struct Chain;
struct RobotGroup;
}  // namespace config_lanes

/// The per-thread scratch of a cell's forward kinematics (one FK result per robot), so that
/// capsules_W allocates nothing and the cell itself stays immutable and shareable between threads.
/// Made by Cell::make_state(); only valid for the cell that made it.
class CellState {
 public:
  CellState() = default;

 private:
  friend class Cell;
  std::vector<FkResult> fk_;
  std::vector<double> angle_, sn_, cs_;  // the fast path's joint turns, padded to whole vectors
};

/// Joint vectors of a cell hold every joint of every robot: robots in file order, joints in chain
/// order. Components are every robot's capsules in the same order, named "<robot>.<capsule>"
/// ("r1.link3", "r2.tool").
///
/// Immutable after construction and safe to share between threads; the mutable FK buffers of a
/// cycle live in a CellState, one per thread.
class Cell {
 public:
  /// Throws InputError for duplicate robot names, an empty cell or more than kMaxCellRobots.
  Cell(std::string source, std::vector<CellRobot> robots);
  /// Reads a cell file (README "Cell files"); model and capsule paths are relative to it.
  static Cell load(const std::string& path);

  const std::string& source() const { return source_; }
  /// The files load() read: the cell file, then each robot's model and capsule file (each name
  /// once). Empty for a cell built from robots in memory.
  const std::vector<CellInput>& input_files() const { return inputs_; }
  std::span<const CellRobot> robots() const { return robots_; }
  std::size_t num_joints() const { return num_joints_; }
  std::size_t num_components() const { return names_.size(); }
  const std::vector<std::string>& component_names() const { return names_; }
  std::optional<std::uint32_t> component_index(std::string_view name) const;
  /// "<component a>-<component b>", e.g. "r1.link3-r2.link4".
  std::string pair_name(const PairIndex& p) const { return names_[p.a] + "-" + names_[p.b]; }
  /// The robot a component belongs to.
  std::size_t robot_of(std::uint32_t component) const { return robot_of_[component]; }
  /// True when every configuration inside the joint limits places every capsule inside the capsule
  /// domain (is_valid): a bound on each robot's reach (its fixed offsets and prismatic travel)
  /// proves it. False for a model whose limits let a capsule leave the domain (a prismatic joint of
  /// 1e9 m, a base at the domain's edge): there a sample inside the limits can still have no
  /// capsules the watchdog and the ground truth can judge.
  bool capsules_stay_in_domain() const { return capsules_stay_in_domain_; }

  /// Components that share a joint origin in every configuration (RobotModel::adjacent_capsules),
  /// as cell indices with a < b, sorted. Components of different robots are never adjacent.
  const std::vector<PairIndex>& adjacent_pairs() const { return adjacent_; }
  bool adjacent(std::uint32_t a, std::uint32_t b) const;
  /// A link of zero length (a sphere in every configuration: RobotModel::zero_length_links), whose
  /// pairs the paper's solver finds singular in every cycle; tools and base capsules are not.
  bool zero_length(std::uint32_t component) const;

  /// Limits over the cell joint vector (rad or m; rad/s or m/s), from each robot's model.
  const std::vector<double>& lower_limits() const { return lower_; }
  const std::vector<double>& upper_limits() const { return upper_; }
  const std::vector<double>& velocity_limits() const { return velocity_; }
  /// The range each joint value of a sample may take (joint_value_range): the limits, and the
  /// limit joint_angle for revolute and continuous joints.
  const std::vector<double>& value_lower() const { return value_lower_; }
  const std::vector<double>& value_upper() const { return value_upper_; }

  /// Throws InputError (at `line` of source, 0: none; field "<field>[i] (<robot>.<joint>)") for a
  /// wrong count, a non-finite value or, when enforce_limits, a value outside the joint limits.
  void check_joint_values(std::span<const double> q, bool enforce_limits, const std::string& source,
                          const std::string& field, long line = 0) const;

  /// Robot names and joint counts in cell order (the columns of a trajectory file).
  std::vector<std::string> robot_names() const;
  std::vector<std::size_t> joints_per_robot() const;

  /// Scratch for capsules_W, one per thread.
  CellState make_state() const;
  /// Every component in the world frame for the cell joint vector q (num_joints() values), written
  /// to out (num_components() entries), with state from make_state(). No checks, no allocation.
  /// The fast path (see FastChain in cell.cpp): the fixed transforms are folded at construction
  /// (the base pose into the first joint, static base capsules into the world frame), only the
  /// joint origins are walked, a joint about a coordinate axis turns two columns by its sine and
  /// cosine, which come for all joints at once from sin_cos() (sin_cos.hpp: vector lanes, the same
  /// bits on every CPU, within 2 ulp of the C library), and the last joint's turn is skipped when
  /// the flange sits on its axis (it moves no capsule point). In a cell with eight or more robots
  /// of one model, whole blocks of eight of them walk their chains side by side in SIMD lanes, one
  /// robot per lane (config_lanes.hpp, RobotGroup): the same bits on every SIMD target, and for
  /// finite joint values the scalar walk's but for the sign of a zero. It agrees with
  /// capsules_W_generic to rounding (tests: <= 1e-12 m).
  void capsules_W(std::span<const double> q, CellState& state, std::span<Capsule> out) const;
  /// The fast path one robot at a time (no lanes, no twos): the reference of the lanes and of the
  /// walks two by two (the same bits; the lanes' but for the sign of a zero for finite joint
  /// values; tests), and what capsules_W is for robots in no block of lanes and no two.
  void capsules_W_scalar(std::span<const double> q, CellState& state,
                         std::span<Capsule> out) const;
  /// The same through the generic FK (SerialChain::forward + RobotModel::capsules): the
  /// reference of the fast path.
  void capsules_W_generic(std::span<const double> q, CellState& state,
                          std::span<Capsule> out) const;
  /// How many robots capsules_W walks in lanes (0 in a build without SIMD).
  std::size_t robots_in_lanes() const {
    return robots_.size() - 2 * walked_in_twos_.size() - walked_one_by_one_.size();
  }
  /// How many of the others capsules_W walks two by two (robots that share their chain: one loop
  /// advances both, each with a walk alone's operations, so the two chains of dependent products
  /// overlap); the rest walk one at a time.
  std::size_t robots_walked_in_twos() const { return 2 * walked_in_twos_.size(); }
  /// A buffer of num_components() capsules for capsules_W.
  std::vector<Capsule> make_capsule_buffer() const { return std::vector<Capsule>(num_components()); }

 private:
  // Runs the fast path below in SIMD lanes (config_batch.cpp reads fast_).
  friend class ConfigurationBatch;

  std::string source_;
  std::vector<CellInput> inputs_;
  std::vector<CellRobot> robots_;
  std::size_t num_joints_ = 0;
  std::vector<std::string> names_;
  std::vector<std::size_t> robot_of_;
  std::vector<PairIndex> adjacent_;
  std::vector<double> lower_, upper_, velocity_, value_lower_, value_upper_;

  // The fast path of capsules_W, one per robot (built once by the constructor).
  struct FastJoint {
    Eigen::Matrix3d R_PJ;
    Eigen::Vector3d p_PJ;
    Eigen::Vector3d axis_J;
    bool rotates = false;     // R_PJ is not the identity
    bool translates = false;  // p_PJ is not zero
    bool prismatic = false;
    int axis_index = -1;  // 0, 1, 2 for +-x, +-y, +-z; -1 for a general axis
    double axis_sign = 1.0;
  };
  struct FastChain {
    Eigen::Matrix3d R_W0;  // the first joint's frame in W before its motion (X_WB * X_PJ folded)
    Eigen::Vector3d p_W0;
    std::vector<FastJoint> joints;  // joints[0]'s fixed transform is folded into R_W0, p_W0
    Eigen::Vector3d p_JF;           // the flange origin in the last joint's frame
    bool flange_translates = false;
    bool skip_last_turn = false;  // the flange is on the last joint's axis
    double last_link_extension_m = 0.0;  // link N ends this far beyond the flange, along its axis
    std::vector<double> link_radius_m;
    bool tool = false;
    double tool_length_m = 0.0, tool_radius_m = 0.0;
    bool base = false;
    Capsule base_W;  // the static base capsule, in W
    /// The radius of each of the robot's capsules in capsules_W's component order: links, tool,
    /// base (the last two when the robot has them).
    std::vector<double> radii() const {
      std::vector<double> r = link_radius_m;
      if (tool) r.push_back(tool_radius_m);
      if (base) r.push_back(base_W.radius_m);
      return r;
    }
  };
  std::vector<FastChain> fast_;
  bool capsules_stay_in_domain_ = true;  // see capsules_stay_in_domain()
  // Per robot: a bound on the distance of any of its capsule points from the world origin over
  // every configuration inside the limits (capsules_stay_in_domain, the configuration batch).
  std::vector<double> reach_m_;
  // Per cell joint: axis_sign of a turn about a coordinate axis, 0 for any other joint (whose
  // sine and cosine the fast path does not use).
  std::vector<double> turn_sign_;
  // The robots the lanes walk, in groups of one model (none in a build without SIMD), and those
  // walked without lanes (fewer than a block of their model left, a general joint axis, a long
  // chain): in twos of one model, or one by one.
  std::shared_ptr<const std::vector<config_lanes::RobotGroup>> robot_lanes_;
  std::vector<std::array<std::size_t, 2>> walked_in_twos_;
  std::vector<std::size_t> walked_one_by_one_;
  /// Robot r's fast chain as the lane kernels read it; false when it has a joint about a general
  /// axis (the lanes turn about coordinate axes only).
  bool lane_chain(std::size_t r, config_lanes::Chain& out) const;
  /// Every joint's turn angle (axis_sign * q for a turn about a coordinate axis, else +-0), and its
  /// sine and cosine from sin_cos(), into state.
  void joint_turns(std::span<const double> q, CellState& state) const;
  /// The capsules of robots rs (written at each robot's first component of out) along their fast
  /// chain, which they share (same_walk in cell.cpp) when K > 1, given the cell's joint values q
  /// and the sines and cosines of its joints' turns (sn, cs: one entry per cell joint, used where
  /// the joint turns about a coordinate axis). Each robot's values are those of a walk alone.
  template <std::size_t K>
  void chain_capsules(const std::array<std::size_t, K>& rs, const double* q, const double* sn,
                      const double* cs, Capsule* out) const;
};

}  // namespace capwatch::kinematics
