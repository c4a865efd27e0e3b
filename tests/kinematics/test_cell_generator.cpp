// capwatch cell: generated cells of N IRB 120 in a ring or a line load as cells with the right
// numbers of robots, joints, components and candidate pairs; the two-robot ring is the default
// cell moved rigidly (same candidate count); the shipped data/cells/irb120_* files are what the
// command writes today; bad flags are exit 2 with one line.
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/testing/cli_run.hpp"
#include "kinematics_test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <utility>
#include <vector>

namespace capwatch::kinematics {
namespace {

using capwatch::testing::CliRun;
using capwatch::testing::cli_run;
using testing::data_path;
using testing::kCapsules;
using testing::kCell;
using testing::kUrdf;
using capwatch::testing::slurp;
using testing::TempDir;

CliRun generate(const TempDir& dir, const std::string& name, int robots, const std::string& layout) {
  return cli_run({"cell", "--robots", std::to_string(robots), "--layout", layout, "--spacing", "1",
                  "--model", kUrdf, "--capsules", kCapsules, "--out", dir.path(name + ".ini")});
}

TEST(CellGenerator, WritesValidCellsOfTwoToSixteenRobots) {
  TempDir dir;
  for (const std::string layout : {"ring", "line"}) {
    for (const int n : {2, 4, 8, 16}) {
      const std::string name = layout + std::to_string(n);
      const CliRun r = generate(dir, name, n, layout);
      ASSERT_EQ(r.rc, 0) << r.err;
      const Cell cell = Cell::load(dir.path(name + ".ini"));
      ASSERT_EQ(cell.robots().size(), static_cast<std::size_t>(n));
      EXPECT_EQ(cell.num_joints(), 6u * n);
      EXPECT_EQ(cell.num_components(), 6u * n);
      const std::vector<PairIndex> pairs =
          load_candidates(cell, dir.path(name + ".candidates.csv"));
      EXPECT_EQ(pairs, conservative_candidates(cell)) << name;
      const std::vector<PairIndex> inter = inter_robot_pairs(cell, pairs);
      EXPECT_FALSE(inter.empty()) << name;
      // Neighbouring bases are 1 m apart, and robots two places apart on a line (2 m) are out of
      // each other's reach (0.58 m wrist reach each).
      for (std::size_t i = 1; i < cell.robots().size(); ++i) {
        if (layout == "ring" && i + 1 != cell.robots().size()) {
          EXPECT_NEAR((cell.robots()[i].X_WB.translation() -
                       cell.robots()[i - 1].X_WB.translation()).norm(), 1.0, 1e-12);
        }
      }
      if (layout == "line") {
        for (const PairIndex& p : inter) {
          const long ra = static_cast<long>(cell.robot_of(p.a)), rb = static_cast<long>(cell.robot_of(p.b));
          EXPECT_EQ(std::abs(ra - rb), 1) << cell.pair_name(p);
        }
        // (n - 1) neighbouring robot pairs, each standing as the two robots of line2.
        ASSERT_EQ(generate(dir, "line2_again", 2, "line").rc, 0);
        const Cell two = Cell::load(dir.path("line2_again.ini"));
        EXPECT_EQ(inter.size(), static_cast<std::size_t>(n - 1) *
                                    inter_robot_pairs(two, load_candidates(two, "")).size())
            << name;
      }
    }
  }
}

TEST(CellGenerator, TheTwoRobotRingIsTheDefaultCellMoved) {
  // Two robots 1 m apart facing each other, centred on the origin instead of at x = 0 and 1: the
  // same candidate pairs by name as the default cell.
  TempDir dir;
  ASSERT_EQ(generate(dir, "ring2", 2, "ring").rc, 0);
  const Cell ring = Cell::load(dir.path("ring2.ini"));
  const Cell two = Cell::load(kCell);
  const auto a = load_candidates(ring, dir.path("ring2.candidates.csv"));
  const auto b = load_candidates(two, "");
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(ring.pair_name(a[i]), two.pair_name(b[i]));
}

TEST(CellGenerator, TheShippedCellsAreWhatTheCommandWrites) {
  // data/cells/irb120_<layout><n>.ini and their candidate files: same base poses and the same
  // candidate pairs as a fresh `capwatch cell` (scripts/generate_cells.sh writes them).
  TempDir dir;
  for (const std::string layout : {"ring", "line"}) {
    for (const int n : {2, 4, 8, 16}) {
      const std::string name = "irb120_" + layout + std::to_string(n);
      ASSERT_EQ(generate(dir, name, n, layout).rc, 0);
      const Cell fresh = Cell::load(dir.path(name + ".ini"));
      const Cell shipped = Cell::load(data_path("cells/" + name + ".ini"));
      ASSERT_EQ(fresh.robots().size(), shipped.robots().size()) << name;
      for (std::size_t r = 0; r < fresh.robots().size(); ++r) {
        EXPECT_TRUE(fresh.robots()[r].X_WB.isApprox(shipped.robots()[r].X_WB, 0.0)) << name;
      }
      EXPECT_EQ(load_candidates(fresh, dir.path(name + ".candidates.csv")),
                load_candidates(shipped, data_path("cells/" + name + ".candidates.csv")))
          << name;
    }
  }
}

TEST(CellGenerator, BadFlagsAreOneLineExitTwo) {
  // Robots outside [1, 32], an unknown layout, a non-positive spacing, an output that is not .ini
  // and a missing model are refused before anything is written.
  TempDir dir;
  const std::string out = dir.path("c.ini");
  auto run = [&](std::vector<std::string> extra) {
    std::vector<std::string> args{"cell", "--model", kUrdf, "--capsules", kCapsules};
    args.insert(args.end(), extra.begin(), extra.end());
    const CliRun r = cli_run(args);
    EXPECT_EQ(r.rc, cli::kExitBadInput) << r.out << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    return r.err;
  };
  EXPECT_NE(run({"--robots", "0", "--out", out}).find("cell_robots"), std::string::npos);
  EXPECT_NE(run({"--robots", "33", "--out", out}).find("cell_robots"), std::string::npos);
  EXPECT_NE(run({"--robots", "2", "--layout", "star", "--out", out}).find("star"),
            std::string::npos);
  EXPECT_NE(run({"--robots", "2", "--spacing", "0", "--out", out}).find("--spacing"),
            std::string::npos);
  EXPECT_NE(run({"--robots", "2", "--out", dir.path("c.txt")}).find(".ini"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(CellGenerator, AModelPathTheCellFileWouldReadBackAsAnotherIsRefused) {
  // Proves `cell` refuses a model or capsule path that its INI output would read back as another
  // file: "irb120.urdf #narrow" was written as is and read back as "irb120.urdf" (" #" starts a
  // comment), so a cell meant for a model with narrow limits loaded the wide one, and the watchdog
  // answered GO at joint values the intended model forbids. Nothing is written.
  TempDir dir;
  std::filesystem::copy_file(kUrdf, dir.path("irb120.urdf"));
  const std::string narrow = dir.file("irb120.urdf #narrow", slurp(kUrdf));
  const std::string semicolon = dir.file("caps ;2.ini", slurp(kCapsules));
  const std::string out = dir.path("c.ini");
  const CliRun m = cli_run({"cell", "--robots", "2", "--model", narrow, "--capsules", kCapsules,
                            "--out", out});
  EXPECT_EQ(m.rc, cli::kExitBadInput) << m.out << m.err;
  EXPECT_EQ(m.err.find("capwatch cell: --model: 'irb120.urdf #narrow' cannot be written as an INI "
                       "value: a '#' or ';' at its start or after a blank starts a comment, so it "
                       "would be read back without its end ' #narrow'"),
            0u)
      << m.err;
  const CliRun c = cli_run({"cell", "--robots", "2", "--model", kUrdf, "--capsules", semicolon,
                            "--out", out});
  EXPECT_EQ(c.rc, cli::kExitBadInput) << c.out << c.err;
  EXPECT_NE(c.err.find("--capsules: "), std::string::npos) << c.err;
  EXPECT_EQ(std::count(c.err.begin(), c.err.end(), '\n'), 1) << c.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(dir.path("c.candidates.csv")));
}

TEST(CellGenerator, EveryOutputIsCheckedBeforeEitherIsWritten) {
  // Proves a bad output of `cell` (the candidates path a folder, the cell path a folder or under a
  // missing folder, the candidates path the capsule file it reads) is exit 2 with one line naming
  // that path and its flag, with nothing printed and nothing written: the .ini was written first
  // and the candidates failed after it (exit 1, or exit 2 with the .ini already replaced).
  TempDir dir;
  std::filesystem::create_directories(dir.path("c.candidates.csv"));
  std::filesystem::create_directories(dir.path("d.ini"));
  const std::string capsule_text = slurp(kCapsules);
  const std::string input = dir.file("f.candidates.csv", capsule_text);
  const std::string kept = dir.file("f.ini", "precious\n");
  const std::string candidates_flag = "--out (its candidates file)";
  struct Case {
    std::string out, capsules, refused, flag;
  };
  const std::vector<Case> cases{
      {dir.path("c.ini"), kCapsules, dir.path("c.candidates.csv"), candidates_flag},
      {dir.path("d.ini"), kCapsules, dir.path("d.ini"), "--out"},
      {dir.path("missing/e.ini"), kCapsules, dir.path("missing/e.ini"), "--out"},
      {kept, input, input, candidates_flag}};
  for (const Case& c : cases) {
    const CliRun r = cli_run({"cell", "--robots", "2", "--model", kUrdf, "--capsules", c.capsules,
                              "--out", c.out});
    EXPECT_EQ(r.rc, cli::kExitBadInput) << r.err;
    EXPECT_EQ(r.err.find("capwatch cell: " + c.refused + ": " + c.flag + ": "), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.out, "");
  }
  EXPECT_EQ(slurp(kept), "precious\n");
  EXPECT_EQ(slurp(input), capsule_text);
  EXPECT_FALSE(std::filesystem::exists(dir.path("c.ini")));
  EXPECT_FALSE(std::filesystem::exists(dir.path("d.candidates.csv")));
  EXPECT_TRUE(std::filesystem::is_empty(dir.path("c.candidates.csv")));
  EXPECT_TRUE(std::filesystem::is_empty(dir.path("d.ini")));
  EXPECT_FALSE(std::filesystem::exists(dir.path("missing")));
}

}  // namespace
}  // namespace capwatch::kinematics
