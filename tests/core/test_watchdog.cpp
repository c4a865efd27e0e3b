// The watchdog cycle: eq. (3)-(5) on hand-built two-capsule scenarios (approaching, receding,
// parallel motion, one still), each skip policy, invalid input, the bound criterion, and no heap
// allocation per cycle.
#include "capwatch/testing/capsules.hpp"
#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/paper.hpp"
#include "capwatch/core/capsule_buffer.hpp"
#include "capwatch/core/rng.hpp"
#include "capwatch/core/watchdog.hpp"

#include "capwatch/testing/allocation_counter.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <new>


namespace capwatch {
namespace {

constexpr double kDt = 0.004;

using testing::seg;

// a: along x through the origin; b: along z at y = y_b. Axis distance y_b, radii 0.05 each.
std::vector<Capsule> scene(double y_b, double y_a = 0.0) {
  return {seg({-0.5, y_a, 0}, {0.5, y_a, 0}, 0.05), seg({0, y_b, -0.5}, {0, y_b, 0.5}, 0.05)};
}

Watchdog make(Criterion c = Criterion::paper, SkipPolicy p = SkipPolicy::previous,
              std::unique_ptr<DistanceBackend> backend = std::make_unique<ExactBackend>(),
              bool with_fallback = true) {
  WatchdogConfig cfg;
  cfg.response_time_s = 0.5;
  cfg.safety_m = 0.0;
  cfg.criterion = c;
  cfg.skip_policy = p;
  return Watchdog(cfg, std::move(backend),
                  with_fallback ? std::make_unique<ExactBackend>() : nullptr, {{0, 1}}, 2);
}

// b approaches at 0.5 m/s: eq. (3) requires 2 * 0.5 s * 0.5 m/s = 0.5 m of clearance.
TEST(Watchdog, ApproachingFiresOnlyInsideTheRequiredClearance) {
  Watchdog w = make();
  w.prime(scene(1.0 + 0.002));
  WatchdogVerdict v = w.step(scene(1.0), kDt);
  EXPECT_FALSE(v.stop);
  EXPECT_NEAR(v.distance_m, 0.9, 1e-12);
  EXPECT_NEAR(v.margin_m, 0.9 - 0.5, 1e-9);

  w.prime(scene(0.5 + 0.002));
  v = w.step(scene(0.5), kDt);
  EXPECT_TRUE(v.stop);
  EXPECT_EQ(v.reason, StopReason::predicted_contact);
  EXPECT_EQ(v.deciding_pair, 0);
  EXPECT_NEAR(v.margin_m, 0.4 - 0.5, 1e-9);
  EXPECT_NEAR(v.velocity_b_mps.y(), -0.5, 1e-9);  // eq. (4) at the critical point of b
  EXPECT_NEAR(v.velocity_a_mps.norm(), 0.0, 1e-12);
}

// last_margins holds each pair's eq. (3) margin of the step: the deciding pair's is the verdict's
// margin, a pair far away has its own, and a cycle without a verdict of eq. (3) (no history)
// leaves every margin NaN instead of the previous cycle's.
TEST(Watchdog, LastMarginsAreEachPairsMarginOfTheStep) {
  WatchdogConfig cfg;
  cfg.response_time_s = 0.5;
  // Pair 0: b approaches a at 0.5 m/s (0.4 m apart, 0.5 m required); pair 1: a and a far capsule.
  Watchdog w(cfg, std::make_unique<ExactBackend>(), nullptr, {{0, 1}, {0, 2}}, 3);
  auto three = [](double y_b) {
    std::vector<Capsule> c = scene(y_b);
    c.push_back(seg({0, 5, -0.5}, {0, 5, 0.5}, 0.05));
    return c;
  };
  w.prime(three(0.5 + 0.002));
  const WatchdogVerdict v = w.step(three(0.5), kDt);
  ASSERT_EQ(w.last_margins().size(), 2u);
  EXPECT_EQ(v.deciding_pair, 0);
  EXPECT_EQ(w.last_margins()[0], v.margin_m);
  EXPECT_NEAR(w.last_margins()[0], 0.4 - 0.5, 1e-9);
  EXPECT_NEAR(w.last_margins()[1], 4.9, 1e-9);  // a still far capsule: margin = distance
  w.reset();
  EXPECT_EQ(w.step(three(0.5), kDt).reason, StopReason::no_history);
  EXPECT_TRUE(std::isnan(w.last_margins()[0]));
  EXPECT_TRUE(std::isnan(w.last_margins()[1]));
}

// Every pair's margin is eq. (3) of its own two capsules, bit for bit: d - (S + 2 t_r |dv| / dT),
// where dv is the difference of the two capsules' critical-point displacements (critical_point()
// before and after) and |dv| = sqrt((dvx dvx + dvy dvy) + dvz dvz). Eleven capsules and all 55 of
// their pairs, shuffled and each either way round, fill whole blocks of pairs and a partial one:
// a pair whose velocity term came from another pair's capsules, or lost a component, fails.
TEST(Watchdog, EveryPairsMarginIsEqThreeOfItsOwnCapsulesBitForBit) {
  Rng rng(20261224);
  constexpr std::uint32_t kCapsules = 11;
  std::vector<Capsule> before, after;
  for (std::uint32_t k = 0; k < kCapsules; ++k) {
    const Eigen::Vector3d p0 = rng.in_cube(2.0), dir = rng.in_cube(0.5);
    const double r = rng.uniform(0.01, 0.1);
    before.push_back(seg(p0, p0 + dir, r));
    after.push_back(seg(p0 + rng.in_cube(0.004), p0 + dir + rng.in_cube(0.004), r));
  }
  std::vector<PairIndex> pairs;
  for (std::uint32_t a = 0; a < kCapsules; ++a) {
    for (std::uint32_t b = a + 1; b < kCapsules; ++b) {
      pairs.push_back(rng.uniform() < 0.5 ? PairIndex{a, b} : PairIndex{b, a});
    }
  }
  for (std::size_t i = pairs.size() - 1; i > 0; --i) {  // Fisher-Yates on the seeded stream
    const auto j = static_cast<std::size_t>(rng.uniform() * static_cast<double>(i + 1));
    std::swap(pairs[i], pairs[j]);
  }
  WatchdogConfig cfg;
  cfg.response_time_s = 0.3;
  cfg.safety_m = 0.02;
  Watchdog w(cfg, std::make_unique<ExactBackend>(), nullptr, pairs, kCapsules);
  w.prime(before);
  w.step(after, kDt);
  // The distances of the watchdog's lean batch: the same backend's batch over the same capsules.
  std::vector<double> d(pairs.size());
  ExactBackend().signed_distance_batch(CapsuleBuffer(after), pairs, d);
  ASSERT_EQ(w.last_margins().size(), pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const std::uint32_t a = pairs[i].a, b = pairs[i].b;
    const Eigen::Vector3d dv = (critical_point(after[a]) - critical_point(before[a])) -
                               (critical_point(after[b]) - critical_point(before[b]));
    const double dv_sq = (dv.x() * dv.x() + dv.y() * dv.y()) + dv.z() * dv.z();
    const double required = cfg.safety_m + 2.0 * cfg.response_time_s * std::sqrt(dv_sq) / kDt;
    EXPECT_EQ(w.last_margins()[i], d[i] - required) << "pair " << i << ": " << a << ", " << b;
  }
}

// Eq. (3) uses |v_n - v_m| only: a receding pair needs the same clearance as an approaching one
// (the paper's criterion is direction-blind, which errs on the false-stop side).
TEST(Watchdog, RecedingNeedsTheSameClearanceAsApproaching) {
  Watchdog w = make();
  w.prime(scene(0.5 - 0.002));
  EXPECT_TRUE(w.step(scene(0.5), kDt).stop);
  w.prime(scene(1.0 - 0.002));
  EXPECT_FALSE(w.step(scene(1.0), kDt).stop);
}

TEST(Watchdog, ParallelMotionDoesNotFireEvenWhenClose) {
  // Both capsules translate together: v_n - v_m = 0, the margin is the distance itself.
  Watchdog w = make();
  w.prime(scene(0.2 + 0.01, 0.01));
  const WatchdogVerdict v = w.step(scene(0.2, 0.0), kDt);
  EXPECT_FALSE(v.stop);
  EXPECT_NEAR(v.margin_m, 0.1, 1e-9);
}

TEST(Watchdog, OneStillRobotAndContact) {
  Watchdog w = make();
  w.prime(scene(0.3));
  EXPECT_FALSE(w.step(scene(0.3), kDt).stop);  // nothing moves, 0.2 m apart
  w.prime(scene(0.05));
  const WatchdogVerdict v = w.step(scene(0.05), kDt);  // still but overlapping by 0.05
  EXPECT_TRUE(v.stop);
  EXPECT_NEAR(v.distance_m, -0.05, 1e-12);
}

TEST(Watchdog, SafetyReserveIsSubtracted) {
  WatchdogConfig cfg;
  cfg.safety_m = 0.25;
  Watchdog w(cfg, std::make_unique<ExactBackend>(), nullptr, {{0, 1}}, 2);
  w.prime(scene(0.3));
  const WatchdogVerdict v = w.step(scene(0.3), kDt);
  EXPECT_TRUE(v.stop);
  EXPECT_NEAR(v.margin_m, 0.2 - 0.25, 1e-12);
}

// Paper backend on a pair that turns exactly parallel (b along x, above a): status parallel. The
// skew scene is 1e-3 rad from it (kappa ~1e3, solved), so going from one to the other is a small
// motion (the critical point of b moves 0.5 mm).
std::vector<Capsule> skew_scene() {
  return {seg({-0.5, 0, 0}, {0.5, 0, 0}, 0.05), seg({-0.5, 1.0, -0.0005}, {0.5, 1.0, 0.0005}, 0.05)};
}
std::vector<Capsule> parallel_scene() {
  return {seg({-0.5, 0, 0}, {0.5, 0, 0}, 0.05), seg({-0.5, 1.0, 0}, {0.5, 1.0, 0}, 0.05)};
}

TEST(Watchdog, PreviousPolicyReusesOneCycleThenFallsBack) {
  Watchdog w = make(Criterion::paper, SkipPolicy::previous, std::make_unique<PaperBackend>());
  w.prime(skew_scene());
  WatchdogVerdict v = w.step(skew_scene(), kDt);
  ASSERT_FALSE(v.stop);
  v = w.step(parallel_scene(), kDt);  // first skip: the paper reuses the last distance
  EXPECT_FALSE(v.stop);
  EXPECT_EQ(v.skipped, 1u);
  EXPECT_EQ(v.escalated, 0u);
  EXPECT_NEAR(v.distance_m, 0.9, 1e-12);
  v = w.step(parallel_scene(), kDt);  // second consecutive skip: escalated, recomputed with exact
  EXPECT_EQ(v.skipped, 1u);
  EXPECT_EQ(v.escalated, 1u);
  EXPECT_EQ(v.longest_streak, 2u);
  EXPECT_EQ(w.last_statuses()[0], Status::ok);
  EXPECT_NEAR(v.distance_m, 0.9, 1e-12);
  EXPECT_FALSE(v.stop);
}

TEST(Watchdog, PreviousPolicyWithoutFallbackStopsOnTheSecondSkip) {
  Watchdog w = make(Criterion::paper, SkipPolicy::previous, std::make_unique<PaperBackend>(), false);
  w.prime(skew_scene());
  ASSERT_FALSE(w.step(skew_scene(), kDt).stop);
  ASSERT_FALSE(w.step(parallel_scene(), kDt).stop);
  const WatchdogVerdict v = w.step(parallel_scene(), kDt);
  EXPECT_TRUE(v.stop);
  EXPECT_EQ(v.reason, StopReason::skipped_pair);
}

TEST(Watchdog, PreviousPolicyWithNothingToReuseFallsBackAtOnce) {
  Watchdog w = make(Criterion::paper, SkipPolicy::previous, std::make_unique<PaperBackend>());
  w.prime(parallel_scene());
  const WatchdogVerdict v = w.step(parallel_scene(), kDt);
  EXPECT_FALSE(v.stop);
  EXPECT_EQ(v.skipped, 1u);
  EXPECT_NEAR(v.distance_m, 0.9, 1e-12);
}

TEST(Watchdog, ALastDistanceIsNotReusedAcrossInvalidOrStaleSamples) {
  // Proves the skip policy `previous` reuses only the distance of the cycle just before: after an
  // invalid sample (or forget_history, which CellWatchdog calls for a stale one) a first skip has
  // nothing to reuse, so it stops without a fallback and is recomputed with one. The reused
  // distance was from before the gap, however long: under the bound criterion it was lowered by
  // one cycle's closing only, and answered GO at a margin seconds old.
  const std::vector<double> still{0.0, 0.0};
  for (const Criterion c : {Criterion::paper, Criterion::bound}) {
    for (const bool by_invalid_input : {true, false}) {
      SCOPED_TRACE(std::string(to_string(c)) + (by_invalid_input ? ", invalid" : ", forgotten"));
      Watchdog w = make(c, SkipPolicy::previous, std::make_unique<PaperBackend>(), false);
      w.prime(skew_scene());
      ASSERT_FALSE(w.step(skew_scene(), kDt, still).stop);  // 0.9 m, answered
      if (by_invalid_input) {
        auto bad = skew_scene();
        bad[0].radius_m = std::nan("");
        ASSERT_EQ(w.step(bad, kDt, still).reason, StopReason::invalid_input);
      } else {
        w.forget_history();
      }
      if (c == Criterion::paper) {  // the paper criterion's cycle after a gap has no history
        ASSERT_EQ(w.step(skew_scene(), kDt).reason, StopReason::no_history);
      }
      const WatchdogVerdict v = w.step(parallel_scene(), kDt, still);  // a first skip
      EXPECT_EQ(v.skipped, 1u);
      EXPECT_TRUE(v.stop) << "reused a distance from before the gap";
      EXPECT_EQ(v.reason, StopReason::skipped_pair);
    }
    // With a fallback the first skip after the gap is recomputed (0.9 m, by exact), not reused.
    Watchdog f = make(c, SkipPolicy::previous, std::make_unique<PaperBackend>(), true);
    f.prime(skew_scene());
    ASSERT_FALSE(f.step(skew_scene(), kDt, still).stop);
    f.forget_history();
    if (c == Criterion::paper) {
      ASSERT_TRUE(f.step(skew_scene(), kDt).stop);
    }
    const WatchdogVerdict v = f.step(parallel_scene(), kDt, still);
    EXPECT_FALSE(v.stop);
    EXPECT_EQ(f.last_statuses()[0], Status::ok);
    EXPECT_NEAR(v.distance_m, 0.9, 1e-12);
  }
}

TEST(Watchdog, FallbackAndStopPolicies) {
  Watchdog f = make(Criterion::paper, SkipPolicy::fallback, std::make_unique<PaperBackend>());
  f.prime(parallel_scene());
  WatchdogVerdict v = f.step(parallel_scene(), kDt);
  EXPECT_FALSE(v.stop);
  EXPECT_NEAR(v.distance_m, 0.9, 1e-12);
  v = f.step(parallel_scene(), kDt);
  EXPECT_EQ(v.escalated, 1u) << "a pair skipped twice in a row is counted, never silent";

  Watchdog s = make(Criterion::paper, SkipPolicy::stop, std::make_unique<PaperBackend>());
  s.prime(parallel_scene());
  v = s.step(parallel_scene(), kDt);
  EXPECT_TRUE(v.stop);
  EXPECT_EQ(v.reason, StopReason::skipped_pair);
  EXPECT_EQ(v.deciding_pair, 0);
  // A repeated skip under stop is still a stop, and no escalation: nothing is recomputed (the
  // count said 1 here, and replay reported escalated pair-cycles for the stop policy).
  v = s.step(parallel_scene(), kDt);
  EXPECT_TRUE(v.stop);
  EXPECT_EQ(v.skipped, 1u);
  EXPECT_EQ(v.longest_streak, 2u);
  EXPECT_EQ(v.escalated, 0u);
}

TEST(Watchdog, InvalidInputStopsAndBreaksTheHistory) {
  Watchdog w = make();
  w.prime(scene(1.0));
  auto bad = scene(1.0);
  bad[1].p0_W.x() = std::nan("");
  WatchdogVerdict v = w.step(bad, kDt);
  EXPECT_TRUE(v.stop);
  EXPECT_EQ(v.reason, StopReason::invalid_input);
  // The next valid sample cannot be differenced against the bad one.
  v = w.step(scene(1.0), kDt);
  EXPECT_TRUE(v.stop);
  EXPECT_EQ(v.reason, StopReason::no_history);
  EXPECT_FALSE(w.step(scene(1.0), kDt).stop);
  // A wrong count, a negative radius and a bad period are invalid too.
  EXPECT_EQ(w.step(std::vector<Capsule>(1), kDt).reason, StopReason::invalid_input);
  auto neg = scene(1.0);
  neg[0].radius_m = -0.1;
  EXPECT_EQ(w.step(neg, kDt).reason, StopReason::invalid_input);
  EXPECT_EQ(w.step(scene(1.0), 0.0).reason, StopReason::invalid_input);
  EXPECT_EQ(w.step(scene(1.0), std::nan("")).reason, StopReason::invalid_input);
}

TEST(Watchdog, CapsuleOutsideTheDomainStopsNeverGo) {
  // A capsule beyond the domain (far away, so that it would look clear) or with a radius above
  // the limit is invalid input under both criteria: STOP invalid_input, never GO.
  for (const Criterion c : {Criterion::paper, Criterion::bound}) {
    Watchdog w = make(c);
    const std::vector<double> speeds{0.1, 0.1};
    w.prime(scene(1.0));
    EXPECT_FALSE(w.step(scene(1.0), kDt, speeds).stop);
    auto far = scene(1.0);
    far[1].p0_W.y() = far[1].p1_W.y() = std::nextafter(kMaxCoordinate_m, 2 * kMaxCoordinate_m);
    WatchdogVerdict v = w.step(far, kDt, speeds);
    EXPECT_TRUE(v.stop);
    EXPECT_EQ(v.reason, StopReason::invalid_input);
    auto huge = scene(1.0);
    huge[0].radius_m = 2 * kMaxRadius_m;
    v = w.step(huge, kDt, speeds);
    EXPECT_TRUE(v.stop);
    EXPECT_EQ(v.reason, StopReason::invalid_input);
  }
}

TEST(Watchdog, FirstCycleWithoutHistoryStopsUnderThePaperCriterion) {
  Watchdog w = make();
  const WatchdogVerdict v = w.step(scene(1.0), kDt);
  EXPECT_TRUE(v.stop);
  EXPECT_EQ(v.reason, StopReason::no_history);
}

TEST(ChainSpeedBounds, KnownAnswer) {
  // k = 0: 1 rad/s * (0.29 + 0.1); k = 1: 2 * (0.27 + 0.1) + 1 * (0.29 + 0.27 + 0.1).
  const std::vector<double> len{0.29, 0.27}, rad{0.1, 0.1}, qd{1.0, 2.0};
  std::vector<double> out(2);
  chain_speed_bounds(len, rad, qd, out);
  EXPECT_NEAR(out[0], 0.39, 1e-15);
  EXPECT_NEAR(out[1], 1.40, 1e-15);
}

TEST(Watchdog, BoundCriterionFiresWhereThePaperSeesNoMotion) {
  // Both robots still: the paper's velocity term is 0, but a robot that may move at 1 m/s can close
  // 2 * 1 m/s * (0.5 + 0.004) s = 1.008 m before it has stopped.
  Watchdog bound = make(Criterion::bound);
  const std::vector<double> bounds{1.0, 1.0};
  const WatchdogVerdict v = bound.step(scene(1.0), kDt, bounds);  // no history needed
  EXPECT_TRUE(v.stop);
  EXPECT_NEAR(v.margin_m, 0.9 - 1.008, 1e-12);
  // Slower robots (0.3 m/s each) close 0.3024 m: clear.
  const std::vector<double> slow{0.3, 0.3};
  EXPECT_FALSE(bound.step(scene(1.0), kDt, slow).stop);
  // Missing, negative or NaN bounds are invalid input, never a go.
  EXPECT_EQ(bound.step(scene(1.0), kDt).reason, StopReason::invalid_input);
  const std::vector<double> bad{0.3, -1.0}, nan{0.3, std::nan("")};
  EXPECT_EQ(bound.step(scene(1.0), kDt, bad).reason, StopReason::invalid_input);
  EXPECT_EQ(bound.step(scene(1.0), kDt, nan).reason, StopReason::invalid_input);
  Watchdog paper = make();
  paper.prime(scene(1.0));
  EXPECT_FALSE(paper.step(scene(1.0), kDt).stop);
}

TEST(Watchdog, ZeroLengthLinkHasItsCentreAsCriticalPoint) {
  const Capsule sphere = seg({1, 2, 3}, {1, 2, 3}, 0.2);
  EXPECT_EQ(critical_point(sphere), Eigen::Vector3d(1, 2, 3));
  const Capsule rod = seg({0, 0, 0}, {2, 0, 0}, 0.5);
  EXPECT_EQ(critical_point(rod), Eigen::Vector3d(2.5, 0, 0));  // eq. (5)
}

// A backend without separation distance (libccd's kind): eq. (3) as an inflated intersection.
class BooleanBackend final : public DistanceBackend {
 public:
  std::string_view name() const override { return "boolean"; }
  BackendCapabilities capabilities() const override {
    BackendCapabilities c;
    c.separation_distance = false;
    return c;
  }
  std::unique_ptr<DistanceBackend> clone() const override {
    return std::make_unique<BooleanBackend>();
  }

 protected:
  DistanceResult do_distance(const Capsule&, const Capsule&) override {
    DistanceResult r;
    r.status = Status::unsupported;
    return r;
  }
  bool do_intersects(const Capsule& a, const Capsule& b, double inflate_m) override {
    return exact_.distance(a, b).distance_m <= inflate_m;
  }

 private:
  ExactBackend exact_;
};

TEST(Watchdog, BooleanBackendDecidesThroughIntersects) {
  Watchdog w = make(Criterion::paper, SkipPolicy::previous, std::make_unique<BooleanBackend>());
  w.prime(scene(0.502));
  WatchdogVerdict v = w.step(scene(0.5), kDt);
  EXPECT_TRUE(v.stop);
  EXPECT_EQ(v.reason, StopReason::predicted_contact);
  w.prime(scene(1.002));
  v = w.step(scene(1.0), kDt);
  EXPECT_FALSE(v.stop);
}

TEST(Watchdog, StepAllocatesNothing) {
  Watchdog w = make(Criterion::paper, SkipPolicy::previous, std::make_unique<PaperBackend>());
  const auto a = skew_scene();
  const auto b = parallel_scene();
  w.prime(a);
  const long before = testing::allocations();
  for (int i = 0; i < 100; ++i) w.step(i % 3 ? a : b, kDt);
  EXPECT_EQ(testing::allocations() - before, 0);
}

TEST(Watchdog, RefusesAResponseTimeOrReserveThatIsNotFiniteAndNonNegative) {
  // An infinite t_r would give a still pair the velocity term inf * 0 = NaN: a margin that never
  // decides, hence GO without a distance to justify it. Such settings are refused at construction.
  for (const double bad : {-0.1, std::numeric_limits<double>::infinity(),
                           std::numeric_limits<double>::quiet_NaN()}) {
    for (const bool response : {true, false}) {
      WatchdogConfig cfg;
      (response ? cfg.response_time_s : cfg.safety_m) = bad;
      EXPECT_THROW(Watchdog(cfg, std::make_unique<ExactBackend>(), nullptr, {{0, 1}}, 2),
                   std::invalid_argument)
          << (response ? "response time " : "safety reserve ") << bad;
    }
  }
  WatchdogConfig ok;
  ok.response_time_s = 0.0;
  ok.safety_m = 0.0;
  EXPECT_NO_THROW(Watchdog(ok, std::make_unique<ExactBackend>(), nullptr, {{0, 1}}, 2));
}

TEST(Watchdog, PolicyAndCriterionNamesRoundTrip) {
  for (auto c : {Criterion::paper, Criterion::bound}) EXPECT_EQ(criterion_from_string(to_string(c)), c);
  for (auto p : {SkipPolicy::previous, SkipPolicy::fallback, SkipPolicy::stop}) {
    EXPECT_EQ(skip_policy_from_string(to_string(p)), p);
  }
  EXPECT_FALSE(criterion_from_string("fast").has_value());
}

}  // namespace
}  // namespace capwatch
