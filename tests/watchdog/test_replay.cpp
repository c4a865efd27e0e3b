// Replay and ground truth on the default cell: shipped colliding trajectories stop in time with
// exact and the bound criterion, safe ones never stop, first_contact_time brackets the contact,
// NaN and out-of-limit joints stop with the reason (and an infinite value of a continuous joint,
// whose limits are infinite), and the replay CLI rejects malformed files.
#include "capwatch/backends/all.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/watchdog/ground_truth.hpp"
#include "capwatch/watchdog/replay.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/kinematics/cell.hpp"

#include "capwatch/testing/allocation_counter.hpp"
#include "capwatch/testing/temp_dir.hpp"
#include "capwatch/watchdog/cell_watchdog.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <sstream>
#include <tuple>


namespace capwatch {
namespace {

const std::string kRoot = CAPWATCH_SOURCE_DIR;

class ReplayTest : public ::testing::Test {
 protected:
  const kinematics::Cell cell = kinematics::Cell::load(kRoot + "/data/cells/two_irb120.ini");
  std::vector<PairIndex> pairs =
      kinematics::inter_robot_pairs(cell, kinematics::load_candidates(cell, ""));
  Registry registry = make_registry();

  Trajectory load(const std::string& name) {
    return read_trajectory_csv(kRoot + "/data/trajectories/" + name, cell.robot_names(),
                               cell.joints_per_robot());
  }
  // Smallest reference surface distance over the pairs at time t.
  double min_distance(const Trajectory& t, double time) {
    std::vector<double> q;
    interpolate(t, time, q);
    std::vector<Capsule> caps = cell.make_capsule_buffer();
    kinematics::CellState state = cell.make_state();
    cell.capsules_W(q, state, caps);
    ReferenceBackend ref;
    double d = INFINITY;
    for (const auto& p : pairs) d = std::min(d, ref.distance(caps[p.a], caps[p.b]).distance_m);
    return d;
  }
};

TEST_F(ReplayTest, FirstContactTimeEndsOnEpochTimestamps) {
  // Times near 1e9 s (Unix epoch seconds) are spaced 1.2e-7 s apart, wider than the bisection's
  // 1e-9 s: it ends when no double lies between its bounds (it looped forever before), one
  // spacing after the contact of the same trajectory shifted to start at 0.
  Trajectory t = load("collide_s5.csv");
  const auto tc = first_contact_time(cell, pairs, t, 8);
  ASSERT_TRUE(tc.has_value());
  for (double& time : t.t_s) time += 1e9;
  const auto shifted = first_contact_time(cell, pairs, t, 8);
  ASSERT_TRUE(shifted.has_value());
  EXPECT_NEAR(*shifted - 1e9, *tc, 1e-6);
}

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

// The ground truth's definition walked point by point: the joints joints_at(t, q) gives, at every
// grid point in order, every pair through `reference` (no screen, no batch, no bounds); bisection
// to 1e-9 s between the first grid point in contact and the one before it (`start` before the
// first), as first_contact_time and BrakingGroundTruth do it. `start` itself is taken as clear.
template <class JointsAt>
std::optional<double> walk_point_by_point(const kinematics::Cell& cell,
                                          const std::vector<PairIndex>& pairs, JointsAt joints_at,
                                          double start, const std::vector<double>& grid) {
  ReferenceBackend reference;
  kinematics::CellState state = cell.make_state();
  std::vector<Capsule> caps = cell.make_capsule_buffer();
  std::vector<double> q;
  auto contact_at = [&](double t) {
    joints_at(t, q);
    if (!std::all_of(q.begin(), q.end(), [](double v) { return std::isfinite(v); })) return false;
    cell.capsules_W_generic(q, state, caps);
    for (const PairIndex& p : pairs) {
      if (reference.distance(caps[p.a], caps[p.b]).distance_m < 0.0) return true;
    }
    return false;
  };
  double previous = start;
  for (const double t : grid) {
    if (!contact_at(t)) {
      previous = t;
      continue;
    }
    double lo = previous, hi = t;
    while (hi - lo > 1e-9) {
      const double mid = 0.5 * (lo + hi);
      (contact_at(mid) ? hi : lo) = mid;
    }
    return hi;
  }
  return std::nullopt;
}

std::optional<double> first_contact_point_by_point(const kinematics::Cell& cell,
                                                   const std::vector<PairIndex>& pairs,
                                                   const Trajectory& traj, int substeps) {
  const auto& ts = traj.t_s;
  std::vector<double> grid{ts.front()};  // the start is checked first
  for (std::size_t i = 0; i + 1 < ts.size(); ++i) {
    for (int k = 1; k <= substeps; ++k) {
      grid.push_back(k == substeps ? ts[i + 1]
                                   : ts[i] + (ts[i + 1] - ts[i]) * k / static_cast<double>(substeps));
    }
  }
  auto joints_at = [&](double t, std::vector<double>& q) { interpolate(traj, t, q); };
  return walk_point_by_point(cell, pairs, joints_at, ts.front(), grid);
}

TEST_F(ReplayTest, FirstContactTimeIsThePointByPointWalksAnswer) {
  // first_contact_time (exact screening in configuration batches of 8, grid points passed over
  // where the chain speed bounds prove every pair clear) gives exactly the time of the plain walk
  // that asks reference at every grid point, on colliding and safe shipped trajectories, and on
  // the whole cell's candidate pairs (robots' own pairs too).
  const std::vector<PairIndex> all = kinematics::load_candidates(cell, "");
  for (const auto& [name, watched] : {std::pair{"collide_s5.csv", all},
                                      std::pair{"collide_fast_s5.csv", pairs},
                                      std::pair{"safe_s6.csv", pairs}}) {
    const Trajectory t = load(name);
    {
      const auto fast = first_contact_time(cell, watched, t, 2);
      const auto plain = first_contact_point_by_point(cell, watched, t, 2);
      ASSERT_EQ(fast.has_value(), plain.has_value()) << name;
      if (fast) {
        EXPECT_EQ(*fast, *plain) << name;
      }
    }
  }
}

TEST_F(ReplayTest, SafeTrajectoriesHaveNoContactAndNeverStop) {
  for (const char* name : {"safe_s6.csv", "safe_s14.csv"}) {
    const Trajectory t = load(name);
    ReplayOptions o;
    const ReplayResult r = replay(cell, pairs, t, o, registry);
    EXPECT_FALSE(r.summary.first_contact_t_s.has_value()) << name;
    EXPECT_EQ(r.summary.stop_cycles, 0u) << name;
    EXPECT_EQ(r.summary.stopped_in_time, std::optional<bool>(true));
    EXPECT_EQ(r.summary.false_stop, std::optional<bool>(false));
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
      EXPECT_EQ(r.summary.stopped_in_time, std::optional<bool>(true));
      EXPECT_GE(r.summary.lead_time_s, o.watchdog.response_time_s);
      EXPECT_EQ(r.summary.warned_in_time, std::optional<bool>(true));
      EXPECT_EQ(r.summary.first_stop_reason, "predicted_contact");
    }
  }
}

// Proves the ground truth judges the robots, not the pair set: a watchdog on one pair that can
// never touch (r1.link1-r2.link1, out of each other's reach) says GO through collide_s5's contact,
// and the run is judged missed at that contact's time, not contact-free. judged_pairs is every
// cross-robot pair within reach plus the watched ones; for the default pairs it is those pairs.
TEST_F(ReplayTest, AContactOnAPairTheCandidatesLeaveOutIsJudgedMissedNotContactFree) {
  const Trajectory t = load("collide_s5.csv");
  const PairIndex far{*cell.component_index("r1.link1"), *cell.component_index("r2.link1")};
  ASSERT_TRUE(kinematics::without_unreachable(cell, std::vector{far}, 0.0).empty());
  EXPECT_EQ(kinematics::judged_pairs(cell, pairs), pairs);
  const std::vector<PairIndex> judged = kinematics::judged_pairs(cell, std::vector{far});
  EXPECT_EQ(judged.size(), pairs.size() + 1);
  EXPECT_TRUE(std::find(judged.begin(), judged.end(), far) != judged.end());

  ReplayOptions o;
  o.backend = "exact";
  const ReplayResult all = replay(cell, pairs, t, o, registry);
  const ReplayResult one = replay(cell, std::vector{far}, t, o, registry);
  ASSERT_TRUE(all.summary.first_contact_t_s.has_value());
  EXPECT_EQ(one.summary.first_contact_t_s, all.summary.first_contact_t_s);
  EXPECT_FALSE(one.summary.first_stop_t_s.has_value());  // GO in every cycle: nothing watched touches
  EXPECT_EQ(one.summary.outcome, Outcome::missed);
}

// r1 turns joint 2 (leaning towards r2) at a constant v rad/s from 0 for 2 s, and r2 too when
// `both`; everything else at rest; sampled every 4 ms.
Trajectory lean_forward(const kinematics::Cell& cell, double v = 1.0, bool both = false) {
  Trajectory t;
  t.robot_names = cell.robot_names();
  t.joints_per_robot = cell.joints_per_robot();
  for (int i = 0; i <= 500; ++i) {
    t.t_s.push_back(0.004 * i);
    std::vector<double> q(cell.num_joints(), 0.0);
    q[1] = v * 0.004 * i;
    if (both) q[7] = q[1];
    t.q_rad.push_back(q);
  }
  return t;
}

TEST_F(ReplayTest, BrakingModelMatchesTheAnalyticStop) {
  // Known answer: joint 2 at v = 1 rad/s, stopped at t_s, moves on for t_r = 0.5 s, then brakes at
  // d = 4 * its velocity limit: it rests at t_s + t_r + v / d, at q(t_s) + v t_r + v^2 / (2 d), and
  // halfway through braking it has covered 3/4 of the braking distance. Joints at rest stay put.
  const Trajectory t = lean_forward(cell);
  const double d = 4.0 * cell.velocity_limits()[1];
  BrakingGroundTruth braking(cell, pairs, t, BrakingModel{0.5, 4.0}, 8);
  const double stop = 0.1;
  const BrakingPath& path = braking.after_stop(stop);
  EXPECT_NEAR(path.rest_t_s, stop + 0.5 + 1.0 / d, 1e-12);
  std::vector<double> q;
  braking.braked_joints(stop, path.rest_t_s + 1.0, q);
  EXPECT_NEAR(q[1], stop + 0.5 + 1.0 / (2.0 * d), 1e-12);
  braking.braked_joints(stop, stop + 0.5 + 0.5 / d, q);
  EXPECT_NEAR(q[1], stop + 0.5 + 0.75 / (2.0 * d), 1e-12);
  EXPECT_EQ(q[0], 0.0);
  EXPECT_EQ(q[7], 0.0);
}

TEST_F(ReplayTest, BrakingModelFindsContactsThatTheResponseTimeRuleMisses) {
  // Both arms lean towards each other at 0.25 rad/s and touch at t_c (ground truth). A stop
  // exactly t_r before t_c is "in time" by the response-time rule, but the arms still brake into
  // contact: late under the braking model. A stop t_r + the braking time + 0.1 s before t_c comes
  // to rest clear: in time under both.
  const Trajectory t = lean_forward(cell, 0.25, true);
  const auto tc = first_contact_time(cell, pairs, t, 8);
  ASSERT_TRUE(tc.has_value());
  const double brake_s = 0.25 / (4.0 * cell.velocity_limits()[1]);
  ASSERT_GT(*tc, 0.5 + brake_s + 0.1);
  BrakingGroundTruth braking(cell, pairs, t, BrakingModel{0.5, 4.0}, 8);
  const BrakingPath& tight = braking.after_stop(*tc - 0.5);
  ASSERT_TRUE(tight.contact_t_s.has_value());
  EXPECT_NEAR(*tight.contact_t_s, *tc, 1e-6);  // the same contact, reached while braking
  EXPECT_EQ(classify(RunTimes{0.0, *tc - 0.5, tc, std::nullopt}, 0.5), Outcome::in_time);
  EXPECT_EQ(classify_braking(RunTimes{0.0, *tc - 0.5, tc, std::nullopt}, 0.5, true), Outcome::late);
  const double early = *tc - 0.5 - brake_s - 0.1;
  EXPECT_FALSE(braking.after_stop(early).contact_t_s.has_value());
  // Through replay: the fields are filled when the model is asked for.
  ReplayOptions o;
  o.backend = "exact";
  o.braking_deceleration_per_s = 4.0;
  const ReplayResult r = replay(cell, pairs, t, o, registry);
  ASSERT_TRUE(r.summary.first_stop_t_s.has_value());
  EXPECT_FALSE(std::isnan(r.summary.braking_rest_t_s));
  EXPECT_EQ(r.summary.braking_outcome,
            classify_braking(RunTimes{0.0, r.summary.first_stop_t_s, r.summary.first_contact_t_s,
                                     std::nullopt},
                             0.5, !std::isnan(r.summary.braking_contact_t_s)));
}

TEST_F(ReplayTest, TheBrakingPathsContactIsThePointByPointWalksAnswer) {
  // after_stop screens the braking path's grid points (the trajectory period / substeps apart,
  // from the stop to rest) in configuration batches of 8; its contact time is exactly that of the
  // plain walk that asks reference at every grid point of braked_joints, for stops early enough
  // to brake clear, late enough to brake into contact, at two decelerations, on trajectories that
  // collide and not, and on one with a NaN joint in the samples the braking path starts from.
  const int substeps = 2;
  int contacts = 0, clear = 0;
  // Each trajectory with the contact time the stops are placed before.
  std::vector<std::tuple<std::string, Trajectory, std::optional<double>>> trajectories;
  for (const char* name :
       {"collide_s5.csv", "collide_fast_s5.csv", "safe_s6.csv", "collide_s18.csv"}) {
    Trajectory t = load(name);
    const auto tc = first_contact_time(cell, pairs, t, substeps);
    trajectories.emplace_back(name, std::move(t), tc);
  }
  {
    Trajectory t = load("collide_s5.csv");
    const auto tc = first_contact_time(cell, pairs, t, substeps);
    ASSERT_TRUE(tc.has_value());
    // The sample 0.25 s before the contact: inside the path of a stop 0.6 s before it. (Its own
    // ground truth now ends before that sample; the stops keep the clean trajectory's contact.)
    const auto it = std::lower_bound(t.t_s.begin(), t.t_s.end(), *tc - 0.25);
    t.q_rad[static_cast<std::size_t>(it - t.t_s.begin())][3] = std::nan("");
    trajectories.emplace_back("collide_s5.csv with a NaN joint", std::move(t), tc);
  }
  for (const auto& [name, t, tc] : trajectories) {
    for (const double deceleration : {4.0, 1.5}) {
      BrakingGroundTruth braking(cell, pairs, t, BrakingModel{0.5, deceleration}, substeps);
      const double period = (t.t_s.back() - t.t_s.front()) / static_cast<double>(t.t_s.size() - 1);
      const double end = tc ? *tc : t.t_s.back();
      for (const double before : {0.05, 0.3, 0.6, 1.0, 2.5}) {
        const double stop = std::max(t.t_s.front(), end - before);
        const BrakingPath& path = braking.after_stop(stop);
        auto joints_at = [&](double time, std::vector<double>& q) {
          braking.braked_joints(stop, time, q);
        };
        std::vector<double> grid{stop};  // the stop itself is checked first
        const double step = period / substeps;
        const auto n = static_cast<long>(std::ceil((path.rest_t_s - stop) / step));
        for (long k = 1; k <= n; ++k) {
          grid.push_back(k == n ? path.rest_t_s
                                : stop + (path.rest_t_s - stop) * static_cast<double>(k) /
                                             static_cast<double>(n));
        }
        const auto plain = walk_point_by_point(cell, pairs, joints_at, stop, grid);
        ASSERT_EQ(path.contact_t_s.has_value(), plain.has_value())
            << name << " stop " << stop << " deceleration " << deceleration;
        if (plain) {
          EXPECT_EQ(*path.contact_t_s, *plain)
              << name << " stop " << stop << " deceleration " << deceleration;
          ++contacts;
        } else {
          ++clear;
        }
      }
    }
  }
  // Both kinds of path were compared, or the test proves less than it says.
  EXPECT_GT(contacts, 0);
  EXPECT_GT(clear, 0);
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

TEST_F(ReplayTest, AContactAfterASampleOutsideTheJointDomainIsUnjudgedNeverNoContact) {
  // A sample with a NaN joint (pose unknown) or one beyond a limit (a pose the robot cannot take)
  // ends the ground truth at the sample before it. Before this rule, the NaN samples were passed
  // over and collide_s5's contact at 4.71 s, 0.3 s after them, was lost: outcome no_contact.
  const Trajectory clean = load("collide_s5.csv");
  const auto tc = first_contact_time(cell, pairs, clean, 8);
  ASSERT_TRUE(tc.has_value());
  EXPECT_FALSE(first_unjudged_sample(cell, clean).has_value());
  const std::size_t k = static_cast<std::size_t>(
      std::lower_bound(clean.t_s.begin(), clean.t_s.end(), *tc - 0.3) - clean.t_s.begin());
  ReplayOptions braked;
  braked.braking_deceleration_per_s = 4.0;
  const ReplaySummary clean_run = replay(cell, pairs, clean, braked, registry).summary;
  ASSERT_TRUE(clean_run.first_stop_t_s.has_value());
  // The first stop + t_r lies before the bad sample: the braking path is known, and only one that
  // touches decides (late); one that does not leaves the run unjudged.
  ASSERT_LT(*clean_run.first_stop_t_s + 0.5, clean.t_s[k - 1]);
  const Outcome braking_expected =
      std::isnan(clean_run.braking_contact_t_s) ? Outcome::unjudged : Outcome::late;
  for (const double bad : {std::nan(""), cell.upper_limits()[1] + 0.01}) {
    Trajectory t = clean;
    t.q_rad[k][1] = bad;  // r1.q2
    const auto unjudged = first_unjudged_sample(cell, t);
    ASSERT_TRUE(unjudged.has_value());
    EXPECT_EQ(unjudged->index, k);
    EXPECT_EQ(unjudged->detail.rfind("r1.q2=", 0), 0u) << unjudged->detail;
    EXPECT_FALSE(first_contact_time(cell, pairs, t, 8).has_value());  // none before the sample
    ReplayOptions o;
    o.braking_deceleration_per_s = 4.0;
    const ReplayResult r = replay(cell, pairs, t, o, registry);
    const ReplaySummary& s = r.summary;
    EXPECT_EQ(s.outcome, Outcome::unjudged) << bad;
    EXPECT_EQ(s.braking_outcome, braking_expected) << bad;
    EXPECT_EQ(s.braking_rest_t_s, clean_run.braking_rest_t_s);  // the same known path
    ASSERT_TRUE(s.judged_until_t_s.has_value());
    EXPECT_EQ(*s.judged_until_t_s, t.t_s[k - 1]);
    EXPECT_EQ(s.unjudged_sample.rfind(unjudged->detail + " at t=", 0), 0u) << s.unjudged_sample;
    EXPECT_EQ(s.stopped_in_time, std::nullopt);
    EXPECT_EQ(s.warned_in_time, std::nullopt);
    EXPECT_FALSE(s.first_contact_t_s.has_value());
    // The watchdog itself is unchanged: the bad sample is STOP invalid_input.
    EXPECT_TRUE(r.cycles[k - 1].verdict.stop);
    EXPECT_EQ(r.cycles[k - 1].verdict.reason, StopReason::invalid_input);
  }
  {
    // After the contact, the same sample changes nothing: the contact before it is definite.
    Trajectory t = clean;
    const auto after = static_cast<std::size_t>(
        std::lower_bound(t.t_s.begin(), t.t_s.end(), *tc + 0.2) - t.t_s.begin());
    t.q_rad[after][1] = std::nan("");
    const ReplaySummary with = replay(cell, pairs, t, ReplayOptions{}, registry).summary;
    const ReplaySummary without = replay(cell, pairs, clean, ReplayOptions{}, registry).summary;
    EXPECT_EQ(with.first_contact_t_s, without.first_contact_t_s);
    EXPECT_EQ(with.outcome, without.outcome);
    EXPECT_NE(with.outcome, Outcome::unjudged);
    EXPECT_EQ(with.stopped_in_time, without.stopped_in_time);
    EXPECT_EQ(with.false_stop, without.false_stop);
  }
  {
    // A contact at the last judged sample is found: the first sample after the contact (in
    // contact) is the last judged one, the bad sample right after it, one substep, so the walk's
    // last grid point is that sample (interpolating towards the NaN with weight 0 had made it NaN,
    // and the contact was lost).
    const auto at = static_cast<std::size_t>(
        std::upper_bound(clean.t_s.begin(), clean.t_s.end(), *tc) - clean.t_s.begin());
    ASSERT_LT(min_distance(clean, clean.t_s[at]), 0.0);
    Trajectory t = clean;
    t.q_rad[at + 1][0] = std::nan("");
    const auto found = first_contact_time(cell, pairs, t, 1);
    ASSERT_TRUE(found.has_value());
    EXPECT_EQ(*found, *first_contact_time(cell, pairs, clean, 1));
  }
  {
    // A trajectory that never touches, with one NaN sample: unjudged, not no_contact.
    Trajectory t = load("safe_s6.csv");
    t.q_rad[t.q_rad.size() / 2][0] = std::nan("");
    EXPECT_EQ(replay(cell, pairs, t, ReplayOptions{}, registry).summary.outcome, Outcome::unjudged);
  }
  // Every shipped trajectory is judged throughout.
  for (const char* name : {"collide_s5.csv", "collide_fast_s5.csv", "collide_s18.csv",
                           "safe_s6.csv", "safe_s14.csv"}) {
    EXPECT_FALSE(first_unjudged_sample(cell, load(name)).has_value()) << name;
  }
}

// Two one-link robots 2 m apart, each turning about a continuous joint (with `limit`, a URDF
// <limit> element or nothing: then no velocity limit).
kinematics::Cell spinners(const testing::TempDir& dir, const std::string& limit) {
  const std::string urdf = dir.file("spin.urdf", R"(<robot name="spin">
  <link name="base"/><link name="arm"/><link name="tip"/>
  <joint name="spin" type="continuous"><parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>)" + limit + R"(</joint>
  <joint name="flange" type="fixed"><parent link="arm"/><child link="tip"/><origin xyz="0.4 0 0"/></joint>
</robot>)");
  const std::string spec = dir.file("spin.capsules.ini", "[links]\nlink1_radius_m = 0.05\n");
  const kinematics::RobotModel model = kinematics::RobotModel::load(urdf, spec);
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.translate(Eigen::Vector3d(2.0, 0.0, 0.0));
  std::vector<kinematics::CellRobot> robots;
  robots.push_back({"a", model, Eigen::Isometry3d::Identity()});
  robots.push_back({"b", model, X_WB});
  return kinematics::Cell("spinners", std::move(robots));
}

TEST(CellWatchdogInput, AContinuousJointsValueBeyondTheLimitJointAngleIsInvalid) {
  // A continuous joint has the limits -inf and +inf, so its values are held to the limit
  // joint_angle ([-20, 20] rad): every sample with +-inf, NaN, 25 or 1e300 on it is STOP
  // invalid_input naming the joint, whatever the previous verdict (1e300 was a valid sample, GO in
  // replay and the service); a large angle within the limit is valid (its verdict is eq. (3)'s).
  const testing::TempDir dir;
  const kinematics::Cell cell = spinners(dir, "");
  const Registry registry = make_registry();
  CellWatchdog watchdog(cell, {PairIndex{0, 1}}, CellWatchdogOptions{}, registry);
  const double inf = std::numeric_limits<double>::infinity();
  double t = 0.0;
  watchdog.step(t, std::vector<double>{0.0, 0.0});  // primes
  const auto step = [&](double qa) { return watchdog.step(t += 0.004, std::vector<double>{qa, 0.0}); };
  EXPECT_FALSE(step(0.0).verdict.stop);  // 2 m apart, still: GO
  for (const double bad : {inf, -inf, std::nan(""), 25.0, -1e300}) {
    const CellVerdict& v = step(bad);
    EXPECT_TRUE(v.verdict.stop) << bad;
    EXPECT_EQ(v.verdict.reason, StopReason::invalid_input) << bad;
    EXPECT_EQ(v.detail.rfind("a.q1=", 0), 0u) << v.detail;
  }
  EXPECT_EQ(step(0.0).verdict.reason, StopReason::no_history);  // good again, no history yet
  const CellVerdict& big = step(19.0);  // valid; the jump makes eq. (3) stop, not the input rule
  EXPECT_NE(big.verdict.reason, StopReason::invalid_input);
  EXPECT_TRUE(big.detail.empty()) << big.detail;
  EXPECT_EQ(step(25.0).detail, "a.q1=25 outside [-20, 20]");
}

TEST(CellWatchdogInput, AContinuousJointsWrapIsNoMotionForTheJointSpeedRule) {
  // Proves the joint speed rule measures a continuous joint's motion modulo 2 pi: with a 1 rad/s
  // limit, 3.1405 -> -3.1405 rad in 4 ms is a turn of 2.2 mrad through pi, within the limit, not
  // 6.28 rad (which latched the service and stopped replay for 2 pi seconds); 0 -> 1 rad in 4 ms
  // is too fast.
  const testing::TempDir dir;
  const kinematics::Cell cell = spinners(dir, R"(<limit velocity="1" effort="1"/>)");
  ASSERT_EQ(cell.velocity_limits()[0], 1.0);
  const Registry registry = make_registry();
  CellWatchdog watchdog(cell, {PairIndex{0, 1}}, CellWatchdogOptions{}, registry);
  watchdog.step(0.0, std::vector<double>{3.1405, 0.0});  // primes
  const CellVerdict& wrap = watchdog.step(0.004, std::vector<double>{-3.1405, 0.0});
  EXPECT_NE(wrap.verdict.reason, StopReason::invalid_input) << wrap.detail;
  const CellVerdict& jump = watchdog.step(0.008, std::vector<double>{-2.1405, 0.0});
  EXPECT_EQ(jump.verdict.reason, StopReason::invalid_input);
  EXPECT_EQ(jump.detail, "a.q1 moved 1 rad in 0.004 s (250 rad/s; its velocity limit is 1 rad/s)");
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
  EXPECT_EQ(r.summary.stopped_in_time, std::optional<bool>(true));
  o.watchdog.skip_policy = SkipPolicy::stop;
  const ReplayResult s = replay(cell, pairs, t, o, registry);
  EXPECT_EQ(s.summary.first_stop_reason, "skipped_pair");
  EXPECT_DOUBLE_EQ(*s.summary.first_stop_t_s, t.t_s[1]);
}

TEST_F(ReplayTest, SpeedBoundsOfTheCellChain) {
  // Link 1 of r1 turns about its own axis only: bound = qdot1 * (0 lever along the segment + r).
  std::vector<Capsule> caps = cell.make_capsule_buffer();
  kinematics::CellState state = cell.make_state();
  cell.capsules_W(std::vector<double>(12, 0.0), state, caps);
  std::vector<double> qdot(12, 0.0), out(cell.num_components());
  qdot[0] = 2.0;
  cell_speed_bounds(cell, caps, qdot, out);
  EXPECT_NEAR(out[0], 2.0 * (0.29 + 0.117), 1e-12);  // sum of lengths from joint 1 + radius
  EXPECT_NEAR(out[6], 0.0, 0.0);                    // r2 does not move
  EXPECT_GT(out[5], out[1]);                         // farther out along the chain, faster
}

TEST_F(ReplayTest, AFullCycleOfTheCellAllocatesNothing) {
  // The production cycle itself (CellWatchdog::step: joint checks, FK of both robots, the bound
  // criterion's speed bounds, the eq. (3) step with the paper solver and its exact fallback, or
  // exact's lean batch over the refilled capsule buffer) makes no allocation once constructed.
  const Trajectory t = load("collide_s5.csv");
  for (const std::string backend : {"paper", "exact", "reference"}) {
    for (const Criterion c : {Criterion::paper, Criterion::bound}) {
      CellWatchdogOptions o;
      o.backend = backend;
      o.watchdog.criterion = c;
      CellWatchdog w(cell, pairs, o, registry);
      w.step(t.t_s[0], t.q_rad[0]);
      std::size_t stops = 0;
      const long before = testing::allocations();
      for (std::size_t i = 1; i < 200; ++i) stops += w.step(t.t_s[i], t.q_rad[i]).verdict.stop;
      EXPECT_EQ(testing::allocations() - before, 0) << backend << " " << to_string(c);
      EXPECT_LT(stops, 199u) << "the cycles ran the criterion, not only the invalid-input path";
    }
  }
}

TEST_F(ReplayTest, ABadSampleStopsAndTheNextGoodOneHasNoMeasuredSpeed) {
  // The one bad-sample rule: NaN -> STOP invalid_input naming the joint; the paper criterion then
  // has no history (STOP no_history); the bound criterion falls back to the velocity limits, which
  // at t_r = 0.5 s stop this cell whatever the distance.
  const Trajectory t = load("safe_s6.csv");
  std::vector<double> bad = t.q_rad[2];
  bad[3] = std::nan("");
  for (const Criterion c : {Criterion::paper, Criterion::bound}) {
    CellWatchdogOptions o;
    o.watchdog.criterion = c;
    CellWatchdog w(cell, pairs, o, registry);
    EXPECT_TRUE(w.step(t.t_s[0], t.q_rad[0]).primed);
    EXPECT_FALSE(w.step(t.t_s[1], t.q_rad[1]).verdict.stop) << to_string(c);
    const CellVerdict& v = w.step(t.t_s[2], bad);
    EXPECT_EQ(v.verdict.reason, StopReason::invalid_input);
    EXPECT_EQ(v.detail, "r1.q4=nan");
    const CellVerdict& next = w.step(t.t_s[3], t.q_rad[3]);
    EXPECT_TRUE(next.verdict.stop);
    EXPECT_EQ(next.verdict.reason, c == Criterion::paper ? StopReason::no_history
                                                         : StopReason::predicted_contact);
    // A time that does not increase is a bad sample too.
    EXPECT_EQ(w.step(t.t_s[3], t.q_rad[3]).verdict.reason, StopReason::invalid_input);
  }
}

TEST_F(ReplayTest, AJointThatMovesFasterThanItsVelocityLimitAllowsIsABadSample) {
  // Proves the joint speed rule (kJointSpeedSlack): a sample whose joint moved more than its
  // velocity limit allows since the last good sample is STOP invalid_input naming the joint and
  // its speed, under both criteria and both bound speed modes; a move at the limit is good; a bad
  // sample between does not hide a jump (it is measured from the last good one); and the same
  // position is good again once the time since that sample allows it. A robot that jumped 2.4 rad
  // in 4 ms through the other was GO in every cycle under the bound criterion with the limits.
  const Trajectory t = load("safe_s6.csv");
  const double v = cell.velocity_limits()[0];  // r1.q1
  const double dt = 0.004;
  const auto moved = [&](double by) {
    std::vector<double> q = t.q_rad[0];
    q[0] += by;
    return q;
  };
  std::vector<double> bad = t.q_rad[0];
  bad[3] = std::nan("");
  for (const Criterion c : {Criterion::paper, Criterion::bound}) {
    for (const bool from_limits : {false, true}) {
      SCOPED_TRACE(std::string(to_string(c)) + (from_limits ? " limits" : " measured"));
      CellWatchdogOptions o;
      o.watchdog.criterion = c;
      o.bound_from_limits = from_limits;
      CellWatchdog w(cell, pairs, o, registry);
      w.step(0.0, t.q_rad[0]);
      // At the limit, with values written to 1e-4 rad (off by a quantum): good.
      const CellVerdict& at_limit = w.step(dt, moved(v * dt + 1e-4));
      EXPECT_NE(at_limit.verdict.reason, StopReason::invalid_input) << at_limit.detail;
      const CellVerdict& fast = w.step(2 * dt, moved(v * dt + 1.5 * v * dt));
      EXPECT_EQ(fast.verdict.reason, StopReason::invalid_input);
      EXPECT_EQ(fast.detail.rfind("r1.q1 moved ", 0), 0u) << fast.detail;
      EXPECT_NE(fast.detail.find(" rad/s; its velocity limit is "), std::string::npos)
          << fast.detail;
      EXPECT_EQ(fast.detail.find(','), std::string::npos) << "a CSV cell: " << fast.detail;
      EXPECT_EQ(w.step(3 * dt, bad).verdict.reason, StopReason::invalid_input);
      // 4 v dt in the 3 dt since the last good sample (t = dt): too fast, a NaN between or not.
      EXPECT_EQ(w.step(4 * dt, moved(v * dt + 1e-4 + 4.0 * v * dt)).verdict.reason,
                StopReason::invalid_input);
      // The same position 4 dt after it: within the limit, good again.
      const CellVerdict& later = w.step(5 * dt, moved(v * dt + 1e-4 + 4.0 * v * dt));
      EXPECT_NE(later.verdict.reason, StopReason::invalid_input) << later.detail;
    }
  }
}

TEST_F(ReplayTest, ASampleMoreThanTheResponseTimeAfterThePreviousOneHasNoHistory) {
  // Proves a gap longer than t_r is stale history: the sample at collide_s5's first predicted
  // contact says STOP predicted_contact 4 ms after its predecessor, but 100 s after it the paper
  // velocity over dt averaged the approach away and said GO; now STOP no_history naming the gap,
  // and the next sample is judged again. The bound criterion takes the joint velocity limits
  // instead of the speed measured across the gap (the cycle bound_from_limits gives).
  const Trajectory t = load("collide_s5.csv");
  std::size_t k = 1;
  {
    CellWatchdog w(cell, pairs, CellWatchdogOptions{}, registry);
    w.step(t.t_s[0], t.q_rad[0]);
    while (k < t.t_s.size() &&
           w.step(t.t_s[k], t.q_rad[k]).verdict.reason != StopReason::predicted_contact) {
      ++k;
    }
    ASSERT_LT(k, t.t_s.size());
  }
  for (const double gap : {t.t_s[k] - t.t_s[k - 1], 100.0}) {
    CellWatchdog w(cell, pairs, CellWatchdogOptions{}, registry);
    w.step(t.t_s[k] - gap, t.q_rad[k - 1]);
    const CellVerdict& v = w.step(t.t_s[k], t.q_rad[k]);
    EXPECT_TRUE(v.verdict.stop) << gap;
    if (gap < 1.0) {
      EXPECT_EQ(v.verdict.reason, StopReason::predicted_contact);
      EXPECT_EQ(v.detail, "");
    } else {
      EXPECT_EQ(v.verdict.reason, StopReason::no_history);
      EXPECT_FALSE(v.primed) << "a cycle, whose stop counts";
      EXPECT_NE(v.detail.find(" s after the previous sample, more than the response time 0.5 s"),
                std::string::npos)
          << v.detail;
      EXPECT_NE(w.step(t.t_s[k + 1], t.q_rad[k + 1]).verdict.reason, StopReason::no_history);
    }
  }
  CellWatchdogOptions measured, limits;
  measured.watchdog.criterion = limits.watchdog.criterion = Criterion::bound;
  limits.bound_from_limits = true;
  CellWatchdog wm(cell, pairs, measured, registry), wl(cell, pairs, limits, registry);
  wm.step(t.t_s[1] - 100.0, t.q_rad[0]);
  wl.step(t.t_s[1] - 100.0, t.q_rad[0]);
  EXPECT_EQ(wm.step(t.t_s[1], t.q_rad[1]).verdict.margin_m,
            wl.step(t.t_s[1], t.q_rad[1]).verdict.margin_m);
}

}  // namespace
}  // namespace capwatch

namespace capwatch {
namespace {

std::string construction_error(const kinematics::Cell& cell, std::vector<PairIndex> pairs,
                               const Registry& registry) {
  try {
    CellWatchdog w(cell, std::move(pairs), CellWatchdogOptions{}, registry);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST_F(ReplayTest, AWatchdogThatWatchesNothingCannotBeBuilt) {
  // Proves the invariant lives in CellWatchdog itself (so replay, evaluate, the sweeps, the service
  // and the bench all get it): no pair, or only pairs of one robot in a two-robot cell, throws
  // "no pairs to watch"; one cross-robot pair is enough.
  EXPECT_EQ(construction_error(cell, {}, registry),
            "no pairs to watch: the watchdog was given no pair");
  std::vector<PairIndex> own;
  for (const PairIndex& p : kinematics::load_candidates(cell, "")) {
    if (kinematics::inter_robot_pairs(cell, std::vector<PairIndex>{p}).empty()) own.push_back(p);
  }
  ASSERT_FALSE(own.empty());
  EXPECT_EQ(construction_error(cell, own, registry).rfind("no pairs to watch: none of the", 0), 0u);
  EXPECT_EQ(unwatchable_pairs(cell, own), construction_error(cell, own, registry));
  own.push_back(pairs.front());
  EXPECT_EQ(construction_error(cell, own, registry), "");
  EXPECT_EQ(unwatchable_pairs(cell, own), "");
}

TEST_F(ReplayTest, ATrajectoryFileOfOneSampleIsBadInput) {
  // Proves the CSV reader refuses fewer than two samples with the file and line: one sample only
  // primes the watchdog, so a replay of it would judge nothing.
  std::ifstream in(kRoot + "/data/trajectories/safe_s6.csv");
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  for (const std::string& text : {header + "\n", header + "\n" + row + "\n"}) {
    std::istringstream csv(text);
    try {
      read_trajectory_csv(csv, "one.csv", cell.robot_names(), cell.joints_per_robot());
      ADD_FAILURE() << "accepted: " << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("one.csv:"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("at least 2 samples"), std::string::npos) << e.what();
    }
  }
  const std::string later = "0.004" + row.substr(1);  // the same joints 4 ms later
  std::istringstream two(header + "\n" + row + "\n" + later + "\n");
  EXPECT_EQ(read_trajectory_csv(two, "two.csv", cell.robot_names(), cell.joints_per_robot())
                .t_s.size(),
            2u);
}

}  // namespace
}  // namespace capwatch
