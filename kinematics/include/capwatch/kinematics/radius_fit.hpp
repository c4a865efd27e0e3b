#pragma once
// The paper's r_n from real geometry: the smallest capsule radius about a link's segment (joint
// origin k -> k+1) that encloses the link's collision geometry.

#include "capwatch/kinematics/model_loading.hpp"
#include "capwatch/kinematics/robot_model.hpp"

#include <Eigen/Core>

#include <optional>
#include <span>
#include <string>
#include <vector>

namespace capwatch::kinematics {

/// Bounds on a mesh file, so that a hostile one is refused with a message: its size (checked
/// before assimp reads it), the nodes of its scene and the vertices of all its meshes. An XML mesh
/// (Collada) must also keep the XML bounds of model_loading.hpp (kMaxXmlDepth, ...).
inline constexpr std::size_t kMaxMeshBytes = 64u << 20;
inline constexpr std::size_t kMaxMeshNodes = 100'000;
inline constexpr std::size_t kMaxMeshVertices = 10'000'000;

/// The largest distance from the points to the segment p0-p1: the smallest radius of a capsule on
/// that segment containing them (and their convex hull, since the distance to a segment is convex).
double enclosing_radius(std::span<const Eigen::Vector3d> points, const Eigen::Vector3d& p0,
                        const Eigen::Vector3d& p1);

/// The grid of radii `fit-radii --enclose` writes: 0.1 mm, i.e. four decimals in metres.
inline constexpr double kEnclosingStep_m = 1e-4;

/// The radius a capsule file should hold so that every point a fit enclosed lies inside: the
/// smallest k * kEnclosingStep_m (computed as k / 10^4, the double that the text "0.0741" reads as)
/// that is >= fitted_m and >= at_least_m (a radius already given; NaN: none). NaN when fitted_m is
/// NaN (a body without geometry). Never below fitted_m, so the guarantee survives printing.
double enclosing_radius_on_grid(double fitted_m, double at_least_m);

/// Every vertex of every mesh in a file that assimp reads (STL, Collada, ...), in the file's frame:
/// node transforms and Collada's <unit> are applied, Collada's up_axis is not (URDF meshes are
/// authored in the link frame). Throws InputError naming the file when assimp cannot read it, when
/// a vertex is not finite, when the file exceeds one of the bounds above, or when it is a compressed
/// archive (.zae, .3mf), whose content cannot be checked before assimp reads it.
std::vector<Eigen::Vector3d> load_mesh_vertices(const std::string& path);

/// The file a URDF mesh filename refers to. "package://PKG/a/b/m.stl" is looked up under mesh_dir
/// as PKG/a/b/m.stl, then a/b/m.stl, b/m.stl, m.stl (the first that exists), so that both a ROS
/// package tree and a flat copy of the mesh folder work; "file://" and plain relative names are
/// relative to the URDF's folder. Throws InputError naming the filename when nothing exists.
std::string resolve_mesh_path(const std::string& filename, const std::string& urdf_path,
                              const std::string& mesh_dir);

struct FittedRadius {
  std::string component;                ///< "base", "link1", ... (capsule file names)
  std::vector<std::string> urdf_links;  ///< links whose collision geometry was enclosed
  std::size_t num_points = 0;           ///< vertices (and primitive corners) enclosed
  /// The segment in the body frame: the base frame for "base", joint k's frame for "link<k>".
  Eigen::Vector3d p0_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1_m = Eigen::Vector3d::Zero();
  double radius_m = 0.0;  ///< NaN when the body has no collision geometry
};

/// Fits one radius per body of the URDF chain base_link -> tip_link (see load_urdf_chain): the base
/// body about base_segment (in the base frame; by default the base origin to joint 1's origin), and
/// link k about joint origin k -> joint origin k+1 (the last: -> the tip link's origin). A body's
/// geometry is the <collision> elements of the chain links rigidly attached to it: meshes (with
/// their scale), boxes (corners), spheres (exact) and cylinders (a circumscribed 256-gon per cap,
/// which can only overestimate, by at most 0.008 % of the cylinder radius). A body without
/// collision geometry gets a NaN radius; a chain without any, a negative or non-finite size, a zero
/// or non-finite mesh scale, or a non-finite collision origin is an InputError naming the element.
std::vector<FittedRadius> fit_radii(const std::string& urdf_path, const std::string& mesh_dir,
                                    const std::string& base_link = {},
                                    const std::string& tip_link = {},
                                    const std::optional<BaseCapsule>& base_segment = std::nullopt);

}  // namespace capwatch::kinematics
