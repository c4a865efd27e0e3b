// Trajectory generator and CSV: limits respected (position, velocity, acceleration by finite
// differences), determinism, exact round trip, bad files rejected with file, line and column, and
// the cell validity predicates answer as their definition.
#include "capwatch/backends/exact.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/rng.hpp"
#include "capwatch/experiments/trajectory_generator.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/kinematics/cell.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include <unistd.h>

namespace capwatch {
namespace {

RobotMotionLimits robot(const std::string& name) {
  RobotMotionLimits r;
  r.name = name;
  r.lower_rad = {-2.87979, -1.91986, -1.91986, -2.79253, -2.094395, -6.98132};
  r.upper_rad = {2.87979, 1.91986, 1.22173, 2.79253, 2.094395, 6.98132};
  r.velocity_radps = {4.36332, 4.36332, 4.36332, 5.58505, 5.58505, 7.33038};
  for (double v : r.velocity_radps) r.acceleration_radps2.push_back(4.0 * v);
  return r;
}

const std::vector<RobotMotionLimits> kRobots{robot("r1"), robot("r2")};

TEST(Trajectory, RespectsPositionVelocityAndAccelerationLimits) {
  TrajectoryOptions o;
  o.duration_s = 20.0;
  o.seed = 3;
  const Trajectory t = generate_trajectory(kRobots, o);
  ASSERT_EQ(t.t_s.size(), 5001u);
  EXPECT_DOUBLE_EQ(t.t_s.back(), 20.0);
  double worst_v = 0.0, worst_a = 0.0;  // as fractions of the limit
  for (std::size_t i = 0; i < t.t_s.size(); ++i) {
    for (std::size_t r = 0; r < 2; ++r) {
      for (std::size_t j = 0; j < 6; ++j) {
        const std::size_t c = t.offset(r) + j;
        EXPECT_GE(t.q_rad[i][c], kRobots[r].lower_rad[j]);
        EXPECT_LE(t.q_rad[i][c], kRobots[r].upper_rad[j]);
        if (i >= 1) {
          const double v = (t.q_rad[i][c] - t.q_rad[i - 1][c]) / o.period_s;
          worst_v = std::max(worst_v, std::abs(v) / kRobots[r].velocity_radps[j]);
        }
        if (i >= 2) {
          const double a = (t.q_rad[i][c] - 2 * t.q_rad[i - 1][c] + t.q_rad[i - 2][c]) /
                           (o.period_s * o.period_s);
          worst_a = std::max(worst_a, std::abs(a) / kRobots[r].acceleration_radps2[j]);
        }
      }
    }
  }
  // Finite differences of the cosine profile never exceed its analytic peaks.
  EXPECT_LE(worst_v, 1.0 + 1e-9);
  EXPECT_LE(worst_a, 1.0 + 1e-6);
  EXPECT_GT(worst_v, 0.2) << "the motions should be fast, not crawling";
}

TEST(Trajectory, SameSeedSameTrajectoryOtherSeedOther) {
  TrajectoryOptions o;
  o.duration_s = 2.0;
  o.seed = 9;
  const Trajectory a = generate_trajectory(kRobots, o), b = generate_trajectory(kRobots, o);
  EXPECT_EQ(a.q_rad, b.q_rad);
  o.seed = 10;
  EXPECT_NE(generate_trajectory(kRobots, o).q_rad, a.q_rad);
}

TEST(Trajectory, CsvRoundTripIsExact) {
  TrajectoryOptions o;
  o.duration_s = 0.5;
  const Trajectory a = generate_trajectory(kRobots, o);
  std::stringstream s;
  write_trajectory_csv(a, s);
  EXPECT_EQ(s.str().substr(0, s.str().find('\n')),
            "t,r1.q1,r1.q2,r1.q3,r1.q4,r1.q5,r1.q6,r2.q1,r2.q2,r2.q3,r2.q4,r2.q5,r2.q6");
  const Trajectory b = read_trajectory_csv(s, "mem.csv", {"r1", "r2"}, {6, 6});
  EXPECT_EQ(a.t_s, b.t_s);
  EXPECT_EQ(a.q_rad, b.q_rad);
}

TEST(Trajectory, InterpolationIsLinearAndClamped) {
  Trajectory t;
  t.robot_names = {"r"};
  t.joints_per_robot = {1};
  t.t_s = {0.0, 1.0};
  t.q_rad = {{0.0}, {2.0}};
  std::vector<double> q;
  interpolate(t, 0.25, q);
  EXPECT_DOUBLE_EQ(q[0], 0.5);
  interpolate(t, -1.0, q);
  EXPECT_DOUBLE_EQ(q[0], 0.0);
  interpolate(t, 5.0, q);
  EXPECT_DOUBLE_EQ(q[0], 2.0);
}

std::string error_of(const std::string& text) {
  std::istringstream in(text);
  try {
    read_trajectory_csv(in, "traj.csv", {"r1"}, {2});
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Trajectory, BadFilesNameFileLineAndColumn) {
  EXPECT_EQ(error_of("t,r1.q1,r9.q2\n"),
            "traj.csv:1: header column 3: expected 'r1.q2', got 'r9.q2'");
  EXPECT_EQ(error_of("t,r1.q1\n"), "traj.csv:1: header column 3: expected 'r1.q2', got '<missing>'");
  // A header field of 100 kB is cut to an excerpt: one error line (it was repeated whole).
  const std::string long_header = error_of("t,r1.q1," + std::string(100000, 'x') + "\n");
  EXPECT_EQ(long_header.rfind("traj.csv:1: header column 3: expected 'r1.q2', got 'xxx", 0), 0u);
  EXPECT_LT(long_header.size(), 200u) << long_header.size();
  EXPECT_EQ(error_of("t,r1.q1,r1.q2\n0,1\n"), "traj.csv:2: row 0: expected 3 columns, got 2");
  EXPECT_EQ(error_of("t,r1.q1,r1.q2\n0,1,x\n"),
            "traj.csv:2: row 0, column r1.q2: 'x' is not a number");
  EXPECT_EQ(error_of("t,r1.q1,r1.q2\n0,1,2\n0,1,2\n"),
            "traj.csv:3: row 1, column t: time 0 does not increase");
  EXPECT_EQ(error_of("t,r1.q1,r1.q2\nnan,1,2\n"), "traj.csv:2: row 0, column t: 'nan' is not finite");
  // Times outside the clock times a trajectory holds, and steps too short for eq. (4) to divide
  // by, are refused at their row (-1e300 to 1e300 gave a lead time of -6e299 s; steps of 5e-324 s
  // a first stop at 4.9e-324 s).
  EXPECT_EQ(error_of("t,r1.q1,r1.q2\n-1e300,1,2\n1e300,1,2\n"),
            "traj.csv:2: row 0, column t: -1e+300 is outside the limit sample_time = "
            "[-10000000000, 10000000000] s");
  EXPECT_EQ(error_of("t,r1.q1,r1.q2\n0,1,2\n5e-324,1,2\n"),
            "traj.csv:3: row 1, column t: time 5e-324 is 5e-324 s after the last, below the limit "
            "sample_step = [1e-04, 20000000000] s");
  // The shortest period is met to the rounding of the times: the generator's k * 1e-4 steps, and
  // steps of 1e-4 s at Unix seconds (they were refused as 9.999999999999999e-05 s).
  EXPECT_EQ(error_of("t,r1.q1,r1.q2\n0.00030000000000000003,1,2\n0.0004,1,2\n"), "");
  EXPECT_EQ(error_of("t,r1.q1,r1.q2\n1700000000,1,2\n1700000000.0001,1,2\n"), "");
  EXPECT_NE(error_of("t,r1.q1,r1.q2\n0,1,2\n0.00009,1,2\n"), "");
  // Unix seconds at 250 Hz are clock times in the domain.
  EXPECT_EQ(error_of("t,r1.q1,r1.q2\n1700000000,1,2\n1700000000.004,1,2\n"), "");
  EXPECT_EQ(error_of(""), "traj.csv: header: file is empty");
  // A NaN joint value is data (a sensor fault), not a malformed file.
  EXPECT_EQ(error_of("t,r1.q1,r1.q2\n0,nan,2\n0.004,1,2\n"), "");
}

}  // namespace
}  // namespace capwatch

namespace capwatch {
namespace {

TEST(Trajectory, TheGeneratorMakesAtLeastTwoAndAtMostTheLimitOfSamples) {
  // Proves the generator shares the reader's rule: a duration shorter than one period (one sample)
  // and a duration / period above limits::trajectory_samples are InputErrors naming the limit,
  // and one period gives exactly the two samples a replay needs.
  TrajectoryOptions o;
  o.duration_s = 0.003;
  try {
    generate_trajectory({robot("r1")}, o);
    ADD_FAILURE() << "one sample accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("limit trajectory_samples = [2, 10000000]"),
              std::string::npos)
        << e.what();
  }
  o.duration_s = 3600;
  o.period_s = 0.0001;  // 3.6e7 samples
  EXPECT_THROW(generate_trajectory({robot("r1")}, o), InputError);
  o.duration_s = 0.004;
  o.period_s = 0.004;
  EXPECT_EQ(generate_trajectory({robot("r1")}, o).t_s.size(), 2u);
  EXPECT_EQ(trajectory_sample_count(10.0, 0.004, {}), 2501u);
}

}  // namespace
}  // namespace capwatch

namespace capwatch {
namespace {

// The definition add_cell_validity's robot_valid answers: FK of the robot alone, and every one of
// its own candidate pairs (robot-local indices) at a positive distance through exact, one pair at a
// time.
bool robot_clear_by_definition(const kinematics::CellRobot& r, const std::vector<PairIndex>& mine,
                               std::span<const double> q) {
  kinematics::FkResult fk = r.model.chain().make_result();
  std::vector<Capsule> caps(r.model.num_capsules());
  r.model.chain().forward(q, r.X_WB, fk);
  r.model.capsules(fk, caps);
  ExactBackend exact;
  return std::all_of(mine.begin(), mine.end(), [&](const PairIndex& p) {
    return exact.distance(caps[p.a], caps[p.b]).distance_m > 0.0;
  });
}

TEST(Trajectory, ACellThatAdmitsNoMotionIsAnInputErrorOnTheCellFile) {
  // Two robots on one base overlap in every configuration: no valid start exists. That is bad
  // input (exit 2 naming the cell file), not an internal error.
  const std::string data = std::string(CAPWATCH_SOURCE_DIR) + "/data/";
  std::ifstream in(data + "cells/two_irb120.ini");
  std::stringstream text;
  text << in.rdbuf();
  std::string cell_text = text.str();
  for (std::size_t at; (at = cell_text.find("../")) != std::string::npos;) {
    cell_text.replace(at, 3, data);
  }
  const std::string moved = "base_xyz_m = 1.0, 0, 0";
  const std::size_t at = cell_text.find(moved);
  ASSERT_NE(at, std::string::npos);
  cell_text.replace(at, moved.size(), "base_xyz_m = 0, 0, 0");
  const std::string path =
      (std::filesystem::temp_directory_path() / ("capwatch_same_base_" +
                                                 std::to_string(::getpid()) + ".ini"))
          .string();
  std::ofstream(path) << cell_text;
  const kinematics::Cell cell = kinematics::Cell::load(path);
  CellMotionSettings settings;
  settings.options.duration_s = 0.1;
  settings.options.max_draws = 50;
  try {
    generate_cell_trajectory(cell, kinematics::load_candidates(cell, ""), settings, 1);
    ADD_FAILURE() << "a trajectory of robots on one base";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), path);
    EXPECT_NE(std::string(e.what()).find("no valid start of the cell in 50 draws"),
              std::string::npos)
        << e.what();
  }
  std::filesystem::remove(path);
}

TEST(Trajectory, AContinuousJointMovesWithinOneTurn) {
  // Proves the generator draws a continuous joint (infinite limits) in [-pi, pi], as candidates and
  // the experiment's configurations do (kinematics::sampling_lower/upper): it drew from infinite
  // limits, every draw was NaN, and a cell with a continuous joint had "no valid start
  // configuration in 10000 draws" (and a typo in that message).
  const std::string data = std::string(CAPWATCH_SOURCE_DIR) + "/data/";
  std::stringstream urdf, cell_text;
  urdf << std::ifstream(data + "robots/irb120.urdf").rdbuf();
  cell_text << std::ifstream(data + "cells/two_irb120.ini").rdbuf();
  std::string model = urdf.str();
  const std::string revolute = "<joint name=\"joint_1\" type=\"revolute\">";
  ASSERT_NE(model.find(revolute), std::string::npos);
  model.replace(model.find(revolute), revolute.size(),
                "<joint name=\"joint_1\" type=\"continuous\">");
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("capwatch_continuous_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "continuous.urdf") << model;
  std::string cell = cell_text.str();
  for (std::size_t at; (at = cell.find("../robots/irb120.urdf")) != std::string::npos;) {
    cell.replace(at, 21, (dir / "continuous.urdf").string());
  }
  for (std::size_t at; (at = cell.find("../")) != std::string::npos;) cell.replace(at, 3, data);
  std::ofstream(dir / "cell.ini") << cell;
  const kinematics::Cell c = kinematics::Cell::load((dir / "cell.ini").string());
  ASSERT_TRUE(std::isinf(c.lower_limits()[0]));
  CellMotionSettings settings;
  settings.options.duration_s = 4.0;
  const Trajectory t = generate_cell_trajectory(c, kinematics::load_candidates(c, ""), settings, 1);
  ASSERT_GE(t.q_rad.size(), 2u);
  for (const auto& q : t.q_rad) {
    for (const std::size_t j : {std::size_t{0}, std::size_t{6}}) {  // joint_1 of r1 and of r2
      EXPECT_TRUE(q[j] >= -std::numbers::pi && q[j] <= std::numbers::pi) << q[j];
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(Trajectory, CellValidityAnswersAsEveryPairThroughExactWould) {
  // robot_valid carries a checked configuration's distances to nearby ones with the lever-arm
  // bound and asks exact's lean batch for the rest. Walked as the generator walks a segment
  // (0.01 rad steps of the largest joint) between seeded random configurations, and at random
  // jumps, its answer is the definition's at every point, on the default cell and the one with
  // tools. Both answers occur often, so a predicate that always says one of them fails. (This
  // proves the answers, not that the carry-over saves work: that is the evaluate timing of
  // scripts/bench.sh.)
  for (const char* file : {"two_irb120.ini", "two_irb120_tool.ini"}) {
    const kinematics::Cell cell =
        kinematics::Cell::load(std::string(CAPWATCH_SOURCE_DIR) + "/data/cells/" + file);
    const std::vector<PairIndex> candidates = kinematics::load_candidates(cell, "");
    TrajectoryOptions o;
    add_cell_validity(cell, candidates, o);
    ASSERT_TRUE(o.robot_valid && o.start_valid);
    Rng rng(17);
    int valid = 0, invalid = 0;
    for (std::size_t robot = 0; robot < cell.robots().size(); ++robot) {
      const auto& r = cell.robots()[robot];
      std::vector<PairIndex> mine;
      for (const PairIndex& p : candidates) {
        const auto lo = r.first_component, hi = r.first_component + r.model.num_capsules();
        if (p.a >= lo && p.a < hi && p.b >= lo && p.b < hi) {
          mine.push_back(
              {static_cast<std::uint32_t>(p.a - lo), static_cast<std::uint32_t>(p.b - lo)});
        }
      }
      ASSERT_FALSE(mine.empty()) << file;
      auto draw = [&] {
        std::vector<double> q;
        for (const auto& j : r.model.chain().joints()) q.push_back(rng.uniform(j.lower, j.upper));
        return q;
      };
      std::vector<double> from = draw();
      for (int segment = 0; segment < 40; ++segment) {
        const std::vector<double> to = draw();
        double largest = 0.0;
        for (std::size_t j = 0; j < to.size(); ++j) {
          largest = std::max(largest, std::abs(to[j] - from[j]));
        }
        const int steps = std::max(1, static_cast<int>(std::ceil(largest / 0.01)));
        std::vector<double> x(to.size());
        for (int k = 1; k <= steps; ++k) {
          const double w = static_cast<double>(k) / steps;
          for (std::size_t j = 0; j < x.size(); ++j) x[j] = from[j] + w * (to[j] - from[j]);
          const bool expected = robot_clear_by_definition(r, mine, x);
          ASSERT_EQ(o.robot_valid(robot, x), expected) << file << " robot " << robot << " segment "
                                                       << segment << " step " << k;
          ++(expected ? valid : invalid);
        }
        from = to;
      }
      // A non-finite joint right after a clear configuration, whose distances would otherwise be
      // carried over, is never answered clear.
      std::vector<double> clear = draw();
      while (!robot_clear_by_definition(r, mine, clear)) clear = draw();
      ASSERT_TRUE(o.robot_valid(robot, clear)) << file;
      std::vector<double> bad = clear;
      bad[2] = std::nan("");
      EXPECT_FALSE(o.robot_valid(robot, bad)) << file;
    }
    EXPECT_GT(valid, 100) << file;
    EXPECT_GT(invalid, 100) << file;
  }
}

}  // namespace
}  // namespace capwatch
