#include "capwatch/kinematics/radius_fit.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/core/limits.hpp"
#include "capwatch/core/parse.hpp"
#include "urdf_chain.hpp"

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>

namespace capwatch::kinematics {

namespace fs = std::filesystem;

namespace {

double point_segment_distance(const Eigen::Vector3d& x, const Eigen::Vector3d& p0,
                              const Eigen::Vector3d& p1) {
  const Eigen::Vector3d d = p1 - p0;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((x - p0).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (x - (p0 + t * d)).norm();
}


/// Every vertex of the scene in the file's frame: the node tree walked without recursion (a
/// hostile file nests nodes arbitrarily deep), at most kMaxMeshNodes nodes and kMaxMeshVertices
/// vertices, each finite.
std::vector<Eigen::Vector3d> scene_vertices(const aiScene& scene, const std::string& path) {
  std::vector<Eigen::Vector3d> out;
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> todo{{scene.mRootNode, aiMatrix4x4()}};
  std::size_t nodes = 0;
  while (!todo.empty()) {
    const auto [node, parent] = todo.back();
    todo.pop_back();
    if (++nodes > kMaxMeshNodes) {
      throw InputError(path, 0, "mesh", "more than " + std::to_string(kMaxMeshNodes) + " nodes");
    }
    const aiMatrix4x4 T = parent * node->mTransformation;
    for (unsigned m = 0; m < node->mNumMeshes; ++m) {
      if (node->mMeshes[m] >= scene.mNumMeshes) {
        throw InputError(path, 0, "mesh", "a node refers to a mesh the file does not have");
      }
      const aiMesh& mesh = *scene.mMeshes[node->mMeshes[m]];
      if (mesh.mNumVertices > kMaxMeshVertices - out.size()) {
        throw InputError(path, 0, "mesh",
                         "more than " + std::to_string(kMaxMeshVertices) + " vertices");
      }
      for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
        const aiVector3D p = T * mesh.mVertices[v];
        const Eigen::Vector3d p_d(p.x, p.y, p.z);
        if (!p_d.allFinite()) {
          throw InputError(path, 0, "mesh vertex " + std::to_string(out.size()),
                           "not finite (in the file or after its node transforms)");
        }
        out.push_back(p_d);
      }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) todo.emplace_back(node->mChildren[c], T);
  }
  return out;
}

/// Bytes of one PLY scalar type; 0 for a name that is not one.
std::size_t ply_type_bytes(std::string_view type) {
  for (const auto& [names, bytes] : std::initializer_list<std::pair<std::string_view, std::size_t>>{
           {" char int8 uchar uint8 ", 1},
           {" short int16 ushort uint16 ", 2},
           {" int int32 uint uint32 float float32 ", 4},
           {" double float64 ", 8}}) {
    if (names.find(" " + std::string(type) + " ") != std::string_view::npos) return bytes;
  }
  return 0;
}

/// A PLY file's header against its data, before assimp reads it: assimp allocates and loops over
/// the counts the header claims, so a file of a hundred bytes claiming 50,000,000 vertices ran for
/// minutes, and one claiming more vertices than it holds was read as that many. The vertex count is
/// bounded by kMaxMeshVertices, and the data must hold what every element claims: in a binary file
/// the bytes of its scalars (a list's count at least), in an ASCII file one value each.
void check_ply_header(std::string_view bytes, const std::string& path) {
  struct Element {
    std::string name;
    double count = 0.0;
    long line = 0;
    std::size_t values = 0, bytes = 0;  // per instance, at least
  };
  std::vector<Element> elements;
  std::string format;
  std::size_t at = 0;
  for (long line = 1;; ++line) {
    const std::size_t eol = bytes.find('\n', at);
    if (eol == std::string_view::npos) throw InputError(path, line, "mesh", "PLY header without end_header");
    const std::string_view text = trim(bytes.substr(at, eol - at));
    at = eol + 1;
    std::vector<std::string_view> words;
    for (std::string_view w : split(text, ' ')) {
      if (!trim(w).empty()) words.push_back(trim(w));
    }
    const auto bad = [&](const std::string& why) {
      throw InputError(path, line, "mesh PLY header", quoted_excerpt(text) + ": " + why);
    };
    if (line == 1 || words.empty() || words[0] == "comment" || words[0] == "obj_info") continue;
    if (words[0] == "end_header") break;
    if (words[0] == "format" && words.size() == 3) {
      format = words[1];
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian") {
        bad("not a PLY format (ascii, binary_little_endian, binary_big_endian)");
      }
    } else if (words[0] == "element" && words.size() == 3) {
      const double count =
          static_cast<double>(parse_long(words[2], {path, line, "mesh element " + std::string(words[1])}));
      if (words[1] == "vertex" && count > static_cast<double>(kMaxMeshVertices)) {
        bad("more than " + std::to_string(kMaxMeshVertices) + " vertices");
      }
      elements.push_back({std::string(words[1]), count, line, 0, 0});
    } else if (words[0] == "property" && !elements.empty() &&
               ((words.size() == 3 && ply_type_bytes(words[1]) > 0) ||
                (words.size() == 5 && words[1] == "list" && ply_type_bytes(words[2]) > 0 &&
                 ply_type_bytes(words[3]) > 0))) {
      elements.back().values += 1;
      elements.back().bytes += ply_type_bytes(words[1] == "list" ? words[2] : words[1]);
    } else {
      bad("not a PLY header line assimp reads as capwatch does (format, element, property, comment)");
    }
  }
  if (format.empty()) throw InputError(path, 1, "mesh PLY header", "no format line");
  const std::string_view data = bytes.substr(at);
  // What the data holds: bytes, or values (blank-separated words) counted up to what is claimed.
  const bool ascii = format == "ascii";
  double claimed = 0.0;
  for (const Element& e : elements) claimed += e.count * static_cast<double>(ascii ? e.values : e.bytes);
  double held = 0.0;
  if (ascii) {
    for (std::size_t k = 0; k < data.size() && held < claimed;) {
      k = data.find_first_not_of(" \t\r\n\v\f", k);
      if (k == std::string_view::npos) break;
      held += 1.0;
      k = data.find_first_of(" \t\r\n\v\f", k);
      if (k == std::string_view::npos) break;
    }
  } else {
    held = static_cast<double>(data.size());
  }
  for (const Element& e : elements) {
    const double per = static_cast<double>(ascii ? e.values : e.bytes);
    if (e.count > 0 && per == 0) {
      throw InputError(path, e.line, "mesh element " + e.name, "no property, but a count of " +
                                                                    limit_number_text(e.count));
    }
    if (e.count * per > held) {
      throw InputError(path, e.line, "mesh element " + e.name,
                       "the header claims " + limit_number_text(e.count) + ", the file holds " +
                           (ascii ? "values" : "bytes") + " for at most " +
                           limit_number_text(std::floor(held / per)) + " (truncated)");
    }
    held -= e.count * per;
  }
}

/// A Collada file's count attributes (of arrays, accessors, primitives) against its size: assimp
/// reserves what they claim, and every counted item takes at least one byte of the file.
void check_collada_counts(std::string_view bytes, const std::string& path) {
  for (std::size_t k = bytes.find("count"); k != std::string_view::npos; k = bytes.find("count", k + 5)) {
    constexpr std::string_view kBlanks = " \t\r\n";
    std::size_t v = bytes.find_first_not_of(kBlanks, k + 5);
    if (v == std::string_view::npos || bytes[v] != '=') continue;
    v = bytes.find_first_not_of(kBlanks, v + 1);
    if (v == std::string_view::npos || (bytes[v] != '"' && bytes[v] != '\'')) continue;
    const std::size_t close = bytes.find(bytes[v], v + 1);
    if (close == std::string_view::npos) continue;
    double n = 0.0;
    const std::string_view value = trim(bytes.substr(v + 1, close - v - 1));
    if (*number_problem(value, n) != '\0') continue;  // assimp reports what is not a number
    if (n > static_cast<double>(bytes.size())) {
      const long line =
          1 + static_cast<long>(std::count(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(k), '\n'));
      throw InputError(path, line, "mesh count",
                       quoted_excerpt(value) + " is more items than the file of " +
                           std::to_string(bytes.size()) + " bytes can hold");
    }
  }
}

/// A size of a URDF primitive: finite and not negative.
double geometry_size(double v, const std::string& urdf_path, const std::string& field) {
  if (!(v >= 0.0) || !std::isfinite(v)) {
    throw InputError(urdf_path, 0, field, format_double(v) + " is not a finite size >= 0");
  }
  return v;
}

/// Points (and a radius to add to their distance) that represent one collision geometry in its own
/// frame C for the enclosing-radius maximum.
struct GeometryPoints {
  std::vector<Eigen::Vector3d> p_C;
  double inflate_m = 0.0;
};

/// element: "link 'NAME' collision K", for the error messages.
GeometryPoints geometry_points(const urdf::Geometry& g, const std::string& urdf_path,
                               const std::string& mesh_dir, const std::string& element) {
  GeometryPoints out;
  switch (g.type) {
    case urdf::Geometry::MESH: {
      const auto& mesh = static_cast<const urdf::Mesh&>(g);
      const Eigen::Vector3d scale(mesh.scale.x, mesh.scale.y, mesh.scale.z);
      if (!scale.allFinite() || scale.x() == 0.0 || scale.y() == 0.0 || scale.z() == 0.0) {
        throw InputError(urdf_path, 0, element + " mesh scale",
                         "must be finite and non-zero in every axis");
      }
      for (const Eigen::Vector3d& v :
           load_mesh_vertices(resolve_mesh_path(mesh.filename, urdf_path, mesh_dir))) {
        out.p_C.push_back(v.cwiseProduct(scale));
      }
      break;
    }
    case urdf::Geometry::BOX: {
      const auto& box = static_cast<const urdf::Box&>(g);
      const std::string field = element + " box size";
      const Eigen::Vector3d h(geometry_size(box.dim.x, urdf_path, field) / 2,
                              geometry_size(box.dim.y, urdf_path, field) / 2,
                              geometry_size(box.dim.z, urdf_path, field) / 2);
      for (int i = 0; i < 8; ++i) {
        out.p_C.emplace_back(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(), i & 4 ? h.z() : -h.z());
      }
      break;
    }
    case urdf::Geometry::SPHERE:
      // max over the ball of the distance to a segment = distance of the centre + the radius
      out.p_C.emplace_back(0, 0, 0);
      out.inflate_m = geometry_size(static_cast<const urdf::Sphere&>(g).radius, urdf_path,
                                    element + " sphere radius");
      break;
    case urdf::Geometry::CYLINDER: {
      const auto& cyl = static_cast<const urdf::Cylinder&>(g);
      constexpr int kSides = 256;
      const double radius = geometry_size(cyl.radius, urdf_path, element + " cylinder radius");
      const double length = geometry_size(cyl.length, urdf_path, element + " cylinder length");
      const double r = radius / std::cos(std::numbers::pi / kSides);  // polygon contains circle
      for (int i = 0; i < kSides; ++i) {
        const double a = 2 * std::numbers::pi * i / kSides;
        for (double z : {-length / 2, length / 2}) {
          out.p_C.emplace_back(r * std::cos(a), r * std::sin(a), z);
        }
      }
      break;
    }
    default:
      throw InputError(urdf_path, 0, element, "unknown geometry type");
  }
  return out;
}

}  // namespace

double enclosing_radius(std::span<const Eigen::Vector3d> points, const Eigen::Vector3d& p0,
                        const Eigen::Vector3d& p1) {
  double r = 0.0;
  for (const Eigen::Vector3d& x : points) r = std::max(r, point_segment_distance(x, p0, p1));
  return r;
}

double enclosing_radius_on_grid(double fitted_m, double at_least_m) {
  if (std::isnan(fitted_m)) return fitted_m;
  const double target = std::isnan(at_least_m) ? fitted_m : std::max(fitted_m, at_least_m);
  // Beyond the radius domain the grid's steps no longer change k (k + 1 == k above 2^53): the
  // loops below would not end. Such a radius is refused where it is fitted; returned as it is here.
  if (!radius_in_domain(target)) return target;
  constexpr double kPerMetre = 1.0 / kEnclosingStep_m;
  double k = std::ceil(target * kPerMetre);
  // The product may round either way; step until the printed value can no longer be below.
  while (k / kPerMetre < target) k += 1.0;
  while (k > 0.0 && (k - 1.0) / kPerMetre >= target) k -= 1.0;
  return k / kPerMetre;
}

std::vector<Eigen::Vector3d> load_mesh_vertices(const std::string& path) {
  if (const auto problem = input_file_problem(path)) throw InputError(path, 0, "mesh", problem->text);
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec || size > kMaxMeshBytes) {
    throw InputError(path, 0, "mesh",
                     ec ? "cannot read the file size: " + ec.message()
                        : "file of " + std::to_string(size) + " bytes (at most " +
                              std::to_string(kMaxMeshBytes) + ")");
  }
  // assimp's XML readers (Collada, ...) recurse once per nesting level, and the content of an
  // archive cannot be scanned: both are checked or refused before assimp sees the file.
  const std::string bytes = read_text_file(path, "mesh");
  if (bytes.starts_with("PK\x03\x04")) {
    throw InputError(path, 0, "mesh", "a compressed archive (.zae, .3mf): give the unpacked mesh");
  }
  if (detail::is_xml_text(bytes)) {
    detail::check_xml_bounds(bytes, path, "mesh");
    check_collada_counts(bytes, path);
  }
  // assimp finds a PLY file by this first line, whatever its name.
  if (bytes.starts_with("ply\n") || bytes.starts_with("ply\r\n")) check_ply_header(bytes, path);
  Assimp::Importer importer;
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    throw InputError(path, 0, "mesh", std::string("cannot read: ") + importer.GetErrorString());
  }
  const std::vector<Eigen::Vector3d> out = scene_vertices(*scene, path);
  if (out.empty()) throw InputError(path, 0, "mesh", "the file has no vertices");
  return out;
}

std::string resolve_mesh_path(const std::string& filename, const std::string& urdf_path,
                              const std::string& mesh_dir) {
  const std::string package = "package://";
  const std::string file = "file://";
  if (filename.rfind(package, 0) == 0) {
    fs::path rest(filename.substr(package.size()));
    const fs::path root = mesh_dir.empty() ? fs::path(urdf_path).parent_path() : fs::path(mesh_dir);
    // A package path names a file inside the package: ".." would resolve it anywhere.
    for (const fs::path& part : rest) {
      if (part == "..") {
        throw InputError(urdf_path, 0, "mesh filename",
                         quoted_excerpt(filename) + " steps out of its package with '..'");
      }
    }
    while (!rest.empty()) {
      if (fs::is_regular_file(root / rest)) return (root / rest).string();
      const auto first = rest.begin();
      if (std::next(first) == rest.end()) break;
      fs::path shorter;
      for (auto it = std::next(first); it != rest.end(); ++it) shorter /= *it;
      rest = shorter;
    }
    throw InputError(urdf_path, 0, "mesh filename",
                     "'" + filename + "' not found under '" + root.string() +
                         "' (give the folder with --mesh-dir)");
  }
  fs::path p(filename.rfind(file, 0) == 0 ? filename.substr(file.size()) : filename);
  if (p.is_relative()) p = fs::path(urdf_path).parent_path() / p;
  if (const auto problem = input_file_problem(p.string())) {
    throw InputError(urdf_path, 0, "mesh filename",
                     quoted_excerpt(filename) +
                         (problem->missing ? " not found" : " " + problem->text));
  }
  return p.string();
}

std::vector<FittedRadius> fit_radii(const std::string& urdf_path, const std::string& mesh_dir,
                                    const std::string& base_link, const std::string& tip_link,
                                    const std::optional<BaseCapsule>& base_segment) {
  // A folder given for package:// names must be one, whether or not a mesh of the URDF uses it.
  if (!mesh_dir.empty() && !fs::is_directory(mesh_dir)) {
    throw InputError(mesh_dir, 0, "--mesh-dir",
                     fs::exists(mesh_dir) ? "is not a directory" : "no such directory");
  }
  const detail::UrdfChain chain = detail::read_urdf_chain(urdf_path, base_link, tip_link);
  const std::size_t n = chain.joints.size();
  std::vector<FittedRadius> out;
  bool any_geometry = false;
  for (std::size_t body = 0; body <= n; ++body) {
    FittedRadius fit;
    if (body == 0) {
      fit.component = "base";
      fit.p0_m = base_segment ? base_segment->p0_B : Eigen::Vector3d::Zero();
      fit.p1_m = base_segment ? base_segment->p1_B : chain.joints[0].X_PJ.translation();
    } else {
      fit.component = "link" + std::to_string(body);
      fit.p1_m = body < n ? chain.joints[body].X_PJ.translation() : chain.X_JF.translation();
    }
    double radius = -std::numeric_limits<double>::infinity();
    for (const detail::AttachedLink& attached : chain.bodies[body]) {
      const urdf::Link& link = *attached.link;
      if (link.collision_array.empty()) continue;
      fit.urdf_links.push_back(link.name);
      for (std::size_t k = 0; k < link.collision_array.size(); ++k) {
        const urdf::CollisionSharedPtr& c = link.collision_array[k];
        const std::string element =
            "link " + quoted_excerpt(link.name) + " collision " + std::to_string(k + 1);
        if (!c || !c->geometry) throw InputError(urdf_path, 0, element, "no geometry");
        const GeometryPoints g = geometry_points(*c->geometry, urdf_path, mesh_dir, element);
        const Eigen::Isometry3d X_BodyC = attached.X_BodyL * detail::to_isometry(c->origin);
        if (!X_BodyC.matrix().allFinite()) {
          throw InputError(urdf_path, 0, element + " origin", "not finite");
        }
        std::vector<Eigen::Vector3d> p_Body;
        p_Body.reserve(g.p_C.size());
        for (const Eigen::Vector3d& p : g.p_C) p_Body.push_back(X_BodyC * p);
        const double r = enclosing_radius(p_Body, fit.p0_m, fit.p1_m) + g.inflate_m;
        // A capsule radius outside the domain (a sphere of 1e12 m, a mesh scaled by 1e300, an
        // origin at 1e300 m) is no capsule any query accepts: refused here, with its element.
        if (!radius_in_domain(r)) {
          throw InputError(urdf_path, 0, element, "encloses its geometry only with a " +
                                                      radius_domain_error(r));
        }
        radius = std::max(radius, r);
        fit.num_points += p_Body.size();
      }
    }
    fit.radius_m = fit.num_points > 0 ? radius : std::numeric_limits<double>::quiet_NaN();
    any_geometry = any_geometry || fit.num_points > 0;
    out.push_back(std::move(fit));
  }
  if (!any_geometry) {
    throw InputError(urdf_path, 0, "collision",
                     "no link of the chain " + quoted_excerpt(chain.base_link) + " -> " +
                         quoted_excerpt(chain.tip_link) + " has collision geometry");
  }
  return out;
}

}  // namespace capwatch::kinematics
