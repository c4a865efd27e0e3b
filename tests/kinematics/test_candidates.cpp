// Candidate pairs of the default cell: the counts of each stage, the conservativeness of the reach
// stage (no sampled configuration ever leaves a reach bound), and the pair-file format.
#include "capwatch/backends/all.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/rng.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "kinematics_test_support.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace capwatch::kinematics {
namespace {

using testing::kCell;

double point_segment_distance(const Eigen::Vector3d& x, const Capsule& s) {
  const Eigen::Vector3d d = s.p1_W - s.p0_W;
  const double t = d.squaredNorm() > 0 ? std::clamp((x - s.p0_W).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
  return (x - (s.p0_W + t * d)).norm();
}

JointSampler uniform_sampler(const Cell& cell, Rng& rng) {
  return [&cell, &rng](std::span<double> q) {
    for (std::size_t j = 0; j < q.size(); ++j) q[j] = rng.uniform(cell.lower_limits()[j], cell.upper_limits()[j]);
  };
}

TEST(Candidates, DefaultCellCountsPerStage) {
  // 12 components: 66 pairs (not the paper's 11! = 39,916,800); 10 adjacent (5 per robot); the
  // reach stage removes the 11 cross pairs with a link 1 (fixed, 1 m from the other robot's shoulder)
  // and r1.link2-r2.link2, r1.link2-r2.link3, r1.link3-r2.link2 (reach spheres 0.826 and 0.921 m).
  Cell cell = Cell::load(kCell);
  const auto all = all_pairs(cell.num_components());
  EXPECT_EQ(all.size(), 66u);
  const auto non_adjacent = without_adjacent(cell, all);
  EXPECT_EQ(non_adjacent.size(), 56u);
  const auto structural = without_always_overlapping(cell, non_adjacent);
  EXPECT_EQ(structural.size(), 50u);
  const auto reachable = without_unreachable(cell, structural, 0.0);
  EXPECT_EQ(reachable.size(), 36u);
  for (const PairIndex& p : structural) {
    const bool kept = std::find(reachable.begin(), reachable.end(), p) != reachable.end();
    const std::string a = cell.component_names()[p.a], b = cell.component_names()[p.b];
    if (a == "r1.link1" || b == "r2.link1") {
      EXPECT_EQ(kept, cell.robot_of(p.a) == cell.robot_of(p.b)) << a << " " << b;
    }
  }
  auto backend = make_registry().create("exact", BackendOptions{});
  Rng rng(1);
  std::vector<double> closest;
  const auto sampled =
      without_never_close(cell, reachable, *backend, 100000, 0.0, uniform_sampler(cell, rng), &closest);
  // Removed: r1.link3-r2.link3 and, in each robot, link3-link5 and link3-link6 (link 4 keeps the
  // wrist 0.30 m from the elbow and joint 5's limits keep link 6 from folding back). With 10^6
  // samples r1.link3-r2.link3 is seen touching: the stage is an estimate (README).
  EXPECT_EQ(sampled.size(), 31u);
  ASSERT_EQ(closest.size(), reachable.size());
  for (std::size_t i = 0; i < reachable.size(); ++i) {
    const bool kept = std::find(sampled.begin(), sampled.end(), reachable[i]) != sampled.end();
    EXPECT_EQ(kept, closest[i] <= 0.0);
  }
}

TEST(Candidates, AlwaysOverlappingPairsOverlapInEveryConfiguration) {
  // The stage removes exactly links k and k+2 around a link shorter than their radii (link1/link3,
  // link2/link4, link4/link6 of each robot), and it is sound: those pairs overlap in every one of
  // 20000 configurations drawn from twice the joint range.
  Cell cell = Cell::load(kCell);
  const auto pairs = without_adjacent(cell, all_pairs(cell.num_components()));
  const auto kept = without_always_overlapping(cell, pairs);
  std::vector<PairIndex> removed;
  for (const PairIndex& p : pairs) {
    if (std::find(kept.begin(), kept.end(), p) == kept.end()) removed.push_back(p);
  }
  std::vector<std::string> names;
  for (const PairIndex& p : removed) {
    names.push_back(cell.component_names()[p.a] + "/" + cell.component_names()[p.b]);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"r1.link1/r1.link3", "r1.link2/r1.link4",
                                             "r1.link4/r1.link6", "r2.link1/r2.link3",
                                             "r2.link2/r2.link4", "r2.link4/r2.link6"}));
  auto exact = make_registry().create("exact", BackendOptions{});
  std::vector<Capsule> caps = cell.make_capsule_buffer();
  std::vector<double> q(cell.num_joints());
  Rng rng(12);
  for (int s = 0; s < 20000; ++s) {
    for (double& v : q) v = rng.uniform(-2 * std::numbers::pi, 2 * std::numbers::pi);
    {
      kinematics::CellState fk_state = cell.make_state();
      cell.capsules_W(q, fk_state, caps);
    }
    for (const PairIndex& p : removed) {
      ASSERT_LT(exact->distance(caps[p.a], caps[p.b]).distance_m, 0.0);
    }
  }
}

TEST(Candidates, ABaseCapsuleAndTheLinksThatAlwaysReachItAreStructural) {
  // Proves the structural stage judges a static base capsule too, from joint 1's origin and joint
  // 2's (on joint 1's axis in the IRB 120): the foot overlaps links 2 and 3 in every configuration
  // (link 2 starts at its top; link 3 0.27 m from it, within 0.22 + 0.168 m), so the pairs are
  // removed, and soundly (they overlap in 20000 configurations drawn from twice the joint range),
  // while link 4 and beyond stay. The trajectory generator, which tests the structural stage's
  // pairs for self-contact, found no valid start in 10000 draws for a cell with the foot.
  const std::string with_base = testing::data_path("robots/irb120_with_base.capsules.ini");
  const std::string file = ::testing::TempDir() + "/capwatch_base_cell.ini";
  {
    std::ofstream out(file);
    for (const char* r : {"r1", "r2"}) {
      out << "[robot]\nname = " << r << "\nmodel = " << testing::kUrdf << "\ncapsules = " << with_base
          << "\nbase_xyz_m = " << (std::string(r) == "r1" ? "0" : "0.8") << ", 0, 0\n"
          << "base_rpy_rad = 0, 0, " << (std::string(r) == "r1" ? "0" : "3.141592653589793") << "\n";
    }
  }
  Cell cell = Cell::load(file);
  const auto pairs = without_adjacent(cell, all_pairs(cell.num_components()));
  const auto kept = without_always_overlapping(cell, pairs);
  std::vector<PairIndex> removed;
  std::vector<std::string> base_removed;
  for (const PairIndex& p : pairs) {
    if (std::find(kept.begin(), kept.end(), p) != kept.end()) continue;
    removed.push_back(p);
    const std::string a = cell.component_names()[p.a], b = cell.component_names()[p.b];
    if (a.find("base") != std::string::npos || b.find("base") != std::string::npos) {
      base_removed.push_back(a + "/" + b);
    }
  }
  EXPECT_EQ(base_removed, (std::vector<std::string>{"r1.link2/r1.base", "r1.link3/r1.base",
                                                    "r2.link2/r2.base", "r2.link3/r2.base"}));
  auto exact = make_registry().create("exact", BackendOptions{});
  std::vector<Capsule> caps = cell.make_capsule_buffer();
  std::vector<double> q(cell.num_joints());
  Rng rng(13);
  kinematics::CellState fk_state = cell.make_state();
  for (int s = 0; s < 20000; ++s) {
    for (double& v : q) v = rng.uniform(-2 * std::numbers::pi, 2 * std::numbers::pi);
    cell.capsules_W(q, fk_state, caps);
    for (const PairIndex& p : removed) {
      ASSERT_LT(exact->distance(caps[p.a], caps[p.b]).distance_m, 0.0)
          << cell.component_names()[p.a] << "/" << cell.component_names()[p.b];
    }
  }
  std::remove(file.c_str());
}

TEST(Candidates, TheStructuralStageKeepsPairsAcrossAPrismaticJoint) {
  // Proves the structural stage takes no capsule length as rigid across a prismatic joint: a chain
  // whose joint 1 slides 0 to 1 m had its foot and link 2 (0.1 m apart at q = 0, radii 0.2 each)
  // dropped as always overlapping, yet at q1 = 1 m they are 0.69 m apart.
  const std::string dir = ::testing::TempDir();
  const std::string model = dir + "/capwatch_prismatic.ini";
  const std::string spec = dir + "/capwatch_prismatic.capsules.ini";
  const std::string cell_file = dir + "/capwatch_prismatic_cell.ini";
  std::ofstream(model) << "[robot]\nname = pr\nconvention = standard\n"
                          "[joint]\nname = j1\ntype = prismatic\na_m = 0\nalpha_rad = 0\nd_m = 0.1\n"
                          "theta_rad = 0\nlower_m = 0\nupper_m = 1\nvelocity_m_s = 1\n"
                          "[joint]\nname = j2\ntype = revolute\na_m = 0.3\nalpha_rad = 0\nd_m = 0\n"
                          "theta_rad = 0\nlower_rad = -2\nupper_rad = 2\nvelocity_rad_s = 1\n";
  std::ofstream(spec) << "[links]\nlink1_radius_m = 0.05\nlink2_radius_m = 0.2\n"
                         "[base]\np0_m = 0, 0, 0\np1_m = 0, 0, 0.01\nradius_m = 0.2\n";
  std::ofstream(cell_file) << "[robot]\nname = a\nmodel = " << model << "\ncapsules = " << spec
                           << "\nbase_xyz_m = 0, 0, 0\nbase_rpy_rad = 0, 0, 0\n";
  Cell cell = Cell::load(cell_file);
  const auto pairs = without_adjacent(cell, all_pairs(cell.num_components()));
  const auto kept = without_always_overlapping(cell, pairs);
  EXPECT_EQ(kept, pairs);
  for (const std::string& f : {model, spec, cell_file}) std::remove(f.c_str());
}

void expect_reach_bounds_contain_every_configuration(const std::string& cell_file, int samples) {
  Cell cell = Cell::load(cell_file);
  const std::vector<Capsule> bounds = reach_bounds(cell);
  std::vector<Capsule> caps = cell.make_capsule_buffer();
  std::vector<double> q(cell.num_joints());
  Rng rng(11);
  for (int s = 0; s < samples; ++s) {
    for (std::size_t j = 0; j < q.size(); ++j) q[j] = rng.uniform(-2 * std::numbers::pi, 2 * std::numbers::pi);
    {
      kinematics::CellState fk_state = cell.make_state();
      cell.capsules_W(q, fk_state, caps);
    }
    for (std::size_t i = 0; i < caps.size(); ++i) {
      for (const Eigen::Vector3d& p : {caps[i].p0_W, caps[i].p1_W}) {
        ASSERT_LE(point_segment_distance(p, bounds[i]) + caps[i].radius_m, bounds[i].radius_m + 1e-12)
            << cell_file << ": " << cell.component_names()[i];
      }
    }
  }
}

TEST(Candidates, ReachBoundsContainEveryConfiguration) {
  // The reach stage is only sound if each component stays inside its bound whatever the joints do:
  // checked on 20000 configurations drawn from twice the joint range (limits are not assumed).
  expect_reach_bounds_contain_every_configuration(kCell, 20000);
}

TEST(Candidates, ReachBoundsContainTheToolSegmentOfLinkSix) {
  // With link 6 extended 0.1 m beyond the flange (the tool-segment cell), its far end reaches
  // farther than the flange: the bound must contain it too (it would fail if the bound still ended
  // at the flange, since the tool tip is 0.1 m beyond it).
  expect_reach_bounds_contain_every_configuration(testing::data_path("cells/two_irb120_tool.ini"),
                                                  5000);
}

TEST(Candidates, MarginKeepsMorePairs) {
  // A larger margin can only keep more pairs: with 0.2 m the reach stage keeps r1.link2-r2.link2.
  Cell cell = Cell::load(kCell);
  const auto pairs = without_adjacent(cell, all_pairs(cell.num_components()));
  EXPECT_GT(without_unreachable(cell, pairs, 0.2).size(), without_unreachable(cell, pairs, 0.0).size());
}

TEST(CandidatePairs, ShippedFilesAreTheConservativeSets) {
  // data/cells/<cell>.candidates.csv holds the pairs after the provable stages (no sampling), for
  // the flange-point cell and the tool-segment cell alike.
  for (const std::string name : {"two_irb120", "two_irb120_tool"}) {
    Cell cell = Cell::load(testing::data_path("cells/" + name + ".ini"));
    const auto expected = without_unreachable(
        cell,
        without_always_overlapping(cell, without_adjacent(cell, all_pairs(cell.num_components()))),
        0.0);
    EXPECT_EQ(read_candidate_pairs(testing::data_path("cells/" + name + ".candidates.csv"),
                                   cell.component_names()),
              expected)
        << name;
  }
}

TEST(CandidatePairs, WriteThenReadRoundTrips) {
  Cell cell = Cell::load(kCell);
  const std::vector<PairIndex> pairs{{0, 2}, {3, 9}, {5, 11}};
  std::stringstream s;
  write_candidate_pairs(s, cell, pairs, {"made by a test"});
  EXPECT_EQ(s.str(), "# made by a test\na,b\nr1.link1,r1.link3\nr1.link4,r2.link4\nr1.link6,r2.link6\n");
  EXPECT_EQ(read_candidate_pairs(s, "mem", cell.component_names()), pairs);
}

TEST(CandidatePairs, BadFilesNameLineAndField) {
  Cell cell = Cell::load(kCell);
  struct Case {
    std::string text;
    std::string expected;  // start of what()
  };
  const Case cases[] = {
      {"x,y\n", "f.csv:1: header: expected 'a,b'"},
      {"", "f.csv: header: missing header"},
      {"# c\na,b\nr1.link1\n", "f.csv:3: expected 2 columns"},
      {"a,b\nr1.link1,r9.link2\n", "f.csv:2: b: unknown component 'r9.link2'"},
      {"a,b\nr1.link2,r1.link2\n", "f.csv:2: b: a component cannot pair with itself"},
      {"a,b\nr1.link2,r1.link4\nr1.link4,r1.link2\n", "f.csv:3: b: duplicate pair"},
  };
  for (const Case& c : cases) {
    std::istringstream in(c.text);
    try {
      read_candidate_pairs(in, "f.csv", cell.component_names());
      ADD_FAILURE() << "no error for: " << c.text;
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind(c.expected, 0), 0u) << e.what();
    }
  }
  // A name or header of 50 kB is cut to an excerpt: the error stays one short line.
  for (const std::string& text : {"a,b\nr1.link1," + std::string(50000, 'r') + "\n",
                                 std::string(50000, 'h') + "\n"}) {
    std::istringstream in(text);
    try {
      read_candidate_pairs(in, "f.csv", cell.component_names());
      ADD_FAILURE() << "no error for a long field";
    } catch (const InputError& e) {
      EXPECT_LT(std::string(e.what()).size(), 400u) << std::string(e.what()).substr(0, 200);
    }
  }
}

}  // namespace
}  // namespace capwatch::kinematics
