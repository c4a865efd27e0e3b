// Radius fitting: synthetic meshes with known answers, URDF primitives, package:// resolution, and
// the ros-industrial IRB 120 description against the radii in DESIGN and against capwatch's URDF.
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/rng.hpp"
#include "capwatch/kinematics/model_loading.hpp"
#include "capwatch/kinematics/radius_fit.hpp"
#include "kinematics_test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <filesystem>
#include <numbers>
#include <sstream>

namespace capwatch::kinematics {
namespace {

using testing::kThirdParty;
using testing::kUrdf;
using testing::TempDir;

using Tri = std::array<Eigen::Vector3d, 3>;
// STL stores single-precision coordinates: 0.07 is off by up to ~4e-9 once read back.
constexpr double kFloatTol = 1e-8;

std::string ascii_stl(const std::vector<Tri>& tris) {
  std::ostringstream s;
  s.precision(17);
  s << "solid t\n";
  for (const Tri& t : tris) {
    s << "facet normal 0 0 0\nouter loop\n";
    for (const auto& v : t) s << "vertex " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
    s << "endloop\nendfacet\n";
  }
  s << "endsolid t\n";
  return s.str();
}

/// The 12 triangles of the box [lo, hi].
std::vector<Tri> box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  auto c = [&](int i) {
    return Eigen::Vector3d(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  };
  const int quads[6][4] = {{0, 1, 3, 2}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 3, 7, 5}};
  std::vector<Tri> out;
  for (const auto& q : quads) {
    out.push_back({c(q[0]), c(q[1]), c(q[2])});
    out.push_back({c(q[0]), c(q[2]), c(q[3])});
  }
  return out;
}

/// A 64-sided prism of circumradius r about the z axis, z in [z0, z1].
std::vector<Tri> prism(double r, double z0, double z1) {
  std::vector<Tri> out;
  constexpr int kSides = 64;
  for (int i = 0; i < kSides; ++i) {
    const double a0 = 2 * std::numbers::pi * i / kSides, a1 = 2 * std::numbers::pi * (i + 1) / kSides;
    const Eigen::Vector3d p0(r * std::cos(a0), r * std::sin(a0), 0), p1(r * std::cos(a1), r * std::sin(a1), 0);
    const Eigen::Vector3d lo(0, 0, z0), hi(0, 0, z1);
    out.push_back({p0 + lo, p1 + lo, p1 + hi});
    out.push_back({p0 + lo, p1 + hi, p0 + hi});
    out.push_back({lo, p1 + lo, p0 + lo});
    out.push_back({hi, p0 + hi, p1 + hi});
  }
  return out;
}

TEST(FitRadii, EnclosingRadiusOfKnownPointSets) {
  const std::vector<Eigen::Vector3d> pts{{0.1, 0, 0.5}, {0, -0.2, 0}, {0, 0, 1.3}};
  // Distances to the segment (0,0,0)-(0,0,1): 0.1, 0.2 and 0.3 (beyond the end).
  EXPECT_DOUBLE_EQ(enclosing_radius(pts, {0, 0, 0}, {0, 0, 1}), 0.3);
  // A zero-length segment is a point: the radius of the enclosing sphere.
  EXPECT_DOUBLE_EQ(enclosing_radius(pts, {0, 0, 0}, {0, 0, 0}), 1.3);
}

TEST(FitRadii, BoxAndCylinderMeshesAroundTheirSegment) {
  // A box 0.12 x 0.10 around the link's segment, 0.05 beyond each end: the corners decide,
  // sqrt(0.06^2 + 0.05^2 + 0.05^2) at the ends. A prism of circumradius 0.07 along the segment and
  // within its ends: exactly 0.07. Joint 2 sits 0.4 m up from joint 1.
  TempDir dir;
  dir.file("meshes/box.stl", ascii_stl(box({-0.06, -0.05, -0.05}, {0.06, 0.05, 0.45})));
  dir.file("meshes/cyl.stl", ascii_stl(prism(0.07, 0.0, 0.3)));
  const std::string urdf = dir.file("arm.urdf", R"(<robot name="arm">
  <link name="base"/>
  <link name="l1"><collision><geometry><mesh filename="package://arm_support/meshes/box.stl"/></geometry></collision></link>
  <link name="l2"><collision><geometry><mesh filename="meshes/cyl.stl"/></geometry></collision></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="0"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="1" effort="0"/></joint>
  <joint name="j2-tip" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0 0 0.3"/></joint>
</robot>)");
  const auto fits = fit_radii(urdf, dir.path());
  ASSERT_EQ(fits.size(), 3u);
  EXPECT_EQ(fits[0].component, "base");
  EXPECT_TRUE(std::isnan(fits[0].radius_m));  // the base link has no collision geometry
  EXPECT_EQ(fits[1].urdf_links, std::vector<std::string>{"l1"});
  EXPECT_NEAR(fits[1].radius_m, std::sqrt(0.06 * 0.06 + 0.05 * 0.05 + 0.05 * 0.05), kFloatTol);
  EXPECT_LE((fits[2].p1_m - Eigen::Vector3d(0, 0, 0.3)).norm(), 1e-12);
  EXPECT_NEAR(fits[2].radius_m, 0.07, kFloatTol);
}

TEST(FitRadii, UrdfPrimitivesWithOriginsAndScale) {
  // Box 0.2 x 0.1 x 0.1 centred 0.2 up the segment (0,0,0)-(0,0,0.4): corners at 0.1, 0.05 off the
  // axis, inside the ends: sqrt(0.1^2 + 0.05^2). A sphere of 0.1 at 0.45 up: 0.05 beyond the end + 0.1.
  // A mesh scaled by 2 in x: the 0.07 prism becomes 0.14 wide in x.
  TempDir dir;
  dir.file("cyl.stl", ascii_stl(prism(0.07, 0.0, 0.3)));
  const std::string urdf = dir.file("p.urdf", R"(<robot name="p">
  <link name="base"/>
  <link name="a"><collision><origin xyz="0 0 0.2"/><geometry><box size="0.2 0.1 0.1"/></geometry></collision></link>
  <link name="b"><collision><origin xyz="0 0 0.45"/><geometry><sphere radius="0.1"/></geometry></collision></link>
  <link name="c"><collision><geometry><mesh filename="cyl.stl" scale="2 1 1"/></geometry></collision></link>
  <link name="tip"/>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="0"/></joint>
  <joint name="jb" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.4"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="0"/></joint>
  <joint name="jc" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0 0 0.4"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="0"/></joint>
  <joint name="jt" type="fixed"><parent link="c"/><child link="tip"/><origin xyz="0 0 0.3"/></joint>
</robot>)");
  const auto fits = fit_radii(urdf, "");
  ASSERT_EQ(fits.size(), 4u);
  EXPECT_NEAR(fits[1].radius_m, std::hypot(0.1, 0.05), 1e-12);
  EXPECT_NEAR(fits[2].radius_m, 0.05 + 0.1, 1e-12);
  EXPECT_NEAR(fits[3].radius_m, 0.14, kFloatTol);
}

TEST(FitRadii, MissingMeshNamesTheFilename) {
  TempDir dir;
  const std::string urdf = dir.file("m.urdf", R"(<robot name="m">
  <link name="base"/>
  <link name="a"><collision><geometry><mesh filename="package://nowhere/a.stl"/></geometry></collision></link>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="0"/></joint>
</robot>)");
  try {
    fit_radii(urdf, dir.path());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("package://nowhere/a.stl"), std::string::npos) << e.what();
    EXPECT_EQ(e.source(), urdf);
  }
}

bool have_third_party() { return std::filesystem::exists(kThirdParty + "/irb120_3_58.urdf"); }

TEST(FitRadii, ThirdPartyIrb120MeshesGiveDesignRadii) {
  // DESIGN §2's radii enclose the ros-industrial collision meshes around capwatch's segments (link k:
  // joint origin k -> k+1 in link_k's frame; link 6 a sphere at the flange; base about (0,0,0)-(0,0,0.29)).
  if (!have_third_party()) GTEST_SKIP() << "no " << kThirdParty;
  BaseCapsule base;
  base.p1_B = {0, 0, 0.29};
  const auto fits = fit_radii(kThirdParty + "/irb120_3_58.urdf", kThirdParty, "base_link", "tool0", base);
  const std::vector<std::pair<std::string, double>> design{
      {"base", 0.220}, {"link1", 0.117}, {"link2", 0.143}, {"link3", 0.168},
      {"link4", 0.0741}, {"link5", 0.0764}, {"link6", 0.025}};
  ASSERT_EQ(fits.size(), design.size());
  for (std::size_t i = 0; i < design.size(); ++i) {
    EXPECT_EQ(fits[i].component, design[i].first);
    EXPECT_GT(fits[i].num_points, 0u);
    EXPECT_NEAR(fits[i].radius_m, design[i].second, 1e-3) << design[i].first;
  }
}

TEST(FitRadii, AGeometryOutsideTheRadiusDomainIsRefusedNamingItsElement) {
  // A sphere of 1e12 m, and one whose origin is at 1e300 m (an infinite radius): no capsule of the
  // domain encloses them. Before, the first printed a radius no query accepts and the grid rounding
  // of --enclose never ended (k + 1 == k above 2^53); the grid rounding now returns such a value
  // as it is, at once.
  TempDir dir;
  for (const std::string collision :
       {R"(<geometry><sphere radius="1e12"/></geometry>)",
        R"(<origin xyz="1e300 0 0"/><geometry><box size="0.1 0.1 0.1"/></geometry>)"}) {
    const std::string urdf = dir.file("big.urdf", R"(<robot name="big">
  <link name="base"/>
  <link name="a"><collision>)" + collision + R"(</collision></link>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="0"/></joint>
</robot>)");
    try {
      fit_radii(urdf, "");
      FAIL() << "no error for " << collision;
    } catch (const InputError& e) {
      EXPECT_EQ(e.source(), urdf);
      EXPECT_EQ(e.field(), "link 'a' collision 1") << e.what();
      EXPECT_NE(std::string(e.what()).find("outside [0, 1000000] m"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(enclosing_radius_on_grid(1e12, std::nan("")), 1e12);
  EXPECT_EQ(enclosing_radius_on_grid(std::numeric_limits<double>::infinity(), 0.1),
            std::numeric_limits<double>::infinity());
}

TEST(FitRadii, EnclosingRadiusOnGridNeverBelowTheFitNorTheGivenRadius) {
  // Known answers (the IRB 120's link 4 and 6 fits against the old shipped radii), NaN for a body
  // without geometry, and on random point sets: the grid radius, also once printed and read back,
  // holds every point. It would fail if the rounding went down or ignored the given radius.
  EXPECT_EQ(enclosing_radius_on_grid(0.074031653020177432, 0.074), 0.0741);
  EXPECT_EQ(enclosing_radius_on_grid(0.024950279943064386, 0.025), 0.025);
  EXPECT_EQ(enclosing_radius_on_grid(0.0741, std::nan("")), 0.0741);
  EXPECT_EQ(enclosing_radius_on_grid(0.07410000001, std::nan("")), 0.0742);
  EXPECT_TRUE(std::isnan(enclosing_radius_on_grid(std::nan(""), 0.1)));
  Rng rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<Eigen::Vector3d> points;
    for (int k = 0; k < 50; ++k) {
      points.emplace_back(rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.5));
    }
    const Eigen::Vector3d p0(0, 0, 0), p1(0, 0, rng.uniform(0.0, 0.4));
    const double r = enclosing_radius_on_grid(enclosing_radius(points, p0, p1), std::nan(""));
    const double printed = std::stod(format_double(r));
    for (const Eigen::Vector3d& x : points) {
      ASSERT_LE(enclosing_radius(std::span(&x, 1), p0, p1), printed);
    }
    ASSERT_LT(r - enclosing_radius(points, p0, p1), kEnclosingStep_m + 1e-15);
  }
}

TEST(FitRadii, ShippedRadiiEncloseEveryThirdPartyMeshVertex) {
  // The guarantee of the shipped capsule files: every vertex of the ros-industrial collision
  // meshes lies inside its capsule (fit <= shipped radius) for the flange-point model, the base
  // capsule file and the tool-segment model (whose longer link 6 can only enclose more).
  if (!have_third_party()) GTEST_SKIP() << "no " << kThirdParty << ": the meshes are not shipped";
  BaseCapsule base;
  base.p1_B = {0, 0, 0.29};
  const auto fits = fit_radii(kThirdParty + "/irb120_3_58.urdf", kThirdParty, "base_link", "tool0", base);
  ASSERT_EQ(fits.size(), 7u);
  for (const std::string file : {"irb120.capsules.ini", "irb120_with_base.capsules.ini",
                                 "irb120_tool.capsules.ini"}) {
    const CapsuleSpec spec = load_capsule_spec(testing::data_path("robots/" + file), 6);
    if (spec.base) {
      EXPECT_LE(fits[0].radius_m, spec.base->radius_m) << file << " base";
    }
    for (std::size_t k = 0; k < 6; ++k) {
      EXPECT_LE(fits[k + 1].radius_m, spec.link_radius_m[k]) << file << " link" << k + 1;
    }
  }
}

TEST(FitRadii, ThirdPartyLink5AboutTheDhWristSphereNeedsMore) {
  // Under the DH placement link 5 is a sphere at the wrist centre (joint 5's origin); the same
  // mesh then needs 0.0796 m, 3.2 mm more than the shipped 0.0764 (fitted about joint 5 -> joint 6).
  if (!have_third_party()) GTEST_SKIP() << "no " << kThirdParty;
  const auto v = load_mesh_vertices(kThirdParty + "/collision/link_5.stl");
  EXPECT_NEAR(enclosing_radius(v, {0, 0, 0}, {0, 0, 0}), 0.0796, 1e-4);
  EXPECT_NEAR(enclosing_radius(v, {0, 0, 0}, {0.072, 0, 0}), 0.0764, 1e-4);
}

TEST(FitRadii, CapwatchUrdfMatchesThirdPartyFk) {
  // Same joints, same FK: capwatch's irb120.urdf (written from the data sheet) and the ros-industrial
  // description agree on every joint origin, axis and the flange pose over 1000 random poses.
  if (!have_third_party()) GTEST_SKIP() << "no " << kThirdParty;
  const SerialChain ours = load_chain(kUrdf);
  const SerialChain theirs = load_chain(kThirdParty + "/irb120_3_58.urdf", "base_link", "tool0");
  ASSERT_EQ(theirs.num_joints(), 6u);
  FkResult a = ours.make_result(), b = theirs.make_result();
  Rng rng(5);
  for (int s = 0; s < 1000; ++s) {
    std::vector<double> q;
    for (const Joint& j : ours.joints()) q.push_back(rng.uniform(j.lower, j.upper));
    ours.forward(q, a);
    theirs.forward(q, b);
    for (int k = 0; k < 6; ++k) {
      ASSERT_LE((a.p_RJ[k] - b.p_RJ[k]).norm(), 1e-12);
      ASSERT_LE((a.axis_R[k] - b.axis_R[k]).norm(), 1e-12);
    }
    ASSERT_TRUE(a.X_RF.isApprox(b.X_RF, 1e-12));
  }
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(ours.joints()[k].lower, theirs.joints()[k].lower);
    EXPECT_EQ(ours.joints()[k].upper, theirs.joints()[k].upper);
    EXPECT_EQ(ours.joints()[k].velocity, theirs.joints()[k].velocity);
  }
}

TEST(FitRadii, ThirdPartyUrdfIsBranchedWithoutATip) {
  // base_link carries both link_1 and the fixed "base" frame: no single serial chain without a tip.
  if (!have_third_party()) GTEST_SKIP() << "no " << kThirdParty;
  try {
    load_chain(kThirdParty + "/irb120_3_58.urdf");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "tip link");
    EXPECT_NE(std::string(e.what()).find("branches at link 'base_link'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace capwatch::kinematics
