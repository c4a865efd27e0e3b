// The replay and evaluate commands on malformed input: exit 2 with file, row and column.
#include "capwatch/testing/cli_run.hpp"
#include "capwatch/testing/temp_dir.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace capwatch {
namespace {

const std::string kRoot = CAPWATCH_SOURCE_DIR;
using testing::CliRun;
CliRun run(const std::vector<std::string>& args) { return testing::cli_run(args); }

TEST(ReplayCli, MalformedTrajectoriesExitTwoWithFileRowAndColumn) {
  const auto dir = std::filesystem::temp_directory_path() / "capwatch_replay_cli";
  std::filesystem::create_directories(dir);
  const std::string header = "t,r1.q1,r1.q2,r1.q3,r1.q4,r1.q5,r1.q6,r2.q1,r2.q2,r2.q3,r2.q4,r2.q5,r2.q6\n";
  const std::string good = "0,0,0,0,0,0,0,0,0,0,0,0,0\n";
  const auto file = (dir / "bad.csv").string();
  std::ofstream(file) << header << good << "0.004,0,0,x,0,0,0,0,0,0,0,0,0\n";
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  CliRun r = run({"replay", "--cell", cell, "--trajectory", file});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(file + ":3: row 1, column r1.q3: 'x' is not a number"), std::string::npos)
      << r.err;
  std::ofstream(file) << "t,r1.q1\n";
  r = run({"replay", "--cell", cell, "--trajectory", file});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(file + ":1: header column 3"), std::string::npos) << r.err;
  r = run({"replay", "--cell", cell, "--trajectory", file, "--criterion", "psychic"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--criterion: unknown value 'psychic'"), std::string::npos) << r.err;
  std::filesystem::remove_all(dir);
}

TEST(ReplayCli, SummaryAndCyclesFiles) {
  const auto dir = std::filesystem::temp_directory_path() / "capwatch_replay_out";
  std::filesystem::remove_all(dir);
  const CliRun r = run({"replay", "--cell", kRoot + "/data/cells/two_irb120.ini", "--trajectory",
                        kRoot + "/data/trajectories/collide_fast_s5.csv", "--backend", "paper",
                        "--out", dir.string()});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("\"stopped_in_time\":true"), std::string::npos);
  std::ifstream cycles(dir / "cycles.csv");
  std::string line;
  std::getline(cycles, line);
  EXPECT_EQ(line, "t,verdict,min_margin,pair,skipped,condition_max,reason,escalated,detail");
  std::size_t rows = 0;
  while (std::getline(cycles, line)) ++rows;
  EXPECT_EQ(rows, 750u);
  EXPECT_TRUE(std::filesystem::exists(dir / "summary.json"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace capwatch
