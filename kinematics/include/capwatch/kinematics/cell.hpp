#pragma once
// A cell: several robots, each with a base pose in the world frame W, seen as one flat array of
// capsules ("components") that the watchdog and the distance backends consume.

#include "capwatch/core/capsule.hpp"
#include "capwatch/kinematics/robot_model.hpp"

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace capwatch::kinematics {

struct CellRobot {
  std::string name;
  RobotModel model;
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();  ///< base pose in the world
  std::size_t first_joint = 0;      ///< index of this robot's first joint in a cell joint vector
  std::size_t first_component = 0;  ///< index of this robot's first capsule in the cell's array
};

/// Joint vectors of a cell hold every joint of every robot: robots in file order, joints in chain
/// order. Components are every robot's capsules in the same order, named "<robot>.<capsule>"
/// ("r1.link3", "r2.tool").
///
/// Not thread safe: capsules_W() uses buffers owned by the cell so that a cycle allocates nothing.
/// Copy the cell for each thread.
class Cell {
 public:
  /// Throws InputError for duplicate robot names or an empty cell.
  Cell(std::string source, std::vector<CellRobot> robots);
  /// Reads a cell file (README "Cell files"); model and capsule paths are relative to it.
  static Cell load(const std::string& path);

  const std::string& source() const { return source_; }
  std::span<const CellRobot> robots() const { return robots_; }
  std::size_t num_joints() const { return num_joints_; }
  std::size_t num_components() const { return names_.size(); }
  const std::vector<std::string>& component_names() const { return names_; }
  std::optional<std::uint32_t> component_index(std::string_view name) const;
  /// The robot a component belongs to.
  std::size_t robot_of(std::uint32_t component) const { return robot_of_[component]; }

  /// Components that share a joint origin in every configuration (RobotModel::adjacent_capsules),
  /// as cell indices with a < b, sorted. Components of different robots are never adjacent.
  const std::vector<PairIndex>& adjacent_pairs() const { return adjacent_; }
  bool adjacent(std::uint32_t a, std::uint32_t b) const;

  /// Limits over the cell joint vector (rad or m; rad/s or m/s), from each robot's model.
  const std::vector<double>& lower_limits() const { return lower_; }
  const std::vector<double>& upper_limits() const { return upper_; }
  const std::vector<double>& velocity_limits() const { return velocity_; }

  /// Throws InputError (field "<field>[i] (<robot>.<joint>)") for a wrong count, a non-finite value
  /// or, when enforce_limits, a value outside the joint limits.
  void check_joint_values(std::span<const double> q, bool enforce_limits, const std::string& source,
                          const std::string& field) const;

  /// Every component in the world frame for the cell joint vector q (num_joints() values), written
  /// to out (num_components() entries). No checks, no allocation.
  void capsules_W(std::span<const double> q, std::span<Capsule> out);
  /// A buffer of num_components() capsules for capsules_W.
  std::vector<Capsule> make_capsule_buffer() const { return std::vector<Capsule>(num_components()); }

 private:
  std::string source_;
  std::vector<CellRobot> robots_;
  std::size_t num_joints_ = 0;
  std::vector<std::string> names_;
  std::vector<std::size_t> robot_of_;
  std::vector<PairIndex> adjacent_;
  std::vector<double> lower_, upper_, velocity_;
  std::vector<FkResult> fk_;  // one per robot, reused by capsules_W
};

}  // namespace capwatch::kinematics
