// URDF serial chains through urdfdom.
#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/model_loading.hpp"
#include "urdf_chain.hpp"

#include "capwatch/core/io/files.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <fstream>
#include <sstream>

namespace capwatch::kinematics {

namespace detail {
namespace {

/// Collects urdfdom's error messages while it parses, so that they reach the user in the one
/// InputError line instead of a separate console print. Installed only for the parse call.
class CollectErrors : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      messages.append(messages.empty() ? "" : "; ").append(text);
    }
  }
  std::string messages;
};

/// Installs a handler for one scope, restoring the previous one however the scope is left.
class CollectScope {
 public:
  explicit CollectScope(CollectErrors& e) { console_bridge::useOutputHandler(&e); }
  ~CollectScope() { console_bridge::restorePreviousOutputHandler(); }
  CollectScope(const CollectScope&) = delete;
  CollectScope& operator=(const CollectScope&) = delete;
};



urdf::LinkConstSharedPtr find_link(const urdf::ModelInterface& model, const std::string& path,
                                   const std::string& name, const char* field) {
  urdf::LinkConstSharedPtr link = model.getLink(name);
  if (!link) {
    std::vector<urdf::LinkSharedPtr> links;
    model.getLinks(links);
    std::string names;
    for (const auto& l : links) names.append(names.empty() ? "" : ", ").append(l->name);
    throw InputError(path, 0, field, "no link named '" + name + "' (links: " + names + ")");
  }
  return link;
}

/// The single leaf below `base`, or an InputError naming the first link where the tree branches.
urdf::LinkConstSharedPtr single_leaf(const urdf::LinkConstSharedPtr& base, const std::string& path) {
  urdf::LinkConstSharedPtr link = base;
  while (!link->child_links.empty()) {
    if (link->child_links.size() > 1) {
      std::string names;
      for (const auto& c : link->child_links) names.append(names.empty() ? "" : ", ").append(c->name);
      throw InputError(path, 0, "tip link",
                       "the tree branches at link '" + link->name + "' (children: " + names +
                           "): name the tip link of the serial chain");
    }
    link = link->child_links.front();
  }
  return link;
}

}  // namespace

UrdfChain read_urdf_chain(const std::string& path, const std::string& base_link,
                          const std::string& tip_link) {
  const std::string xml = read_text_file(path);
  UrdfChain out;
  {
    CollectErrors errors;
    const CollectScope scope(errors);
    out.model = urdf::parseURDF(xml);
    if (!out.model) {
      throw InputError(path, 0, "urdf",
                       errors.messages.empty() ? "not a valid URDF" : errors.messages);
    }
  }
  const urdf::ModelInterface& model = *out.model;
  const urdf::LinkConstSharedPtr base =
      base_link.empty() ? model.getRoot() : find_link(model, path, base_link, "base link");
  const urdf::LinkConstSharedPtr tip =
      tip_link.empty() ? single_leaf(base, path) : find_link(model, path, tip_link, "tip link");
  out.base_link = base->name;
  out.tip_link = tip->name;

  // Walk up from the tip; the tree guarantees one path, which must pass through the base.
  std::vector<urdf::JointConstSharedPtr> path_joints;
  for (urdf::LinkConstSharedPtr l = tip; l != base; l = l->getParent()) {
    if (!l->parent_joint) {
      throw InputError(path, 0, "tip link",
                       "link '" + tip->name + "' is not below base link '" + base->name + "'");
    }
    path_joints.push_back(l->parent_joint);
  }
  std::reverse(path_joints.begin(), path_joints.end());

  out.bodies.push_back({{base, Eigen::Isometry3d::Identity()}});
  Eigen::Isometry3d X_PL = Eigen::Isometry3d::Identity();  // current link in the current body frame
  for (const urdf::JointConstSharedPtr& uj : path_joints) {
    const std::string field = "joint '" + uj->name + "'";
    const Eigen::Isometry3d X_PJ = X_PL * to_isometry(uj->parent_to_joint_origin_transform);
    const urdf::LinkConstSharedPtr child = model.getLink(uj->child_link_name);
    if (uj->type == urdf::Joint::FIXED) {
      X_PL = X_PJ;
      out.bodies.back().push_back({child, X_PL});
      continue;
    }
    Joint j;
    j.name = uj->name;
    j.X_PJ = X_PJ;
    j.axis_J = Eigen::Vector3d(uj->axis.x, uj->axis.y, uj->axis.z);
    switch (uj->type) {
      case urdf::Joint::REVOLUTE: j.type = JointType::revolute; break;
      case urdf::Joint::CONTINUOUS: j.type = JointType::continuous; break;
      case urdf::Joint::PRISMATIC: j.type = JointType::prismatic; break;
      default:
        throw InputError(path, 0, field,
                         "unsupported joint type (a serial chain takes revolute, continuous, "
                         "prismatic and fixed joints)");
    }
    if (uj->limits) {
      j.lower = uj->limits->lower;
      j.upper = uj->limits->upper;
      // urdfdom stores 0 for a missing velocity attribute; 0 would freeze the joint, so it means
      // "no velocity limit in the model".
      if (uj->limits->velocity > 0.0) j.velocity = uj->limits->velocity;
    } else if (j.type != JointType::continuous) {
      throw InputError(path, 0, field + " limit", "a revolute or prismatic joint needs <limit>");
    }
    if (j.type != JointType::continuous && !(j.lower <= j.upper)) {
      throw InputError(path, 0, field + " limit", "upper limit is below the lower limit");
    }
    out.joints.push_back(std::move(j));
    out.bodies.push_back({{child, Eigen::Isometry3d::Identity()}});
    X_PL = Eigen::Isometry3d::Identity();
  }
  if (out.joints.empty()) {
    throw InputError(path, 0, "tip link",
                     "no movable joint between '" + base->name + "' and '" + tip->name + "'");
  }
  out.X_JF = X_PL;
  return out;
}

}  // namespace detail

SerialChain load_urdf_chain(const std::string& path, const std::string& base_link,
                            const std::string& tip_link) {
  detail::UrdfChain c = detail::read_urdf_chain(path, base_link, tip_link);
  return SerialChain(path, std::move(c.joints), c.X_JF);
}

bool is_urdf_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open file");
  char ch = 0;
  while (in.get(ch)) {
    if (ch != ' ' && ch != '\t' && ch != '\r' && ch != '\n') return ch == '<';
  }
  return false;
}

SerialChain load_chain(const std::string& path, const std::string& base_link,
                       const std::string& tip_link) {
  if (is_urdf_file(path)) return load_urdf_chain(path, base_link, tip_link);
  if (!base_link.empty() || !tip_link.empty()) {
    throw InputError(path, 0, base_link.empty() ? "tip link" : "base link",
                     "base and tip links apply to URDF models only; this is a DH file");
  }
  return load_dh_chain(path);
}

namespace detail {

Eigen::Isometry3d to_isometry(const urdf::Pose& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  X.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return X;
}

}  // namespace detail

}  // namespace capwatch::kinematics
