// Configuration batches: the capsules of every configuration in a batch are capsules_W's, and
// every pair's signed distance (in lanes with `exact`, from the lean batch otherwise) is the
// scalar cycle's per-pair `exact` distance (to 1e-12 m) and `reference`'s (to 1e-12 m), for
// batches of 1 to 8 configurations; the lane FK agrees with capsules_W on every SIMD target.
#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/exact_simd.hpp"
#include "capwatch/backends/paper.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/rng.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/kinematics/config_batch.hpp"
#include "kinematics_test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iostream>

namespace capwatch::kinematics {
namespace {

using testing::kCell;

std::vector<double> random_configurations(const Cell& cell, std::size_t count, Rng& rng) {
  std::vector<double> q;
  for (std::size_t c = 0; c < count; ++c) {
    for (std::size_t j = 0; j < cell.num_joints(); ++j) {
      q.push_back(rng.uniform(cell.lower_limits()[j], cell.upper_limits()[j]));
    }
  }
  return q;
}

TEST(ConfigurationBatch, MatchesTheScalarCycleInEveryConfiguration) {
  // 442 random configurations of the default cell in batches of 1..8: the capsules are bit-equal
  // to capsules_W of each configuration, and each candidate pair' distance agrees with
  // exact's and reference's per-pair distance to 1e-12 m.
  const Cell cell = Cell::load(kCell);
  const std::vector<PairIndex> pairs = load_candidates(cell, "");
  ConfigurationBatch batch(cell, pairs);
  ASSERT_EQ(batch.max_configurations(), kConfigurationsPerBatch);
  ExactBackend exact, scalar;
  ReferenceBackend reference;
  CellState state = cell.make_state();
  std::vector<Capsule> caps = cell.make_capsule_buffer();
  Rng rng(7);
  double worst_exact_m = 0.0, worst_reference_m = 0.0;
  std::size_t checked = 0;
  for (std::size_t round = 0; round < 100; ++round) {
    const std::size_t count = 1 + round % kConfigurationsPerBatch;
    const std::vector<double> q = random_configurations(cell, count, rng);
    batch.set_configurations(q);
    ASSERT_EQ(batch.count(), count);
    std::vector<double> d(count * pairs.size());
    batch.signed_distances(exact, d);
    EXPECT_EQ(batch.ran_in_lanes(), !exact_simd_targets().empty());
    for (std::size_t c = 0; c < count; ++c) {
      cell.capsules_W(std::span<const double>(q).subspan(c * cell.num_joints(), cell.num_joints()),
                      state, caps);
      for (std::size_t i = 0; i < caps.size(); ++i) {
        EXPECT_EQ(batch.capsule(c, i).p0_W, caps[i].p0_W);
        EXPECT_EQ(batch.capsule(c, i).p1_W, caps[i].p1_W);
      }
      for (std::size_t k = 0; k < pairs.size(); ++k) {
        const Capsule& a = caps[pairs[k].a];
        const Capsule& b = caps[pairs[k].b];
        const double got = d[c * pairs.size() + k];
        ASSERT_FALSE(std::isnan(got));
        worst_exact_m = std::max(worst_exact_m, std::abs(got - scalar.distance(a, b).distance_m));
        worst_reference_m =
            std::max(worst_reference_m, std::abs(got - reference.distance(a, b).distance_m));
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 442u * pairs.size());
  EXPECT_LE(worst_exact_m, 1e-12);
  EXPECT_LE(worst_reference_m, 1e-12);
}

std::vector<Cell> lane_cells() {
  // The shipped cells with links only, a tool, static bases, and a DH model (whose joint frames
  // turn: the fixed rotations of the lane FK).
  std::vector<Cell> cells;
  cells.push_back(Cell::load(kCell));
  cells.push_back(Cell::load(testing::data_path("cells/two_irb120_tool.ini")));
  std::vector<CellRobot> robots;
  robots.push_back({"a", RobotModel::load(testing::kDh, testing::data_path("robots/irb120_with_base.capsules.ini")),
                    Eigen::Isometry3d::Identity()});
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.translate(Eigen::Vector3d(0.9, 0.2, 0.0)).rotate(Eigen::AngleAxisd(2.5, Eigen::Vector3d::UnitZ()));
  robots.push_back({"b", RobotModel::load(testing::kUrdf, testing::data_path("robots/irb120_tool.capsules.ini")),
                    X_WB});
  cells.emplace_back("dh+urdf", std::move(robots));
  return cells;
}

// A base pose on a circle of `radius` about the world z axis at angle a, height z, turned by `turn`
// about `axis` (normalised here): the bases of the test cells below.
Eigen::Isometry3d base_on_circle(double radius, double a, double z, double turn,
                                 const Eigen::Vector3d& axis) {
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.translate(Eigen::Vector3d(radius * std::cos(a), radius * std::sin(a), z))
      .rotate(Eigen::AngleAxisd(turn, axis.normalized()));
  return X_WB;
}

// A robot model from the texts of its URDF and its capsule file (written to a scratch folder).
RobotModel model_of(const std::string& name, const std::string& urdf, const std::string& capsules) {
  const testing::TempDir dir;
  return RobotModel::load(dir.file(name + ".urdf", urdf),
                          dir.file(name + ".capsules.ini", capsules));
}

// A cell of robots of three models around a circle, bases tilted (each model a lane group of its
// own): `extended` of the URDF model whose link 6 carries a tool segment (last_link_extension_m),
// `based` of the DH model (fixed joint rotations) with a base capsule, and `tooled` of the URDF
// model with a tool capsule and a base capsule.
Cell mixed_cell(std::size_t extended, std::size_t based, std::size_t tooled) {
  const testing::TempDir dir;
  const std::string tool_spec = dir.file("tool.capsules.ini", testing::kToolAndBaseCapsules);
  const RobotModel models[3] = {
      RobotModel::load(testing::kUrdf, testing::data_path("robots/irb120_tool.capsules.ini")),
      RobotModel::load(testing::kDh, testing::data_path("robots/irb120_with_base.capsules.ini")),
      RobotModel::load(testing::kUrdf, tool_spec)};
  std::vector<CellRobot> robots;
  const std::size_t total = extended + based + tooled;
  for (std::size_t r = 0; r < total; ++r) {
    const double a = 0.7 * static_cast<double>(r);
    const RobotModel& model = models[r < extended ? 0 : r < extended + based ? 1 : 2];
    robots.push_back({"r" + std::to_string(r), model,
                      base_on_circle(1.5, a, 0.01 * static_cast<double>(r), a + 3.0,
                                     Eigen::Vector3d(0.1, -0.2, 1.0))});
  }
  return Cell("mixed", std::move(robots));
}

// A cell that interleaves two models, neither of which the lanes take: `odd`, a slider carrying
// a turn about a general axis and a turn about z whose flange is off that axis (so the last turn
// is walked), with a tool and a base capsule, and the IRB 120 of the URDF. Robots odd, irb, odd,
// irb, irb: the twos are robots 0 and 2 (with a robot of another model, and other joint and
// component offsets, between them) and 1 and 3; robot 4 walks alone.
Cell interleaved_cell() {
  const RobotModel odd = model_of("odd", R"(<robot name="odd">
  <link name="base"/><link name="carriage"/><link name="arm"/><link name="hand"/><link name="tip"/>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="carriage"/>
    <origin xyz="0 0 0.1"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" velocity="0.5" effort="0"/></joint>
  <joint name="tilt" type="revolute"><parent link="carriage"/><child link="arm"/>
    <origin xyz="0 0 0.4"/><axis xyz="0.6 0 0.8"/><limit lower="-3" upper="3" velocity="1" effort="0"/></joint>
  <joint name="turn" type="revolute"><parent link="arm"/><child link="hand"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="0"/></joint>
  <joint name="flange" type="fixed"><parent link="hand"/><child link="tip"/><origin xyz="0.2 0.05 0"/></joint>
</robot>)",
                                  R"([links]
link1_radius_m = 0.12
link2_radius_m = 0.09
link3_radius_m = 0.05
[tool]
length_m = 0.1
radius_m = 0.02
[base]
p0_m = 0,0,0
p1_m = 0,0,0.1
radius_m = 0.15
)");
  const RobotModel irb =
      RobotModel::load(testing::kUrdf, testing::data_path("robots/irb120.capsules.ini"));
  std::vector<CellRobot> robots;
  for (int r = 0; r < 5; ++r) {
    const double a = 1.3 * r;
    robots.push_back({"r" + std::to_string(r), r == 0 || r == 2 ? odd : irb,
                      base_on_circle(1.2, a, 0.02 * r, a, Eigen::Vector3d(0.1, 0.3, 1.0))});
  }
  return Cell("interleaved", std::move(robots));
}

// `count` robots of a six-joint arm whose every joint origin is rotated and offset on all three
// axes (every row of every fixed transform has three non-zero terms, which the shipped models
// never have), its joints about coordinate axes of their frames (so that the lanes take it), a
// tool, bases around a circle.
Cell tilted_cell(std::size_t count, int joints = 6) {
  std::string urdf = R"(<robot name="tilted"><link name="l0"/>)";
  const char* axes[6] = {"0 0 1", "0 1 0", "0 -1 0", "1 0 0", "0 1 0", "-1 0 0"};
  std::string radii = "[links]\n";
  for (int j = 1; j <= joints; ++j) {
    const double k = 0.1 * ((j - 1) % 6 + 1);
    urdf += "<link name=\"l" + std::to_string(j) + "\"/><joint name=\"j" + std::to_string(j) +
            "\" type=\"revolute\"><parent link=\"l" + std::to_string(j - 1) +
            "\"/><child link=\"l" + std::to_string(j) + "\"/><origin xyz=\"" +
            std::to_string(0.03 + k * 0.1) + " " + std::to_string(-0.02 - k * 0.05) + " " +
            std::to_string(0.15 + k * 0.2) + "\" rpy=\"" + std::to_string(0.3 - k) + " " +
            std::to_string(0.2 + k) + " " + std::to_string(-0.4 + k) + "\"/><axis xyz=\"" +
            axes[(j - 1) % 6] + "\"/><limit lower=\"-3\" upper=\"3\" velocity=\"1\" effort=\"0\"/></joint>";
    radii += "link" + std::to_string(j) + "_radius_m = " + std::to_string(0.11 - 0.01 * ((j - 1) % 6 + 1)) + "\n";
  }
  urdf += "<link name=\"tip\"/><joint name=\"flange\" type=\"fixed\"><parent link=\"l" +
          std::to_string(joints) + "\"/>"
          R"(<child link="tip"/><origin xyz="0.05 0.04 0.03" rpy="0.1 0.2 0.3"/></joint></robot>)";
  const RobotModel model = model_of("tilted", urdf, radii + R"([tool]
length_m = 0.1
radius_m = 0.02
)");
  std::vector<CellRobot> robots;
  for (std::size_t r = 0; r < count; ++r) {
    const double a = 0.9 * static_cast<double>(r);
    robots.push_back({"t" + std::to_string(r), model,
                      base_on_circle(1.4, a, 0.03, a, Eigen::Vector3d(0.2, 0.1, 1.0))});
  }
  return Cell("tilted", std::move(robots));
}

// Two robots of an arm whose last joint slides (along x, the flange beyond it on that axis), with
// turns about z and about a general axis before it: a walk two by two whose last step moves p.
Cell sliding_tip_cell() {
  const RobotModel model = model_of("slide", R"(<robot name="slide">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="tip"/>
  <joint name="turn" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="0"/></joint>
  <joint name="lean" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0.6 0.8"/><limit lower="-3" upper="3" velocity="1" effort="0"/></joint>
  <joint name="reach" type="prismatic"><parent link="b"/><child link="c"/>
    <origin xyz="0.25 0 0"/><axis xyz="1 0 0"/><limit lower="-0.5" upper="0.5" velocity="0.5" effort="0"/></joint>
  <joint name="flange" type="fixed"><parent link="c"/><child link="tip"/><origin xyz="0.1 0 0"/></joint>
</robot>)",
                                    R"([links]
link1_radius_m = 0.1
link2_radius_m = 0.08
link3_radius_m = 0.05
)");
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.translate(Eigen::Vector3d(0.9, 0.1, 0.0)).rotate(Eigen::AngleAxisd(2.5, Eigen::Vector3d::UnitZ()));
  std::vector<CellRobot> robots;
  robots.push_back({"s1", model, Eigen::Isometry3d::Identity()});
  robots.push_back({"s2", model, X_WB});
  return Cell("sliding tip", std::move(robots));
}

// Configuration s of a walk test: within the joint limits, and every third anywhere in [-60, 60] rad.
std::vector<double> walk_test_configuration(const Cell& cell, Rng& rng, int s) {
  std::vector<double> q;
  for (std::size_t j = 0; j < cell.num_joints(); ++j) {
    q.push_back(s % 3 == 0 ? rng.uniform(-60.0, 60.0)
                           : rng.uniform(cell.lower_limits()[j], cell.upper_limits()[j]));
  }
  return q;
}

TEST(CellFastPath, RobotLanesAgreeWithTheScalarWalkAndGiveOneAnswerOnEveryTarget) {
  // capsules_W walks whole blocks of eight robots of one model side by side in SIMD lanes (one
  // robot per lane); capsules_W_scalar walks every robot alone. In 300 seeded configurations per
  // cell, within the joint limits and (one in three) anywhere in [-60, 60] rad: every endpoint of
  // the lanes is the scalar walk's (a difference of norm 0), the radii are equal, and every SIMD target
  // of this build gives the first target's bits (memcmp). Cells: the 16-robot ring (two blocks),
  // and a cell of the three models of mixed_cell (link 6 with a tool segment, fixed joint
  // rotations and a base capsule, a tool capsule): 9 + 8 + 8 robots, a block of each and one robot
  // left to walk alone; and 8 robots of tilted_cell, whose fixed transforms have three non-zero
  // terms in every row, so that the order of the additions shows, with 6 joints and with 20 (the
  // lanes hold no per-joint arrays, so a long chain walks in them too). The two-robot cells and a cell of 1 + 2 + 3 robots have no block: the
  // lanes walk none of their robots.
  const std::vector<std::string> targets = exact_simd_targets();
  if (targets.empty()) GTEST_SKIP() << "a build without SIMD has no lanes";
  EXPECT_EQ(Cell::load(kCell).robots_in_lanes(), 0u);
  EXPECT_EQ(mixed_cell(1, 2, 3).robots_in_lanes(), 0u);
  std::vector<Cell> cells;
  cells.push_back(Cell::load(testing::data_path("cells/irb120_ring16.ini")));
  cells.push_back(mixed_cell(9, 8, 8));
  cells.push_back(tilted_cell(8));
  cells.push_back(tilted_cell(8, 20));
  EXPECT_EQ(cells[0].robots_in_lanes(), 16u);
  EXPECT_EQ(cells[1].robots_in_lanes(), 24u);
  EXPECT_EQ(cells[2].robots_in_lanes(), 8u);
  EXPECT_EQ(cells[3].robots_in_lanes(), 8u);
  constexpr int kConfigurations = 300;
  std::vector<std::vector<std::vector<Capsule>>> first_target(cells.size());
  double worst_m = 0.0;
  std::size_t compared = 0;
  for (const std::string& target : targets) {
    exact_simd_force(target);
    Rng rng(29);
    for (std::size_t k = 0; k < cells.size(); ++k) {
      const Cell& cell = cells[k];
      CellState state = cell.make_state();
      std::vector<Capsule> lanes = cell.make_capsule_buffer(), scalar = cell.make_capsule_buffer();
      for (int s = 0; s < kConfigurations; ++s) {
        const std::vector<double> q = walk_test_configuration(cell, rng, s);
        cell.capsules_W(q, state, lanes);
        cell.capsules_W_scalar(q, state, scalar);
        for (std::size_t i = 0; i < lanes.size(); ++i) {
          ASSERT_EQ(lanes[i].radius_m, scalar[i].radius_m);
          worst_m = std::max({worst_m, (lanes[i].p0_W - scalar[i].p0_W).norm(),
                              (lanes[i].p1_W - scalar[i].p1_W).norm()});
        }
        if (target == targets.front()) {
          first_target[k].push_back(lanes);
          continue;
        }
        const std::vector<Capsule>& expected = first_target[k][static_cast<std::size_t>(s)];
        for (std::size_t i = 0; i < lanes.size(); ++i) {
          ASSERT_EQ(std::memcmp(&lanes[i], &expected[i], sizeof(Capsule)), 0)
              << target << " against " << targets.front() << ": " << cell.source()
              << " component " << i << " configuration " << s;
          ++compared;
        }
      }
    }
  }
  exact_simd_force("");
  // The two walks add each product's terms in the same order; the lanes skip the terms of zero
  // constants, which for finite joint values can change only the sign of a zero, and no distance
  // sees that: the endpoints agree exactly, for any model (a NaN or infinite joint value, which
  // the callers refuse first, would make 0 * NaN terms that only the scalar walk has).
  EXPECT_EQ(worst_m, 0.0);
  std::size_t components = 0;
  for (const Cell& cell : cells) components += cell.num_components();
  EXPECT_EQ(compared, (targets.size() - 1) * kConfigurations * components);
}

TEST(CellFastPath, RobotsWalkedTwoByTwoGiveTheBitsOfAWalkAlone) {
  // capsules_W walks the robots outside the lanes two by two where two share their chain (one
  // loop, both robots a joint at a time); capsules_W_scalar walks each robot alone. Both must give
  // the same bits (memcmp of every capsule) in 300 seeded configurations per cell, within the
  // joint limits and (one in three) anywhere in [-60, 60] rad. Cells: the paper's (one two), its
  // tool variant (link 6 with a tool segment), 1 + 2 + 3 robots of three models (a model alone; a
  // two of DH robots with fixed joint rotations and base capsules; a two of robots with a tool
  // capsule and one left over), 9 + 8 + 8 robots (the lanes take a block of each, one walks
  // alone), and interleaved_cell (prismatic and general-axis joints, a flange off the last axis,
  // twos whose members are not neighbours), and two robots whose radii differ only in the sign of
  // a zero (no two). How many robots walk in twos is asserted too, so that the twos do run.
  struct Case {
    Cell cell;
    std::size_t in_twos;
  };
  std::vector<Case> cases;
  cases.push_back({Cell::load(kCell), 2});
  cases.push_back({Cell::load(testing::data_path("cells/two_irb120_tool.ini")), 2});
  cases.push_back({mixed_cell(1, 2, 3), 4});
  // With lanes, 8 + 8 + 8 of these walk in lanes and the ninth alone; without, 8 + 4 + 4 twos.
  cases.push_back({mixed_cell(9, 8, 8), exact_simd_targets().empty() ? 24u : 0u});
  cases.push_back({interleaved_cell(), 4});
  cases.push_back({tilted_cell(3), 2});
  cases.push_back({sliding_tip_cell(), 2});
  {
    // Two IRB 120 whose capsule files differ only in the sign of a zero radius: == calls them
    // equal, but a walk of one for the other would write the other's zero, so they walk alone.
    const testing::TempDir dir;
    const std::string links = "[links]\nlink1_radius_m = 0.1\nlink2_radius_m = 0.1\n"
                              "link3_radius_m = 0.1\nlink4_radius_m = 0.1\nlink5_radius_m = 0.1\n";
    const std::string plus = dir.file("plus.ini", links + "link6_radius_m = 0\n");
    const std::string minus = dir.file("minus.ini", links + "link6_radius_m = -0\n");
    Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
    X_WB.translate(Eigen::Vector3d(1.0, 0.0, 0.0));
    std::vector<CellRobot> robots;
    robots.push_back(
        {"plus", RobotModel::load(testing::kUrdf, plus), Eigen::Isometry3d::Identity()});
    robots.push_back({"minus", RobotModel::load(testing::kUrdf, minus), X_WB});
    cases.push_back({Cell("signed zeros", std::move(robots)), 0});
  }
  for (const Case& c : cases) {
    const Cell& cell = c.cell;
    ASSERT_EQ(cell.robots_walked_in_twos(), c.in_twos) << cell.source();
    CellState state = cell.make_state();
    std::vector<Capsule> walked = cell.make_capsule_buffer(), alone = cell.make_capsule_buffer();
    Rng rng(31);
    for (int s = 0; s < 300; ++s) {
      const std::vector<double> q = walk_test_configuration(cell, rng, s);
      cell.capsules_W(q, state, walked);
      cell.capsules_W_scalar(q, state, alone);
      for (std::size_t i = 0; i < walked.size(); ++i) {
        ASSERT_EQ(std::memcmp(&walked[i], &alone[i], sizeof(Capsule)), 0)
            << cell.source() << " component " << i << " configuration " << s;
      }
    }
  }
}

TEST(CellFastPath, AgreesWithTheGenericFkOnEveryKindOfJoint) {
  // capsules_W against capsules_W_generic (SerialChain::forward + RobotModel::capsules, Eigen's
  // products and the C library's sines) within 1e-12 m on the cells whose joints the shipped models
  // do not have: interleaved_cell (a slider, a general axis, a flange off the last axis, tools and
  // bases), sliding_tip_cell (a last joint that slides) and tilted_cell (fixed transforms with three
  // terms a row; 9 robots: a block of lanes and one alone), in 300 seeded configurations each, within
  // the joint limits and (one in three) anywhere in [-60, 60] rad or m. A walk that both the fast
  // paths share (pair and alone) is checked here, not by their agreement with each other.
  std::vector<Cell> cells;
  cells.push_back(interleaved_cell());
  cells.push_back(sliding_tip_cell());
  cells.push_back(tilted_cell(9));
  for (const Cell& cell : cells) {
    CellState state = cell.make_state();
    std::vector<Capsule> fast = cell.make_capsule_buffer(), generic = cell.make_capsule_buffer();
    Rng rng(37);
    double worst_m = 0.0;
    for (int s = 0; s < 300; ++s) {
      const std::vector<double> q = walk_test_configuration(cell, rng, s);
      cell.capsules_W(q, state, fast);
      cell.capsules_W_generic(q, state, generic);
      for (std::size_t i = 0; i < fast.size(); ++i) {
        ASSERT_EQ(fast[i].radius_m, generic[i].radius_m) << cell.source() << " component " << i;
        worst_m = std::max({worst_m, (fast[i].p0_W - generic[i].p0_W).norm(),
                            (fast[i].p1_W - generic[i].p1_W).norm()});
      }
    }
    EXPECT_LE(worst_m, 1e-12) << cell.source();
    EXPECT_GT(worst_m, 0.0) << cell.source() << ": the generic FK rounds otherwise, so equal "
                                                "answers would mean one path ran twice";
  }
}

TEST(ConfigurationBatch, LanesAgreeWithTheScalarFkAndExactOnEveryTarget) {
  // 10^5 seeded random configurations within the joint limits, spread evenly over every SIMD
  // target of this build (the scalar fallback included) and three cells: every capsule endpoint
  // of the lane FK is within 1e-12 m of capsules_W's, and every pair's lane distance (every
  // seventh batch) within 1e-12 m of the scalar exact distance of capsules_W's capsules.
  const std::vector<std::string> targets = exact_simd_targets();
  if (targets.empty()) GTEST_SKIP() << "a build without SIMD has no lanes";
  const std::vector<Cell> cells = lane_cells();
  std::vector<std::vector<PairIndex>> pairs(cells.size());
  std::vector<ConfigurationBatch> batches;
  for (std::size_t k = 0; k < cells.size(); ++k) {
    const Cell& cell = cells[k];
    for (std::uint32_t a = 0; a < cell.num_components(); ++a) {
      for (std::uint32_t b = a + 1; b < cell.num_components(); ++b) pairs[k].push_back({a, b});
    }
    batches.emplace_back(cell, pairs[k]);
  }
  ExactBackend exact, scalar;
  std::vector<double> d;
  for (const std::string& target : targets) {
    exact_simd_force(target);
    Rng rng(11);
    double worst_point_m = 0.0, worst_distance_m = 0.0;
    std::size_t configurations = 0;
    for (std::size_t round = 0; configurations < 100000 / targets.size(); ++round) {
      const std::size_t k = round % cells.size();
      ConfigurationBatch& batch = batches[k];
      const std::size_t count = 1 + round % kConfigurationsPerBatch;
      const std::vector<double> q = random_configurations(cells[k], count, rng);
      batch.set_configurations(q);
      d.resize(count * pairs[k].size());
      batch.signed_distances(exact, d);
      ASSERT_TRUE(batch.ran_in_lanes()) << target;
      for (std::size_t c = 0; c < count; ++c) {
        const std::span<const Capsule> caps = batch.capsules(c);
        for (std::size_t i = 0; i < caps.size(); ++i) {
          const Capsule lane = batch.lane_capsule(c, i);
          ASSERT_EQ(lane.radius_m, caps[i].radius_m);
          worst_point_m = std::max({worst_point_m, (lane.p0_W - caps[i].p0_W).norm(),
                                    (lane.p1_W - caps[i].p1_W).norm()});
        }
        if (round % 7 != 0) continue;  // every seventh batch: each cell and count in turn
        for (std::size_t p = 0; p < pairs[k].size(); ++p) {
          const PairIndex& pair = pairs[k][p];
          const double want = scalar.distance(caps[pair.a], caps[pair.b]).distance_m;
          worst_distance_m =
              std::max(worst_distance_m, std::abs(d[c * pairs[k].size() + p] - want));
        }
      }
      configurations += count;
    }
    std::cout << target << ": worst endpoint " << worst_point_m << " m, worst distance "
              << worst_distance_m << " m\n";
    EXPECT_LE(worst_point_m, 1e-12) << target;
    EXPECT_LE(worst_distance_m, 1e-12) << target;
    EXPECT_GT(worst_point_m, 0.0) << target << ": the lane FK is not capsules_W's code";
  }
  exact_simd_force("");
}

TEST(ConfigurationBatch, OutsideTheLanesDomainTheScalarPathAnswers) {
  // A joint angle beyond the vectorised sine's range (|q| > 39000 rad), or a non-finite one, sends
  // the batch to the scalar path: the distances are the lean batch's over capsules_W's capsules
  // (NaN for the capsules outside the domain); another backend never runs in lanes.
  const Cell cell = Cell::load(kCell);
  const std::vector<PairIndex> pairs = load_candidates(cell, "");
  ConfigurationBatch batch(cell, pairs);
  ExactBackend exact;
  Rng rng(3);
  std::vector<double> q = random_configurations(cell, 3, rng);
  q[cell.num_joints() + 1] = 1e5;
  std::vector<double> d(3 * pairs.size());
  batch.set_configurations(q);
  batch.signed_distances(exact, d);
  EXPECT_FALSE(batch.ran_in_lanes());
  std::vector<double> want(d.size());
  CapsuleBuffer buffer;
  std::vector<Capsule> all;
  for (std::size_t c = 0; c < 3; ++c) {
    for (const Capsule& cap : batch.capsules(c)) all.push_back(cap);
  }
  buffer.assign(all);
  std::vector<PairIndex> batch_pairs;
  for (std::uint32_t c = 0; c < 3; ++c) {
    for (const PairIndex& p : pairs) {
      batch_pairs.push_back({p.a + c * 12u, p.b + c * 12u});
    }
  }
  exact.signed_distance_batch(buffer, batch_pairs, want);
  for (std::size_t i = 0; i < d.size(); ++i) EXPECT_EQ(d[i], want[i]) << i;

  q[cell.num_joints() + 1] = std::nan("");
  batch.set_configurations(q);
  batch.signed_distances(exact, d);
  EXPECT_FALSE(batch.ran_in_lanes());
  EXPECT_TRUE(std::isnan(d[pairs.size()]));
  EXPECT_FALSE(std::isnan(d[0]));

  PaperBackend paper;
  q[cell.num_joints() + 1] = 0.0;
  batch.set_configurations(q);
  batch.signed_distances(paper, d);
  EXPECT_FALSE(batch.ran_in_lanes());
}

TEST(ConfigurationBatch, RefusesWrongSizesAndIndices) {
  // A joint vector that is not a whole number of configurations, more configurations than the
  // batch holds, no configuration, a pair outside the cell, or a batch of zero are refused.
  const Cell cell = Cell::load(kCell);
  ConfigurationBatch batch(cell, {{0, 7}}, 2);
  EXPECT_THROW(batch.set_configurations(std::vector<double>(13, 0.0)), std::invalid_argument);
  EXPECT_THROW(batch.set_configurations(std::vector<double>(36, 0.0)), std::invalid_argument);
  EXPECT_THROW(batch.set_configurations({}), std::invalid_argument);
  EXPECT_THROW(ConfigurationBatch(cell, {{0, 12}}), std::invalid_argument);
  EXPECT_THROW(ConfigurationBatch(cell, {{0, 7}}, 0), std::invalid_argument);
  batch.set_configurations(std::vector<double>(24, 0.0));
  ExactBackend exact;
  std::vector<double> wrong(3);
  EXPECT_THROW(batch.signed_distances(exact, wrong), std::invalid_argument);
}

}  // namespace
}  // namespace capwatch::kinematics
