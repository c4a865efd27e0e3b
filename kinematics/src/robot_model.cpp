#include "capwatch/kinematics/robot_model.hpp"

#include "capwatch/core/capsule.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/ini.hpp"
#include "capwatch/kinematics/model_loading.hpp"

#include <cmath>

namespace capwatch::kinematics {

namespace {

// Joint origins closer than this are one point: far below any link dimension, far above rounding.
constexpr double kZeroLength_m = 1e-12;
// A tool carried by the last link is at most this long (the bound of a joint offset).
constexpr double kMaxExtension_m = kMaxJointOffset_m;

double radius_value(const IniSectionView& s, const std::string& key) {
  const double r = s.number(key);
  const std::string why = radius_domain_error(r);  // the capsule domain of core/capsule.hpp
  if (!why.empty()) {
    const SourceRef w = s.where(key);
    throw InputError(w.source, w.line, w.field, why);
  }
  return r;
}

// A length or a coordinate of the capsule file, in [lo, kMaxExtension_m] m: the same bound as the
// last-link extension, so that every capsule the model places stays far inside the coordinate
// domain of the queries (a tool of 1e7 m would leave it, and each of its cycles be invalid input).
double extent_value(double v, double lo, const SourceRef& w) {
  if (!(v >= lo) || !(v <= kMaxExtension_m)) {
    throw InputError(w.source, w.line, w.field,
                     format_double(v) + " is outside [" + format_double(lo) + ", " +
                         format_double(kMaxExtension_m) + "] m");
  }
  return v;
}

}  // namespace

CapsuleSpec load_capsule_spec(const std::string& path, std::size_t num_links) {
  const IniFile file = IniFile::read(path);
  file.require_sections_in({"links", "tool", "base"});
  CapsuleSpec spec;
  spec.source = path;
  bool have_links = false;
  std::size_t tool_line = 0;
  for (const IniSection& section : file.sections()) {
    const IniSectionView s(file, section);
    if (section.name == "links") {
      if (have_links) throw InputError(path, section.line, "[links]", "section given twice");
      have_links = true;
      for (std::size_t k = 1; k <= num_links; ++k) {
        spec.link_radius_m.push_back(radius_value(s, "link" + std::to_string(k) + "_radius_m"));
      }
      if (s.has("last_link_extension_m")) {
        const double e = s.number("last_link_extension_m");
        if (!(e >= 0.0) || !(e <= kMaxExtension_m)) {
          const SourceRef w = s.where("last_link_extension_m");
          throw InputError(w.source, w.line, w.field,
                           format_double(e) + " is outside [0, " + format_double(kMaxExtension_m) +
                               "] m");
        }
        spec.last_link_extension_m = e;
      }
      for (const IniEntry& e : section.entries) {
        bool known = e.key == "last_link_extension_m";
        for (std::size_t k = 1; k <= num_links; ++k) {
          known = known || e.key == "link" + std::to_string(k) + "_radius_m";
        }
        if (!known) {
          throw InputError(path, e.line, "[links] " + e.key,
                           "unknown key (the model has links 1.." + std::to_string(num_links) +
                               ": link<k>_radius_m, last_link_extension_m)");
        }
      }
    } else if (section.name == "tool") {
      if (spec.tool) throw InputError(path, section.line, "[tool]", "section given twice");
      s.require_keys_in({"length_m", "radius_m"});
      const double length = extent_value(s.number("length_m"), 0.0, s.where("length_m"));
      spec.tool = ToolSegment{length, radius_value(s, "radius_m")};
      tool_line = section.line;
    } else {
      if (spec.base) throw InputError(path, section.line, "[base]", "section given twice");
      s.require_keys_in({"p0_m", "p1_m", "radius_m"});
      spec.base = BaseCapsule{s.vec3("p0_m"), s.vec3("p1_m"), radius_value(s, "radius_m")};
      for (const char* key : {"p0_m", "p1_m"}) {
        const Eigen::Vector3d& p = key[1] == '0' ? spec.base->p0_B : spec.base->p1_B;
        for (int c = 0; c < 3; ++c) extent_value(p[c], -kMaxExtension_m, s.where(key));
      }
    }
  }
  if (!have_links) throw InputError(path, 0, "[links]", "missing section");
  if (spec.tool && spec.last_link_extension_m > 0.0) {
    throw InputError(path, tool_line, "[tool]",
                     "give a [tool] section or a last-link extension ([links] "
                     "last_link_extension_m), not both");
  }
  return spec;
}

RobotModel::RobotModel(SerialChain chain, CapsuleSpec capsules)
    : chain_(std::move(chain)), spec_(std::move(capsules)) {
  const std::size_t n = chain_.num_joints();
  if (spec_.link_radius_m.size() != n) {
    throw InputError(spec_.source, 0, "[links]",
                     std::to_string(spec_.link_radius_m.size()) + " link radii for a chain of " +
                         std::to_string(n) + " movable joints (" + chain_.source() + ")");
  }
  const auto joints = chain_.joints();
  for (std::size_t k = 0; k < n; ++k) {
    // Link k joins joint k's origin to the next origin (or the flange). A prismatic joint k moves
    // the far end, so only a revolute link with no offset is a sphere in every configuration.
    const Eigen::Vector3d offset =
        k + 1 < n ? joints[k + 1].X_PJ.translation() : chain_.X_JF().translation();
    const double extension = k + 1 == n ? spec_.last_link_extension_m : 0.0;
    zero_length_.push_back(joints[k].type != JointType::prismatic &&
                           offset.norm() <= kZeroLength_m && extension <= kZeroLength_m);
    names_.push_back("link" + std::to_string(k + 1));
  }
  // Components in chain order (base, links, tool) with their zero-length flags; two components are
  // adjacent when only zero-length ones lie between them.
  std::vector<std::size_t> order;
  std::vector<bool> zero;
  const std::size_t tool_index = n;
  const std::size_t base_index = n + (spec_.tool ? 1 : 0);
  if (spec_.base) {
    order.push_back(base_index);
    zero.push_back(false);
  }
  for (std::size_t k = 0; k < n; ++k) {
    order.push_back(k);
    zero.push_back(zero_length_[k]);
  }
  if (spec_.tool) {
    names_.push_back("tool");
    order.push_back(tool_index);
    zero.push_back(spec_.tool->length_m <= kZeroLength_m);
  }
  if (spec_.base) names_.push_back("base");
  for (std::size_t i = 0; i < order.size(); ++i) {
    for (std::size_t j = i + 1; j < order.size(); ++j) {
      adjacent_.emplace_back(std::min(order[i], order[j]), std::max(order[i], order[j]));
      if (!zero[j]) break;
    }
  }
}

RobotModel RobotModel::load(const std::string& model_path, const std::string& capsules_path,
                            const std::string& base_link, const std::string& tip_link) {
  SerialChain chain = load_chain(model_path, base_link, tip_link);
  CapsuleSpec spec = load_capsule_spec(capsules_path, chain.num_joints());
  return RobotModel(std::move(chain), std::move(spec));
}

void RobotModel::capsules(const FkResult& fk, std::span<Capsule> out) const {
  const std::size_t n = chain_.num_joints();
  for (std::size_t k = 0; k < n; ++k) {
    out[k].p0_W = fk.p_RJ[k];
    out[k].p1_W = k + 1 < n ? fk.p_RJ[k + 1]
                            : fk.X_RF.translation() + spec_.last_link_extension_m * fk.axis_R[n - 1];
    out[k].radius_m = spec_.link_radius_m[k];
  }
  std::size_t next = n;
  if (spec_.tool) {
    out[next].p0_W = fk.X_RF.translation();
    out[next].p1_W = fk.X_RF.translation() + spec_.tool->length_m * fk.axis_R[n - 1];
    out[next].radius_m = spec_.tool->radius_m;
    ++next;
  }
  if (spec_.base) {
    out[next].p0_W = fk.X_RB * spec_.base->p0_B;
    out[next].p1_W = fk.X_RB * spec_.base->p1_B;
    out[next].radius_m = spec_.base->radius_m;
  }
}

}  // namespace capwatch::kinematics
