// Forward kinematics of the shipped IRB 120 models: the data-sheet zero pose, hand-worked poses,
// agreement of the DH and URDF conventions, capsule chains, cells and generic chain features.
#include "capwatch/core/error.hpp"
#include "capwatch/core/rng.hpp"
#include "capwatch/kinematics/cell.hpp"
#include "capwatch/kinematics/model_loading.hpp"
#include "kinematics_test_support.hpp"

#include <gtest/gtest.h>

#include <numbers>

namespace capwatch::kinematics {
namespace {

using testing::kCapsules;
using testing::kCell;
using testing::kDh;
using testing::kUrdf;
using testing::TempDir;
constexpr double kPi = std::numbers::pi;
constexpr double kTol = 1e-12;

void expect_near(const Eigen::Vector3d& actual, const Eigen::Vector3d& expected, double tol,
                 const std::string& what) {
  EXPECT_LE((actual - expected).norm(), tol)
      << what << ": got " << actual.transpose() << ", expected " << expected.transpose();
}

std::vector<double> random_q(const SerialChain& chain, Rng& rng) {
  std::vector<double> q;
  for (const Joint& j : chain.joints()) q.push_back(rng.uniform(j.lower, j.upper));
  return q;
}

/// Joint origins and the flange with coincident points merged.
std::vector<Eigen::Vector3d> distinct_points(const FkResult& fk, double tol) {
  std::vector<Eigen::Vector3d> all(fk.p_RJ.begin(), fk.p_RJ.end());
  all.push_back(fk.X_RF.translation());
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector3d& p : all) {
    if (out.empty() || (out.back() - p).norm() > tol) out.push_back(p);
  }
  return out;
}

TEST(Fk, UrdfZeroPosePutsFlangeAtDataSheetPosition) {
  // DESIGN §2: at q = 0 the IRB 120 flange is at (0.374, 0, 0.630) m.
  const SerialChain chain = load_chain(kUrdf);
  FkResult fk = chain.make_result();
  chain.forward(std::vector<double>(6, 0.0), fk);
  expect_near(fk.X_RF.translation(), {0.374, 0, 0.630}, kTol, "flange");
  const Eigen::Vector3d origins[6] = {{0, 0, 0},        {0, 0, 0.29},      {0, 0, 0.56},
                                      {0, 0, 0.63},     {0.302, 0, 0.63},  {0.374, 0, 0.63}};
  for (int k = 0; k < 6; ++k) expect_near(fk.p_RJ[k], origins[k], kTol, "joint " + std::to_string(k + 1));
}

TEST(Fk, DhZeroPosePutsFlangeAtDataSheetPosition) {
  const SerialChain chain = load_chain(kDh);
  FkResult fk = chain.make_result();
  chain.forward(std::vector<double>(6, 0.0), fk);
  expect_near(fk.X_RF.translation(), {0.374, 0, 0.630}, kTol, "flange");
  // DH puts joints 5 and 6 at the wrist centre.
  expect_near(fk.p_RJ[4], {0.302, 0, 0.63}, kTol, "joint 5");
  expect_near(fk.p_RJ[5], {0.302, 0, 0.63}, kTol, "joint 6");
}

TEST(Fk, HandWorkedPosesMatchInBothConventions) {
  // Worked by hand from the joint origins: R_y(t) z = (sin t, 0, cos t), R_y(t) x = (cos t, 0, -sin t).
  struct Case {
    std::vector<double> q;
    Eigen::Vector3d wrist, flange;
  };
  const Case cases[] = {
      // q1 = 90 deg: the arm turns to +y.
      {{kPi / 2, 0, 0, 0, 0, 0}, {0, 0.302, 0.63}, {0, 0.374, 0.63}},
      // q2 = 90 deg: upper arm along +x, forearm pointing down.
      {{0, kPi / 2, 0, 0, 0, 0}, {0.34, 0, 0.29 - 0.302}, {0.34, 0, 0.29 - 0.374}},
      // q3 = -90 deg: forearm pointing up, elbow offset to -x.
      {{0, 0, -kPi / 2, 0, 0, 0}, {-0.07, 0, 0.56 + 0.302}, {-0.07, 0, 0.56 + 0.374}},
      // q5 = 90 deg: flange 0.072 below the wrist centre.
      {{0, 0, 0, 0, kPi / 2, 0}, {0.302, 0, 0.63}, {0.302, 0, 0.63 - 0.072}},
      // q4 and q6 turn about axes through the flange origin: it stays put.
      {{0, 0, 0, 1.0, 0, -2.0}, {0.302, 0, 0.63}, {0.374, 0, 0.63}},
  };
  for (const std::string& model : {kUrdf, kDh}) {
    const SerialChain chain = load_chain(model);
    FkResult fk = chain.make_result();
    for (const Case& c : cases) {
      chain.forward(c.q, fk);
      expect_near(fk.p_RJ[4], c.wrist, kTol, model + " wrist");
      expect_near(fk.X_RF.translation(), c.flange, kTol, model + " flange");
    }
  }
}

TEST(Fk, DhAndUrdfAgreeOnDistinctPointsAndAxes) {
  // The two conventions place one zero-length segment differently (DH: joints 5 and 6 at the wrist
  // centre; URDF: joint 6 at the flange) but must give the same distinct points, the same joint
  // axes, and the same approach direction (DH flange z = URDF flange x), over 2000 random poses.
  const SerialChain urdf = load_chain(kUrdf);
  const SerialChain dh = load_chain(kDh);
  FkResult fu = urdf.make_result();
  FkResult fd = dh.make_result();
  Rng rng(2024);
  for (int s = 0; s < 2000; ++s) {
    const std::vector<double> q = random_q(urdf, rng);
    urdf.forward(q, fu);
    dh.forward(q, fd);
    const auto pu = distinct_points(fu, kTol);
    const auto pd = distinct_points(fd, kTol);
    ASSERT_EQ(pu.size(), 6u);
    ASSERT_EQ(pd.size(), 6u);
    for (std::size_t i = 0; i < pu.size(); ++i) expect_near(pu[i], pd[i], kTol, "point");
    for (int k = 0; k < 6; ++k) expect_near(fu.axis_R[k], fd.axis_R[k], kTol, "axis");
    expect_near(fu.X_RF.linear().col(0), fd.X_RF.linear().col(2), kTol, "approach");
  }
}

TEST(Fk, WorldFrameIsBaseFrameMovedByBasePose) {
  const SerialChain chain = load_chain(kUrdf);
  FkResult fb = chain.make_result();
  FkResult fw = chain.make_result();
  const Eigen::Isometry3d X_WB = pose_from_xyz_rpy({0.3, -0.2, 0.1}, {0.1, -0.4, 2.0});
  Rng rng(7);
  for (int s = 0; s < 100; ++s) {
    const auto q = random_q(chain, rng);
    chain.forward(q, fb);
    chain.forward(q, X_WB, fw);
    for (int k = 0; k < 6; ++k) {
      expect_near(fw.p_RJ[k], X_WB * fb.p_RJ[k], kTol, "origin");
      expect_near(fw.axis_R[k], X_WB.linear() * fb.axis_R[k], kTol, "axis");
    }
    EXPECT_TRUE(fw.X_RF.isApprox(X_WB * fb.X_RF, kTol));
  }
}

TEST(Fk, PrismaticContinuousAndFixedJointsOfAUrdf) {
  // A slider along x carrying a continuous turntable about z, with a fixed 0.5 m mast between.
  TempDir dir;
  const std::string urdf = dir.file("slider.urdf", R"(<robot name="s">
  <link name="base"/><link name="carriage"/><link name="mast"/><link name="table"/><link name="tip"/>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="carriage"/>
    <origin xyz="0 0 0.1"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" velocity="0.5" effort="0"/></joint>
  <joint name="mount" type="fixed"><parent link="carriage"/><child link="mast"/><origin xyz="0 0 0.5"/></joint>
  <joint name="turn" type="continuous"><parent link="mast"/><child link="table"/><axis xyz="0 0 1"/></joint>
  <joint name="end" type="fixed"><parent link="table"/><child link="tip"/><origin xyz="0.2 0 0"/></joint>
</robot>)");
  const SerialChain chain = load_chain(urdf);
  ASSERT_EQ(chain.num_joints(), 2u);
  EXPECT_EQ(chain.joints()[1].type, JointType::continuous);
  EXPECT_DOUBLE_EQ(chain.joints()[0].velocity, 0.5);
  FkResult fk = chain.make_result();
  chain.forward(std::vector<double>{0.3, kPi / 2}, fk);
  expect_near(fk.p_RJ[0], {0, 0, 0.1}, kTol, "slide origin (fixed in the base)");
  expect_near(fk.p_RJ[1], {0.3, 0, 0.6}, kTol, "turntable origin");
  expect_near(fk.X_RF.translation(), {0.3, 0.2, 0.6}, kTol, "tip");
  chain.check_joint_values(std::vector<double>{0.3, 19.0}, true, "t", "q");  // continuous: no limits
}

TEST(Fk, ModifiedDhMatchesStandardDhOfTheSameArm) {
  // A planar 2R arm (links 0.4 and 0.3): Craig's table puts a_{i-1} on row i and needs a flange
  // offset for the last link; both must give the same tip.
  TempDir dir;
  const char* joint = "[joint]\ntype = revolute\nlower_rad = -3\nupper_rad = 3\nvelocity_rad_s = 1\n";
  const std::string standard = dir.file(
      "std.ini", std::string("[robot]\nname = p\nconvention = standard\n") + joint +
                     "a_m = 0.4\nalpha_rad = 0\nd_m = 0\ntheta_rad = 0\n" + joint +
                     "a_m = 0.3\nalpha_rad = 0\nd_m = 0\ntheta_rad = 0\n");
  const std::string modified = dir.file(
      "mod.ini", std::string("[robot]\nname = p\nconvention = modified\n") + joint +
                     "a_m = 0\nalpha_rad = 0\nd_m = 0\ntheta_rad = 0\n" + joint +
                     "a_m = 0.4\nalpha_rad = 0\nd_m = 0\ntheta_rad = 0\n[flange]\nxyz_m = 0.3, 0, 0\n");
  const SerialChain a = load_chain(standard);
  const SerialChain b = load_chain(modified);
  FkResult fa = a.make_result();
  FkResult fb = b.make_result();
  const std::vector<double> q{0.7, -1.1};
  a.forward(q, fa);
  b.forward(q, fb);
  const Eigen::Vector3d tip(0.4 * std::cos(0.7) + 0.3 * std::cos(0.7 - 1.1),
                            0.4 * std::sin(0.7) + 0.3 * std::sin(0.7 - 1.1), 0);
  expect_near(fa.X_RF.translation(), tip, kTol, "standard");
  expect_near(fb.X_RF.translation(), tip, kTol, "modified");
  expect_near(fa.p_RJ[1], fb.p_RJ[1], kTol, "elbow");
}

TEST(CapsuleChain, ZeroLengthLinkIsWhereEachConventionPutsIt) {
  // URDF: link 6 (joint 6 -> flange) is a sphere at the flange; DH: link 5 (joint 5 -> joint 6) is a
  // sphere at the wrist centre. Radii follow the physical link in both.
  const RobotModel urdf = RobotModel::load(kUrdf, kCapsules);
  const RobotModel dh = RobotModel::load(kDh, kCapsules);
  EXPECT_EQ(urdf.zero_length_links(), (std::vector<bool>{false, false, false, false, false, true}));
  EXPECT_EQ(dh.zero_length_links(), (std::vector<bool>{false, false, false, false, true, false}));
  FkResult fk = urdf.chain().make_result();
  urdf.chain().forward(std::vector<double>(6, 0.0), fk);
  std::vector<Capsule> c(urdf.num_capsules());
  urdf.capsules(fk, c);
  expect_near(c[5].p0_W, c[5].p1_W, 0.0, "link6 sphere");
  EXPECT_DOUBLE_EQ(c[5].radius_m, 0.025);
  expect_near(c[3].p0_W, {0, 0, 0.63}, kTol, "link4 start");
  expect_near(c[3].p1_W, {0.302, 0, 0.63}, kTol, "link4 end");
  using P = std::pair<std::size_t, std::size_t>;
  EXPECT_EQ(urdf.adjacent_capsules(), (std::vector<P>{{0, 1}, {1, 2}, {2, 3}, {3, 4}, {4, 5}}));
  // Across DH's wrist sphere, link 4 and link 6 share the wrist centre.
  EXPECT_EQ(dh.adjacent_capsules(), (std::vector<P>{{0, 1}, {1, 2}, {2, 3}, {3, 4}, {3, 5}, {4, 5}}));
}

TEST(CapsuleChain, ToolAndBaseCapsules) {
  TempDir dir;
  const std::string spec = dir.file("c.ini", testing::kToolAndBaseCapsules);
  const RobotModel model = RobotModel::load(kUrdf, spec);
  EXPECT_EQ(model.capsule_names(),
            (std::vector<std::string>{"link1", "link2", "link3", "link4", "link5", "link6", "tool", "base"}));
  FkResult fk = model.chain().make_result();
  const Eigen::Isometry3d X_WB = pose_from_xyz_rpy({1, 0, 0}, {0, 0, kPi});
  model.chain().forward(std::vector<double>{0, 0, 0, 0, kPi / 2, 0}, X_WB, fk);
  std::vector<Capsule> c(model.num_capsules());
  model.capsules(fk, c);
  // q5 = 90 deg points the flange down: the tool hangs below it.
  expect_near(c[6].p0_W, {1 - 0.302, 0, 0.558}, kTol, "tool start");
  expect_near(c[6].p1_W, {1 - 0.302, 0, 0.558 - 0.15}, kTol, "tool tip");
  expect_near(c[7].p1_W, {1, 0, 0.29}, kTol, "base capsule in the world");
  using P = std::pair<std::size_t, std::size_t>;
  // Tool index 6, base index 7; the tool touches link 5 across the link-6 sphere.
  EXPECT_EQ(model.adjacent_capsules(),
            (std::vector<P>{{0, 7}, {0, 1}, {1, 2}, {2, 3}, {3, 4}, {4, 5}, {4, 6}, {5, 6}}));
}

TEST(CapsuleChain, ToolSegmentAsLinkSixOfTheShippedVariant) {
  // irb120_tool.capsules.ini: link 6 runs from the flange 0.1 m along the approach axis instead of
  // being a sphere there. Known answers: at q = 0 the flange is at (0.374, 0, 0.63) with the
  // approach axis +x; at q5 = 90 deg it points down from (0.302, 0, 0.558). Link 6 is no longer a
  // sphere, so nothing becomes adjacent across it, and the component names stay those of the
  // flange-point model (the two cells' pairs compare one to one).
  const RobotModel tool = RobotModel::load(kUrdf, testing::data_path("robots/irb120_tool.capsules.ini"));
  EXPECT_DOUBLE_EQ(tool.capsule_spec().last_link_extension_m, 0.1);
  EXPECT_EQ(tool.zero_length_links(), std::vector<bool>(6, false));
  EXPECT_EQ(tool.capsule_names(), RobotModel::load(kUrdf, kCapsules).capsule_names());
  using P = std::pair<std::size_t, std::size_t>;
  EXPECT_EQ(tool.adjacent_capsules(), (std::vector<P>{{0, 1}, {1, 2}, {2, 3}, {3, 4}, {4, 5}}));
  FkResult fk = tool.chain().make_result();
  std::vector<Capsule> c(tool.num_capsules());
  tool.chain().forward(std::vector<double>(6, 0.0), fk);
  tool.capsules(fk, c);
  expect_near(c[5].p0_W, {0.374, 0, 0.63}, kTol, "link6 start (q = 0)");
  expect_near(c[5].p1_W, {0.474, 0, 0.63}, kTol, "link6 tip (q = 0)");
  EXPECT_DOUBLE_EQ(c[5].radius_m, 0.025);
  tool.chain().forward(std::vector<double>{0, 0, 0, 0, kPi / 2, 0}, fk);
  tool.capsules(fk, c);
  expect_near(c[5].p0_W, {0.302, 0, 0.558}, kTol, "link6 start (q5 = 90 deg)");
  expect_near(c[5].p1_W, {0.302, 0, 0.458}, kTol, "link6 tip (q5 = 90 deg)");
  // Joint 6 turns the tool about its own axis: the segment does not move.
  tool.chain().forward(std::vector<double>{0, 0, 0, 0, kPi / 2, 1.0}, fk);
  tool.capsules(fk, c);
  expect_near(c[5].p1_W, {0.302, 0, 0.458}, kTol, "link6 tip (q6 = 1 rad)");
}

TEST(CapsuleChain, LastLinkExtensionIsCheckedAndExcludesATool) {
  // A negative or non-finite extension, and an extension beside a [tool] section (two tools on one
  // flange), are errors naming the file and the key.
  TempDir dir;
  const std::string links = "[links]\nlink1_radius_m = 0.1\nlink2_radius_m = 0.1\n"
                            "link3_radius_m = 0.1\nlink4_radius_m = 0.1\nlink5_radius_m = 0.1\n"
                            "link6_radius_m = 0.1\n";
  for (const std::string& extra :
       {std::string("last_link_extension_m = -0.1\n"), std::string("last_link_extension_m = nan\n"),
        std::string("last_link_extension_m = 0.1\n[tool]\nlength_m = 0.1\nradius_m = 0.03\n")}) {
    const std::string spec = dir.file("bad.ini", links + extra);
    try {
      RobotModel::load(kUrdf, spec);
      ADD_FAILURE() << "accepted: " << extra;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("last_link_extension_m"), std::string::npos) << e.what();
    }
  }
}

TEST(CapsuleChain, ToolLengthAndBaseCoordinatesAreInTheirRange) {
  // A tool of 1e7 m (or 1e300 m, inf) or a base capsule point 1e9 m away would put capsules
  // outside the query domain: every cycle would be invalid input, and the ground truth would see
  // no contact where there is one. Each is refused with the file, the line and the key.
  TempDir dir;
  const std::string links = "[links]\nlink1_radius_m = 0.1\nlink2_radius_m = 0.1\n"
                            "link3_radius_m = 0.1\nlink4_radius_m = 0.1\nlink5_radius_m = 0.1\n"
                            "link6_radius_m = 0.1\n";
  struct Case {
    std::string extra, field;
    long line;
    std::string why;
  };
  const Case cases[] = {
      {"[tool]\nlength_m = 1e7\nradius_m = 0.03\n", "[tool] length_m", 9, "outside [0, 1000] m"},
      {"[tool]\nlength_m = inf\nradius_m = 0.03\n", "[tool] length_m", 9, "not finite"},
      {"[tool]\nlength_m = -0.1\nradius_m = 0.03\n", "[tool] length_m", 9, "outside [0, 1000] m"},
      {"[base]\np0_m = 0, 0, 0\np1_m = 0, 0, 1e9\nradius_m = 0.1\n", "[base] p1_m", 10,
       "outside [-1000, 1000] m"},
      {"[base]\np0_m = -1001, 0, 0\np1_m = 0, 0, 0.3\nradius_m = 0.1\n", "[base] p0_m", 9,
       "outside [-1000, 1000] m"},
  };
  for (const Case& c : cases) {
    const std::string spec = dir.file("bad.ini", links + c.extra);
    try {
      RobotModel::load(kUrdf, spec);
      ADD_FAILURE() << "accepted: " << c.extra;
    } catch (const InputError& e) {
      EXPECT_EQ(e.source(), spec);
      EXPECT_EQ(e.line(), c.line) << e.what();
      EXPECT_EQ(e.field(), c.field) << e.what();
      EXPECT_NE(std::string(e.what()).find(c.why), std::string::npos) << e.what();
    }
  }
  // The bounds themselves are inside.
  const std::string edge = dir.file(
      "edge.ini", links + "[tool]\nlength_m = 1000\nradius_m = 0.03\n[base]\np0_m = -1000, 0, 0\n"
                          "p1_m = 0, 0, 1000\nradius_m = 0.1\n");
  EXPECT_NO_THROW(RobotModel::load(kUrdf, edge));
}

TEST(Cell, DefaultCellPlacesRobotsFacingEachOther) {
  Cell cell = Cell::load(kCell);
  ASSERT_EQ(cell.robots().size(), 2u);
  EXPECT_EQ(cell.num_joints(), 12u);
  EXPECT_EQ(cell.num_components(), 12u);
  EXPECT_EQ(cell.component_names()[2], "r1.link3");
  EXPECT_EQ(cell.component_names()[11], "r2.link6");
  EXPECT_EQ(cell.component_index("r2.link1"), 6u);
  EXPECT_FALSE(cell.component_index("r3.link1"));
  std::vector<Capsule> c = cell.make_capsule_buffer();
  kinematics::CellState fk_state = cell.make_state();
  cell.capsules_W(std::vector<double>(12, 0.0), fk_state, c);
  expect_near(c[5].p1_W, {0.374, 0, 0.630}, kTol, "r1 flange");
  expect_near(c[11].p1_W, {0.626, 0, 0.630}, kTol, "r2 flange");
  expect_near(c[6].p0_W, {1, 0, 0}, kTol, "r2 base");
  EXPECT_EQ(cell.adjacent_pairs().size(), 10u);
  EXPECT_TRUE(cell.adjacent(7, 6));
  EXPECT_FALSE(cell.adjacent(5, 6));  // r1.link6 and r2.link1: different robots
  EXPECT_EQ(cell.upper_limits()[8], 1.22173);  // r2 joint 3
  EXPECT_EQ(cell.velocity_limits()[11], 7.33038);
}

TEST(Cell, CapsulesMatchEachRobotsOwnFk) {
  // capsules_W is the per-robot FK in the world frame, robots in file order: the same points to the
  // rounding of its sines and cosines (sin_cos, within 2 ulp of the C library's that the chain's
  // FK uses), far below a nanometre.
  Cell cell = Cell::load(kCell);
  const RobotModel model = RobotModel::load(kUrdf, kCapsules);
  FkResult fk = model.chain().make_result();
  std::vector<Capsule> cell_caps = cell.make_capsule_buffer();
  std::vector<Capsule> robot_caps(6);
  Rng rng(3);
  for (int s = 0; s < 100; ++s) {
    std::vector<double> q;
    for (std::size_t j = 0; j < 12; ++j) q.push_back(rng.uniform(cell.lower_limits()[j], cell.upper_limits()[j]));
    {
      kinematics::CellState fk_state = cell.make_state();
      cell.capsules_W(q, fk_state, cell_caps);
    }
    for (std::size_t r = 0; r < 2; ++r) {
      model.chain().forward(std::span<const double>(q).subspan(6 * r, 6), cell.robots()[r].X_WB, fk);
      model.capsules(fk, robot_caps);
      for (std::size_t k = 0; k < 6; ++k) {
        expect_near(cell_caps[6 * r + k].p0_W, robot_caps[k].p0_W, 1e-14, "p0");
        expect_near(cell_caps[6 * r + k].p1_W, robot_caps[k].p1_W, 1e-14, "p1");
      }
    }
  }
}

TEST(Cell, JointValueChecksNameRobotAndJoint) {
  const Cell cell = Cell::load(kCell);
  std::vector<double> q(12, 0.0);
  q[8] = 1.5;  // r2 joint_3, upper limit 1.22173
  try {
    cell.check_joint_values(q, true, "traj.csv", "q");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "q[8] (r2.joint_3)");
  }
  q[8] = std::nan("");
  EXPECT_THROW(cell.check_joint_values(q, false, "traj.csv", "q"), InputError);
  EXPECT_THROW(cell.check_joint_values(std::vector<double>(11, 0.0), false, "t", "q"), InputError);
}

}  // namespace
}  // namespace capwatch::kinematics

namespace capwatch::kinematics {
namespace {

// A cell file in dir with the given robots lines (model, capsules, base) for the fast-path tests.
std::string write_cell(const TempDir& dir, const std::string& model, const std::string& capsules) {
  return dir.file("cell.ini", "[robot]\nname = a\nmodel = " + model + "\ncapsules = " + capsules +
                                  "\nbase_xyz_m = 0.1, -0.2, 0.05\nbase_rpy_rad = 0.1, 0.2, 0.3\n"
                                  "[robot]\nname = b\nmodel = " + model + "\ncapsules = " +
                                  capsules + "\nbase_xyz_m = 1, 0, 0\nbase_rpy_rad = 0, 0, 3.1\n");
}

double worst_fast_vs_generic(const Cell& cell, int configurations, std::uint64_t seed) {
  CellState state = cell.make_state();
  std::vector<Capsule> fast = cell.make_capsule_buffer(), generic = cell.make_capsule_buffer();
  Rng rng(seed);
  double worst_m = 0.0;
  for (int s = 0; s < configurations; ++s) {
    std::vector<double> q;
    for (std::size_t j = 0; j < cell.num_joints(); ++j) {
      q.push_back(rng.uniform(cell.lower_limits()[j], cell.upper_limits()[j]));
    }
    cell.capsules_W(q, state, fast);
    cell.capsules_W_generic(q, state, generic);
    for (std::size_t i = 0; i < fast.size(); ++i) {
      EXPECT_EQ(fast[i].radius_m, generic[i].radius_m);
      worst_m = std::max({worst_m, (fast[i].p0_W - generic[i].p0_W).norm(),
                          (fast[i].p1_W - generic[i].p1_W).norm()});
    }
  }
  return worst_m;
}

TEST(CellFastPath, AgreesWithTheGenericFkOnEveryShippedModel) {
  // The fast path of capsules_W (folded fixed transforms, origins only, one sincos per joint, the
  // last turn skipped) gives the generic FK's capsules to 1e-12 m in 2000 random configurations of
  // the URDF and DH models, with a base capsule, with link 6 carrying a tool segment
  // (last_link_extension_m), tilted bases and the DH model's fixed rotations; and on the shipped
  // cells.
  TempDir dir;
  const std::string with_base = testing::data_path("robots/irb120_with_base.capsules.ini");
  const std::string extended = testing::data_path("robots/irb120_tool.capsules.ini");
  for (const auto& [model, capsules] : std::vector<std::pair<std::string, std::string>>{
           {kUrdf, kCapsules}, {kDh, kCapsules}, {kUrdf, with_base}, {kDh, with_base},
           {kUrdf, extended}, {kDh, extended}}) {
    const Cell cell = Cell::load(write_cell(dir, model, capsules));
    EXPECT_LE(worst_fast_vs_generic(cell, 2000, 11), 1e-12) << model << " " << capsules;
  }
  EXPECT_LE(worst_fast_vs_generic(Cell::load(kCell), 2000, 12), 1e-12) << kCell;
  const std::string tool_cell = testing::data_path("cells/two_irb120_tool.ini");
  EXPECT_LE(worst_fast_vs_generic(Cell::load(tool_cell), 2000, 13), 1e-12) << tool_cell;
}

TEST(CellFastPath, KnownAnswersAtHandWorkedPoses) {
  // The fast path at poses worked by hand for the default cell: the zero pose (flanges 0.374 m out,
  // 0.630 m up), joint 1 at +90 degrees (the arm turned onto +y), joint 2 at +90 degrees (the upper
  // arm laid along +x: link 2 ends 0.27 m out at the shoulder height of 0.29 m).
  const Cell cell = Cell::load(kCell);
  CellState state = cell.make_state();
  std::vector<Capsule> c = cell.make_capsule_buffer();
  std::vector<double> q(12, 0.0);
  cell.capsules_W(q, state, c);
  expect_near(c[5].p1_W, {0.374, 0, 0.630}, kTol, "r1 flange at zero");
  expect_near(c[11].p1_W, {0.626, 0, 0.630}, kTol, "r2 flange at zero");
  q[0] = kPi / 2;
  cell.capsules_W(q, state, c);
  expect_near(c[5].p1_W, {0, 0.374, 0.630}, kTol, "r1 flange, joint 1 at 90 degrees");
  q[0] = 0.0;
  q[1] = kPi / 2;
  cell.capsules_W(q, state, c);
  expect_near(c[1].p1_W, {0.270, 0, 0.290}, kTol, "r1 elbow, joint 2 at 90 degrees");
  EXPECT_LE(worst_fast_vs_generic(cell, 1, 5), 1e-12);
}

}  // namespace
}  // namespace capwatch::kinematics
