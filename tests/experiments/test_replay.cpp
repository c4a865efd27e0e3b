// Replay and ground truth on the default cell: shipped colliding trajectories stop in time with
// exact and the bound criterion, safe ones never stop, first_contact_time brackets the contact,
// NaN and out-of-limit joints stop with the reason, and the replay CLI rejects malformed files.
#include "capwatch/backends/all.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/experiments/cli.hpp"
#include "capwatch/experiments/replay.hpp"
#include "capwatch/kinematics/cell.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <new>
#include <sstream>

// Counts global allocations in this binary, to prove that a full cycle of the cell makes none. The
// replacement pairs malloc with free, which GCC cannot see through and warns about.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace capwatch {
namespace {

const std::string kRoot = CAPWATCH_SOURCE_DIR;

class ReplayTest : public ::testing::Test {
 protected:
  kinematics::Cell cell = kinematics::Cell::load(kRoot + "/data/cells/two_irb120.ini");
  std::vector<PairIndex> pairs = inter_robot_pairs(cell, load_candidates(cell, ""));
  Registry registry = make_registry();

  Trajectory load(const std::string& name) {
    return read_trajectory_csv(kRoot + "/data/trajectories/" + name, robot_names(cell),
                               joints_per_robot(cell));
  }
  // Smallest reference surface distance over the pairs at time t.
  double min_distance(const Trajectory& t, double time) {
    std::vector<double> q;
    interpolate(t, time, q);
    std::vector<Capsule> caps = cell.make_capsule_buffer();
    cell.capsules_W(q, caps);
    ReferenceBackend ref;
    double d = INFINITY;
    for (const auto& p : pairs) d = std::min(d, ref.distance(caps[p.a], caps[p.b]).distance_m);
    return d;
  }
};

TEST_F(ReplayTest, FirstContactTimeBracketsTheContact) {
  // The reported time is in contact and 1e-6 s earlier is not (bisection to 1e-9 s).
  const Trajectory t = load("collide_s5.csv");
  const auto tc = first_contact_time(cell, pairs, t, 8);
  ASSERT_TRUE(tc.has_value());
  EXPECT_LT(min_distance(t, *tc), 0.0);
  EXPECT_GT(min_distance(t, *tc - 1e-6), 0.0);
  // A coarser grid finds the same first contact (the approach is not a sub-millisecond graze).
  const auto coarse = first_contact_time(cell, pairs, t, 1);
  ASSERT_TRUE(coarse.has_value());
  EXPECT_NEAR(*coarse, *tc, 1e-8);
}

TEST_F(ReplayTest, SafeTrajectoriesHaveNoContactAndNeverStop) {
  for (const char* name : {"safe_s6.csv", "safe_s14.csv"}) {
    const Trajectory t = load(name);
    ReplayOptions o;
    const ReplayResult r = replay(cell, pairs, t, o, registry);
    EXPECT_FALSE(r.summary.first_contact_t_s.has_value()) << name;
    EXPECT_EQ(r.summary.stop_cycles, 0u) << name;
    EXPECT_TRUE(r.summary.stopped_in_time);
    EXPECT_FALSE(r.summary.false_stop);
    EXPECT_EQ(r.cycles.size(), t.t_s.size() - 1);  // the first sample primes the watchdog
  }
}

TEST_F(ReplayTest, CollidingTrajectoriesStopInTimeWithExactAndTheBoundCriterion) {
  for (const char* name : {"collide_s5.csv", "collide_s18.csv", "collide_fast_s5.csv"}) {
    const Trajectory t = load(name);
    for (const Criterion c : {Criterion::paper, Criterion::bound}) {
      ReplayOptions o;
      o.backend = "exact";
      o.watchdog.criterion = c;
      const ReplayResult r = replay(cell, pairs, t, o, registry);
      SCOPED_TRACE(std::string(name) + " " + std::string(to_string(c)));
      ASSERT_TRUE(r.summary.first_contact_t_s.has_value());
      ASSERT_TRUE(r.summary.first_stop_t_s.has_value());
      EXPECT_TRUE(r.summary.stopped_in_time);
      EXPECT_GE(r.summary.lead_time_s, o.watchdog.response_time_s);
      EXPECT_TRUE(r.summary.warned_in_time);
      EXPECT_EQ(r.summary.first_stop_reason, "predicted_contact");
    }
  }
}

TEST_F(ReplayTest, BoundCriterionStopsNoLaterThanItNeeds) {
  // The bound covers every point of both capsules; with the speeds measured it cannot be less
  // conservative than the critical-point term on these approaches.
  const Trajectory t = load("collide_s18.csv");
  ReplayOptions paper, bound;
  bound.watchdog.criterion = Criterion::bound;
  const auto rp = replay(cell, pairs, t, paper, registry);
  const auto rb = replay(cell, pairs, t, bound, registry);
  EXPECT_LE(*rb.summary.first_stop_t_s, *rp.summary.first_stop_t_s);
}

TEST_F(ReplayTest, NaNAndOutOfLimitJointsStopWithTheReason) {
  Trajectory t = load("safe_s6.csv");
  t.q_rad[100][2] = std::nan("");                        // r1.q3
  t.q_rad[200][6] = cell.upper_limits()[6] + 0.1;        // r2.q1 beyond its limit
  const ReplayResult r = replay(cell, pairs, t, ReplayOptions{}, registry);
  const CycleRecord& a = r.cycles[99];  // cycle i is sample i + 1
  EXPECT_TRUE(a.verdict.stop);
  EXPECT_EQ(a.verdict.reason, StopReason::invalid_input);
  EXPECT_EQ(a.detail, "r1.q3=nan");
  const CycleRecord& b = r.cycles[199];
  EXPECT_TRUE(b.verdict.stop);
  EXPECT_NE(b.detail.find("r2.q1="), std::string::npos);
  EXPECT_NE(b.detail.find("outside"), std::string::npos);
  // The cycle after a bad sample has no valid history for the paper criterion: still stop.
  EXPECT_TRUE(r.cycles[100].verdict.stop);
  EXPECT_EQ(r.cycles[100].verdict.reason, StopReason::no_history);
  EXPECT_FALSE(r.cycles[101].verdict.stop);
}

TEST_F(ReplayTest, PaperBackendSkipsTheZeroLengthWristForeverAndFallsBack) {
  // The URDF puts joint 6 at the flange: link 6 has zero length and the paper solver reports every
  // pair with it degenerate. Under `previous` the second skip in a row escalates to exact.
  const Trajectory t = load("collide_s5.csv");
  ReplayOptions o;
  o.backend = "paper";
  const ReplayResult r = replay(cell, pairs, t, o, registry);
  EXPECT_EQ(r.summary.longest_skip_streak, r.summary.cycles);
  EXPECT_GT(r.summary.escalated_pair_cycles, 0u);
  EXPECT_TRUE(r.summary.stopped_in_time);
  o.watchdog.skip_policy = SkipPolicy::stop;
  const ReplayResult s = replay(cell, pairs, t, o, registry);
  EXPECT_EQ(s.summary.first_stop_reason, "skipped_pair");
  EXPECT_DOUBLE_EQ(*s.summary.first_stop_t_s, t.t_s[1]);
}

TEST_F(ReplayTest, SpeedBoundsOfTheCellChain) {
  // Link 1 of r1 turns about its own axis only: bound = qdot1 * (0 lever along the segment + r).
  std::vector<Capsule> caps = cell.make_capsule_buffer();
  cell.capsules_W(std::vector<double>(12, 0.0), caps);
  std::vector<double> qdot(12, 0.0), out(cell.num_components());
  qdot[0] = 2.0;
  cell_speed_bounds(cell, caps, qdot, out);
  EXPECT_NEAR(out[0], 2.0 * (0.29 + 0.117), 1e-12);  // sum of lengths from joint 1 + radius
  EXPECT_NEAR(out[6], 0.0, 0.0);                    // r2 does not move
  EXPECT_GT(out[5], out[1]);                         // farther out along the chain, faster
}

TEST_F(ReplayTest, AFullCycleOfTheCellAllocatesNothing) {
  // FK of both robots, the bound criterion's speed bounds and the watchdog step, as in replay.
  const Trajectory t = load("collide_s5.csv");
  for (const Criterion c : {Criterion::paper, Criterion::bound}) {
    WatchdogConfig config;
    config.criterion = c;
    Watchdog w(config, registry.create("paper"), registry.create("exact"), pairs,
               cell.num_components());
    std::vector<Capsule> caps = cell.make_capsule_buffer();
    std::vector<double> bounds(cell.num_components()), qdot(cell.num_joints(), 1.0);
    cell.capsules_W(t.q_rad[0], caps);
    w.prime(caps);
    const long before = g_allocations.load();
    for (std::size_t i = 1; i < 200; ++i) {
      cell.capsules_W(t.q_rad[i], caps);
      cell_speed_bounds(cell, caps, qdot, bounds);
      w.step(caps, 0.004, bounds);
    }
    EXPECT_EQ(g_allocations.load() - before, 0) << to_string(c);
  }
}

struct CliRun {
  int rc;
  std::string out, err;
};
CliRun run(std::vector<std::string> args) {
  std::ostringstream out, err;
  const int rc = cli::run(args, {out, err});
  return {rc, out.str(), err.str()};
}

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
