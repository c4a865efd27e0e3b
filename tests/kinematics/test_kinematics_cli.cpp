// capwatch fk | candidates | fit-radii in-process: output shape on the shipped models, and exit 2
// with one line naming the file and the field for every class of bad input.
#include "capwatch/testing/cli_run.hpp"
#include "kinematics_test_support.hpp"

#include <gtest/gtest.h>

#include <sstream>

namespace capwatch::kinematics {
namespace {

using testing::kCapsules;
using testing::kCell;
using testing::kDh;
using testing::kUrdf;
using testing::TempDir;
using capwatch::testing::CliRun;
using capwatch::testing::cli_run;


bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// Exit 2, one stderr line, containing every part.
void expect_bad_input(const std::vector<std::string>& args, const std::vector<std::string>& parts) {
  const CliRun r = cli_run(args);
  EXPECT_EQ(r.rc, cli::kExitBadInput) << r.out << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  for (const std::string& p : parts) EXPECT_TRUE(contains(r.err, p)) << "missing '" << p << "' in: " << r.err;
}

TEST(FkCli, PrintsOriginsAxesFlangeAndCapsules) {
  for (const std::string& robot : {kUrdf, kDh}) {
    const CliRun r = cli_run({"fk", "--robot", robot, "--capsules", kCapsules, "--q", "0,0,0,0,0,0"});
    ASSERT_EQ(r.rc, 0) << r.err;
    EXPECT_TRUE(contains(r.out, "\"joint_origins\":[[0,0,0],[0,0,0.28999999999999998],")) << r.out;
    EXPECT_TRUE(contains(r.out, "\"joint_axes\":[[0,0,1],"));
    EXPECT_TRUE(contains(r.out, "\"flange\":[0.374,"));
    EXPECT_TRUE(contains(r.out, "{\"name\":\"link1\",\"p0\":[0,0,0],\"p1\":[0,0,0.28999999999999998],"
                                "\"radius\":0.11700000000000001}"));
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1);
  }
}

TEST(FkCli, BadJointValuesExitTwoNamingTheJoint) {
  expect_bad_input({"fk", "--robot", kUrdf, "--q", "0,0,0,0,0"}, {"capwatch fk: --q: expected 6"});
  expect_bad_input({"fk", "--robot", kUrdf, "--q", "0,0,nan,0,0,0"}, {"--q[2]", "not finite"});
  expect_bad_input({"fk", "--robot", kUrdf, "--q", "0,0,1.3,0,0,0"}, {"--q[2] (joint_3)", "outside the joint limits"});
  expect_bad_input({"fk", "--robot", kDh, "--q", "0,0,0,0,0,7"}, {"--q[5] (joint_6)", "outside"});
  expect_bad_input({"fk", "--robot", kUrdf, "--q", "0,0,x,0,0,0"}, {"--q[2]", "not a number"});
}

TEST(FkCli, BadModelFilesExitTwoNamingFileAndField) {
  TempDir dir;
  const std::string q = "0,0,0,0,0,0";
  const std::string bad_xml = dir.file("bad.urdf", "<robot name=\"x\"><link name=\"a\"></robot>");
  expect_bad_input({"fk", "--robot", bad_xml, "--q", q}, {bad_xml, "urdf"});
  const std::string no_limit = dir.file("nolimit.urdf", R"(<robot name="x"><link name="a"/><link name="b"/>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>)");
  expect_bad_input({"fk", "--robot", no_limit, "--q", "0"}, {no_limit});
  const std::string branched = dir.file("branched.urdf", R"(<robot name="x"><link name="a"/><link name="b"/><link name="c"/>
<joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint>
<joint name="j2" type="continuous"><parent link="a"/><child link="c"/></joint></robot>)");
  expect_bad_input({"fk", "--robot", branched, "--q", "0"}, {branched, "tip link", "branches at link 'a'"});
  expect_bad_input({"fk", "--robot", branched, "--tip-link", "zz", "--q", "0"}, {branched, "tip link", "'zz'"});
  expect_bad_input({"fk", "--robot", kUrdf, "--base-link", "link_3", "--tip-link", "link_1", "--q", "0"},
                   {kUrdf, "not below base link"});
  const std::string planar = dir.file("planar.urdf", R"(<robot name="x"><link name="a"/><link name="b"/>
<joint name="jp" type="floating"><parent link="a"/><child link="b"/></joint></robot>)");
  expect_bad_input({"fk", "--robot", planar, "--q", "0"}, {planar, "joint 'jp'", "unsupported joint type"});
  expect_bad_input({"fk", "--robot", kDh, "--tip-link", "tool0", "--q", q}, {kDh, "URDF models only"});

  const std::string head = "[robot]\nname = x\nconvention = standard\n[joint]\ntype = revolute\n"
                           "a_m = 0\nalpha_rad = 0\nd_m = 0\ntheta_rad = 0\nlower_rad = -1\n"
                           "upper_rad = 1\n";
  expect_bad_input({"fk", "--robot", dir.file("d1.ini", head), "--q", "0"},
                   {"d1.ini:4", "[joint] velocity_rad_s", "missing key"});
  expect_bad_input({"fk", "--robot", dir.file("d2.ini", head + "velocity_rad_s = 1\nspeed = 2\n"), "--q", "0"},
                   {"d2.ini:13", "[joint] speed", "unknown key"});
  expect_bad_input({"fk", "--robot", dir.file("d3.ini", head + "velocity_rad_s = fast\n"), "--q", "0"},
                   {"d3.ini:12", "[joint] velocity_rad_s", "not a number"});
  expect_bad_input({"fk", "--robot", dir.file("d4.ini", head + "velocity_rad_s = 1\nthis is no key\n"), "--q", "0"},
                   {"d4.ini:13", "expected 'key = value'"});
  expect_bad_input({"fk", "--robot", dir.file("d5.ini", "[robot]\nname = x\nconvention = weird\n[joint]\n"), "--q", "0"},
                   {"d5.ini:3", "[robot] convention", "weird"});
  expect_bad_input({"fk", "--robot", dir.file("d6.ini", head + "velocity_rad_s = 1\nupper_rad = 2\n"), "--q", "0"},
                   {"d6.ini:13", "[joint] upper_rad", "duplicate key"});
  expect_bad_input({"fk", "--robot", dir.path() + "/none.ini", "--q", "0"}, {"none.ini", "cannot open"});
}

TEST(FkCli, BadCapsuleFilesExitTwoNamingFileAndField) {
  TempDir dir;
  const std::string q = "0,0,0,0,0,0";
  const std::string radii = "[links]\nlink1_radius_m = 0.1\nlink2_radius_m = 0.1\nlink3_radius_m = 0.1\n"
                            "link4_radius_m = 0.1\nlink5_radius_m = 0.1\n";
  expect_bad_input({"fk", "--robot", kUrdf, "--capsules", dir.file("c1.ini", radii), "--q", q},
                   {"c1.ini:1", "[links] link6_radius_m", "missing key"});
  expect_bad_input({"fk", "--robot", kUrdf, "--capsules",
                    dir.file("c2.ini", radii + "link6_radius_m = -0.1\n"), "--q", q},
                   {"c2.ini:7", "[links] link6_radius_m", "negative"});
  expect_bad_input({"fk", "--robot", kUrdf, "--capsules",
                    dir.file("c3.ini", radii + "link6_radius_m = 0.1\nlink7_radius_m = 0.1\n"), "--q", q},
                   {"c3.ini:8", "[links] link7_radius_m", "links 1..6"});
  expect_bad_input({"fk", "--robot", kUrdf, "--capsules",
                    dir.file("c4.ini", radii + "link6_radius_m = 0.1\n[tool]\nlength_m = 0.1\n"), "--q", q},
                   {"c4.ini:8", "[tool] radius_m", "missing key"});
}

TEST(CandidatesCli, CountsEachStageAndWritesThePairFile) {
  TempDir dir;
  const std::string out = dir.path() + "/pairs.csv";
  const CliRun r = cli_run({"candidates", "--cell", kCell, "--samples", "100000", "--seed", "1", "--out", out});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "(n-1)! for n = 12: 39916800")) << r.out;
  EXPECT_TRUE(contains(r.out, "all pairs: 66\n"));
  EXPECT_TRUE(contains(r.out, "without adjacent pairs: 56\n"));
  EXPECT_TRUE(contains(r.out, "overlap in every configuration: 50\n"));
  EXPECT_TRUE(contains(r.out, "(margin 0 m): 36\n"));
  EXPECT_TRUE(contains(r.out, "an estimate, not a proof): 31\n"));
  EXPECT_TRUE(contains(r.out, "wrote 31 pairs"));
  std::ifstream f(out);
  std::string line;
  int data_lines = 0;
  bool header = false;
  while (std::getline(f, line)) {
    if (line == "a,b") header = true;
    else if (header) ++data_lines;
  }
  EXPECT_EQ(data_lines, 31);
}

TEST(CandidatesCli, ASampledStageThatLeavesTwoRobotsUnwatchedIsNoted) {
  // Proves candidates says, when it writes the file, that its sampled stage dropped every pair of
  // two robots whose reach bounds meet (across a ring of four), since a watchdog refuses such
  // candidates; before, the file was written without a word and refused only when used. The
  // conservative stages never do this: no note.
  TempDir dir;
  const std::string ring = CAPWATCH_SOURCE_DIR "/data/cells/irb120_ring4.ini";
  const CliRun sampled = cli_run({"candidates", "--cell", ring, "--samples", "2000", "--seed", "1",
                                  "--out", dir.path() + "/s.csv"});
  ASSERT_EQ(sampled.rc, 0) << sampled.err;
  EXPECT_EQ(sampled.err.rfind("capwatch candidates: note: no pair is left between robots 'r", 0), 0u)
      << sampled.err;
  EXPECT_TRUE(contains(sampled.err, "whose reach bounds meet: a watchdog refuses these candidates"));
  const CliRun conservative = cli_run({"candidates", "--cell", ring});
  ASSERT_EQ(conservative.rc, 0) << conservative.err;
  EXPECT_EQ(conservative.err, "");
}

TEST(CandidatesCli, BadCellFilesExitTwoNamingFileAndField) {
  TempDir dir;
  const std::string robot = "[robot]\nname = r1\nmodel = " + kUrdf + "\ncapsules = " + kCapsules + "\n";
  expect_bad_input({"candidates", "--cell", dir.file("c1.ini", robot + "base_xyz_m = 0,0\n")},
                   {"c1.ini:5", "[robot] base_xyz_m", "expected 3"});
  expect_bad_input({"candidates", "--cell", dir.file("c2.ini", robot + "yaw = 1\n")},
                   {"c2.ini:5", "[robot] yaw", "unknown key"});
  const std::string placed = robot + "base_xyz_m = 0, 0, 0\n";
  expect_bad_input({"candidates", "--cell", dir.file("c3.ini", placed + placed)},
                   {"c3.ini:7", "[robot] name", "given twice"});
  // No default for the base: two robots left at the origin would share it.
  expect_bad_input({"candidates", "--cell", dir.file("c7.ini", robot)},
                   {"c7.ini:1", "[robot] base_xyz_m", "missing key"});
  expect_bad_input({"candidates", "--cell", dir.file("c4.ini", "[robots]\n")}, {"c4.ini:1", "[robots]"});
  expect_bad_input({"candidates", "--cell", dir.file("c5.ini", "[robot]\nname = r.1\n")}, {"c5.ini:2", "[robot] name"});
  expect_bad_input({"candidates", "--cell", dir.file("c6.ini", "[robot]\nname = r1\nmodel = nope.urdf\ncapsules = x\n")},
                   {"c6.ini:3", "[robot] model", "nope.urdf", "no such file"});
  expect_bad_input({"candidates", "--cell", kCell, "--margin", "-1"}, {"--margin"});
  expect_bad_input({"candidates", "--cell", kCell, "--samples", "many"}, {"--samples"});
}

TEST(CandidatesCli, AnOutThatIsOneOfTheCellsFilesIsRefusedBeforeTheReport) {
  // Proves an --out that names the cell file (or another file the cell reads) is refused once the
  // cell is loaded, before the stages print: the report went to stdout, then the write was refused.
  TempDir dir;
  const std::string robot = "model = " + kUrdf + "\ncapsules = " + kCapsules + "\n";
  const std::string before = "[robot]\nname = r1\n" + robot + "base_xyz_m = 0, 0, 0\n\n[robot]\nname = r2\n" +
                             robot + "base_xyz_m = 0.8, 0, 0\nbase_rpy_rad = 0, 0, 3.141592653589793\n";
  const std::string cell = dir.file("cell.ini", before);
  const CliRun r = cli_run({"candidates", "--cell", cell, "--out", cell});
  EXPECT_EQ(r.rc, 2);
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("--out"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  std::ifstream after_in(cell);
  const std::string after((std::istreambuf_iterator<char>(after_in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(after, before);
}

TEST(FitRadiiCli, ReportsEachBodyAgainstACapsuleFile) {
  if (!std::filesystem::exists(testing::kThirdParty)) GTEST_SKIP() << "no " << testing::kThirdParty;
  const CliRun r = cli_run({"fit-radii", "--urdf", testing::kThirdParty + "/irb120_3_58.urdf", "--mesh-dir",
                            testing::kThirdParty, "--tip-link", "tool0", "--capsules", kCapsules});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 8) << r.out;  // header, base, 6 links
  EXPECT_TRUE(contains(r.out, "\nlink3,link_3,")) << r.out;
}

TEST(FitRadiiCli, EncloseGivesAGridRadiusAtLeastTheFitAndTheFile) {
  // A synthetic URDF (no meshes needed): a box 0.2 x 0.1 x 0.1 centred 0.2 up link 1's segment
  // (0,0,0)-(0,0,0.4) has its farthest corners sqrt(0.1^2 + 0.05^2) = 0.1118 m off the segment. With
  // --enclose the radius to ship is 0.1119 against a file's 0.1 (change 0.0119) and stays 0.2
  // against a file's 0.2 (change 0): never below the fit, never below what the file had.
  TempDir dir;
  const std::string urdf = dir.file("p.urdf", R"(<robot name="p">
  <link name="base"/>
  <link name="a"><collision><origin xyz="0 0 0.2"/><geometry><box size="0.2 0.1 0.1"/></geometry></collision></link>
  <link name="tip"/>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="0"/></joint>
  <joint name="jt" type="fixed"><parent link="a"/><child link="tip"/><origin xyz="0 0 0.4"/></joint>
</robot>)");
  for (const auto& [given, expected] : {std::pair<std::string, std::string>{"0.1", ",0.1119,0.011899999999999994\n"},
                                        {"0.2", ",0.20000000000000001,0\n"}}) {
    const std::string caps = dir.file("c" + given + ".ini", "[links]\nlink1_radius_m = " + given + "\n");
    const CliRun r = cli_run({"fit-radii", "--urdf", urdf, "--capsules", caps, "--enclose"});
    ASSERT_EQ(r.rc, 0) << r.err;
    EXPECT_TRUE(contains(r.out, "difference_m,enclosing_radius_m,change_m\n")) << r.out;
    EXPECT_TRUE(contains(r.out, expected)) << given << ": " << r.out;
  }
  const CliRun plain = cli_run({"fit-radii", "--urdf", urdf});
  EXPECT_FALSE(contains(plain.out, "enclosing_radius_m")) << plain.out;
}

}  // namespace
}  // namespace capwatch::kinematics
