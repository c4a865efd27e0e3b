#pragma once
// Private to capwatch::kinematics: the URDF walk shared by the chain loader and the radius fitter,
// so that urdfdom types stay out of the public headers.

#include "capwatch/kinematics/serial_chain.hpp"

#include <urdf_model/model.h>
#include <urdf_world/types.h>

#include <string>
#include <string_view>
#include <vector>

namespace capwatch::kinematics::detail {

/// A URDF link rigidly attached to one body of the chain, with its frame L in the body frame: the
/// base frame B for body 0, joint k's frame after its motion for body k+1.
struct AttachedLink {
  urdf::LinkConstSharedPtr link;
  Eigen::Isometry3d X_BodyL = Eigen::Isometry3d::Identity();
};

struct UrdfChain {
  urdf::ModelInterfaceSharedPtr model;
  std::string base_link, tip_link;
  std::vector<Joint> joints;
  Eigen::Isometry3d X_JF = Eigen::Isometry3d::Identity();
  /// bodies[0]: the base and links fixed to it; bodies[k+1]: links moving with joint k. Only links
  /// on the path from base_link to tip_link are listed.
  std::vector<std::vector<AttachedLink>> bodies;
};

/// Where the content of a text starts: after an optional UTF-8 byte order mark and blanks (spaces,
/// tabs, line breaks); npos when there is none. A text whose content starts with '<' is XML.
std::size_t first_content(std::string_view text);
/// Whether `text` is XML: its content (first_content) starts with '<'. A URDF, a Collada mesh.
bool is_xml_text(std::string_view text);

/// Refuses XML text read by a parser that follows the XML specification (a Collada mesh; a URDF is
/// scanned as TinyXML reads it, in read_urdf_chain) nested deeper than kMaxXmlDepth or with more than
/// kMaxXmlElements elements or kMaxXmlAttributes attributes on one element, naming path, the line
/// and field; one pass, no recursion. Anything else is left to the XML parser to report.
void check_xml_bounds(std::string_view xml, const std::string& path, const std::string& field);

/// A URDF pose (xyz, quaternion) as an isometry; the quaternion is normalised.
Eigen::Isometry3d to_isometry(const urdf::Pose& p);

/// Parses the file (urdfdom's own messages become the InputError text) and walks the chain.
UrdfChain read_urdf_chain(const std::string& path, const std::string& base_link,
                          const std::string& tip_link);

}  // namespace capwatch::kinematics::detail
