#pragma once
// A robot model: a serial chain plus the capsules that enclose its links (README "Capsule files").

#include "capwatch/core/capsule.hpp"
#include "capwatch/kinematics/serial_chain.hpp"

#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace capwatch::kinematics {

/// A tool beyond the flange: the segment from the flange origin along the last joint's axis (the
/// flange's approach axis for a 6R wrist, whatever the flange frame convention of the model).
struct ToolSegment {
  double length_m = 0.0;
  double radius_m = 0.0;
};

/// A static capsule fixed to the robot base, endpoints in the base frame B.
struct BaseCapsule {
  Eigen::Vector3d p0_B = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1_B = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
};

struct CapsuleSpec {
  std::string source;
  /// One radius per movable joint: link k spans joint origin k -> joint origin k+1, the last link
  /// joint origin N -> flange origin.
  std::vector<double> link_radius_m;
  /// A tool segment carried by the last link ([links] last_link_extension_m): link N's capsule ends
  /// this far beyond the flange origin along the last joint's axis, with link N's radius. 0: link N
  /// ends at the flange (the URDF's link 6 is then a sphere there). Excludes a [tool] section.
  double last_link_extension_m = 0.0;
  std::optional<ToolSegment> tool;
  std::optional<BaseCapsule> base;
};

/// Reads a capsule file for a chain of num_links movable joints. Throws InputError naming file, line
/// and key for a missing or extra link radius, a negative or non-finite value, an unknown key.
CapsuleSpec load_capsule_spec(const std::string& path, std::size_t num_links);

class RobotModel {
 public:
  /// Throws InputError when the spec's link count differs from the chain's joint count.
  RobotModel(SerialChain chain, CapsuleSpec capsules);
  /// A chain file (DH INI or URDF, see load_chain) and its capsule file.
  static RobotModel load(const std::string& model_path, const std::string& capsules_path,
                         const std::string& base_link = {}, const std::string& tip_link = {});

  const SerialChain& chain() const { return chain_; }
  const CapsuleSpec& capsule_spec() const { return spec_; }

  /// link1..linkN, then "tool" and "base" when the spec has them; capsules() writes in this order.
  std::size_t num_capsules() const { return names_.size(); }
  const std::vector<std::string>& capsule_names() const { return names_; }

  /// Capsule index pairs (first < second) that share a joint origin in every configuration: links
  /// k and k+1 (joint k+1), the base and link 1 (joint 1), the last link and the tool (the flange),
  /// and across a link of zero length (its two joint origins coincide, so its neighbours touch).
  const std::vector<std::pair<std::size_t, std::size_t>>& adjacent_capsules() const {
    return adjacent_;
  }
  /// Links whose two joint origins coincide in every configuration (spheres).
  const std::vector<bool>& zero_length_links() const { return zero_length_; }

  /// The capsules in the frame R of fk (a result of chain().forward). out.size() == num_capsules().
  void capsules(const FkResult& fk, std::span<Capsule> out) const;

 private:
  SerialChain chain_;
  CapsuleSpec spec_;
  std::vector<std::string> names_;
  std::vector<bool> zero_length_;
  std::vector<std::pair<std::size_t, std::size_t>> adjacent_;
};

}  // namespace capwatch::kinematics
