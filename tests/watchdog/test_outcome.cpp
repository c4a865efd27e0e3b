// The one outcome classification: each class at its boundaries (t_r = 0.5 s, start at 0), false
// stops and the counts the tables print.
#include "capwatch/watchdog/outcome.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace capwatch {
namespace {

constexpr double kTr = 0.5;

Outcome of(std::optional<double> stop, std::optional<double> contact, double start = 0.0) {
  return classify(RunTimes{start, stop, contact, std::nullopt}, kTr);
}

TEST(Outcome, EachClassAtItsBoundaries) {
  EXPECT_EQ(of(std::nullopt, std::nullopt), Outcome::no_contact);
  EXPECT_EQ(of(1.0, std::nullopt), Outcome::no_contact);
  // Contact sooner than t_r after the start: unavoidable, whatever the watchdog did.
  EXPECT_EQ(of(0.004, 0.49), Outcome::unavoidable);
  EXPECT_EQ(of(std::nullopt, 1.49, 1.0), Outcome::unavoidable);
  EXPECT_EQ(of(std::nullopt, 0.5), Outcome::missed);  // exactly t_r after the start is avoidable
  EXPECT_EQ(of(1.0, 1.5), Outcome::in_time);          // exactly t_r of lead is in time
  EXPECT_EQ(of(1.0, 1.4999), Outcome::late);
  EXPECT_EQ(of(1.5, 1.5), Outcome::missed);  // a stop at the contact is no stop before it
  EXPECT_EQ(of(2.0, 1.5), Outcome::missed);
  EXPECT_EQ(of(std::nullopt, 3.0), Outcome::missed);
}

TEST(Outcome, BrakingModelJudgesTheStopByThePathToRest) {
  // Under the braking model a stop is in time only when the path to rest does not touch: a stop
  // with t_r of lead whose braking distance still reaches the contact is late; unavoidable and
  // missed stay what the trajectory's contact makes them; braking off the planned path into a
  // contact that the trajectory never had is late, not "no contact".
  auto braking = [](std::optional<double> stop, std::optional<double> contact, bool touches) {
    return classify_braking(RunTimes{0.0, stop, contact, std::nullopt}, kTr, touches);
  };
  EXPECT_EQ(braking(1.0, 1.5, false), Outcome::in_time);
  EXPECT_EQ(braking(1.0, 1.5, true), Outcome::late);
  EXPECT_EQ(braking(1.2, 1.5, false), Outcome::in_time);  // short of t_r, but at rest before it
  EXPECT_EQ(braking(0.004, 0.49, false), Outcome::unavoidable);
  EXPECT_EQ(braking(std::nullopt, 3.0, false), Outcome::missed);
  EXPECT_EQ(braking(2.0, 1.5, false), Outcome::missed);
  EXPECT_EQ(braking(1.0, std::nullopt, false), Outcome::no_contact);
  EXPECT_EQ(braking(1.0, std::nullopt, true), Outcome::late);
  EXPECT_EQ(braking(std::nullopt, std::nullopt, false), Outcome::no_contact);
}

TEST(Outcome, FalseStopsUseTheWindowOrTwiceTheResponseTime) {
  EXPECT_EQ(is_false_stop({0.0, std::nullopt, std::nullopt, std::nullopt}, kTr, NAN), std::optional<bool>(false));
  EXPECT_EQ(is_false_stop({0.0, 1.0, std::nullopt, std::nullopt}, kTr, NAN), std::optional<bool>(true));
  EXPECT_EQ(is_false_stop({0.0, 1.0, 2.0, std::nullopt}, kTr, NAN), std::optional<bool>(false));  // contact within 2 t_r
  EXPECT_EQ(is_false_stop({0.0, 1.0, 2.001, std::nullopt}, kTr, NAN), std::optional<bool>(true));
  EXPECT_EQ(is_false_stop({0.0, 1.0, 2.5, std::nullopt}, kTr, 1.5), std::optional<bool>(false));
}

TEST(Outcome, WithoutAContactWhereTheGroundTruthJudgesTheRunIsUnjudged) {
  // The ground truth ends at judged_until (the sample before one outside the joint domain). A
  // contact before it is definite and classifies as always; without one, nothing is known of what
  // followed: unjudged, never no_contact, under either model. A false stop is known only when its
  // window ends where the ground truth still judges.
  const double until = 2.0;
  auto run = [&](std::optional<double> stop, std::optional<double> contact) {
    return RunTimes{0.0, stop, contact, until};
  };
  EXPECT_EQ(classify(run(std::nullopt, std::nullopt), kTr), Outcome::unjudged);
  EXPECT_EQ(classify(run(1.0, std::nullopt), kTr), Outcome::unjudged);
  EXPECT_EQ(classify(run(1.0, 1.5), kTr), Outcome::in_time);
  EXPECT_EQ(classify(run(std::nullopt, 1.5), kTr), Outcome::missed);
  // Braking: a known path that touches is late even in an unjudged run; one that does not leaves
  // no_contact and in_time open. A path not known (braking starts after the end) is late when the
  // known contact comes before the braking starts, else unjudged; unavoidable and missed stay.
  EXPECT_EQ(classify_braking(run(1.0, std::nullopt), kTr, false), Outcome::unjudged);
  EXPECT_EQ(classify_braking(run(1.0, std::nullopt), kTr, true), Outcome::late);
  EXPECT_EQ(classify_braking(run(1.8, std::nullopt), kTr, std::nullopt), Outcome::unjudged);
  EXPECT_EQ(classify_braking(run(1.7, 1.9), kTr, std::nullopt), Outcome::late);  // late anyway
  EXPECT_EQ(classify_braking(run(1.5, 2.0), kTr, std::nullopt), Outcome::late);  // at t_r exactly
  EXPECT_EQ(classify_braking(run(1.0, 1.5), kTr, false), Outcome::in_time);
  EXPECT_EQ(classify_braking(run(std::nullopt, 1.5), kTr, std::nullopt), Outcome::missed);
  EXPECT_EQ(classify_braking(run(0.2, 0.4), kTr, std::nullopt), Outcome::unavoidable);
  EXPECT_EQ(classify_braking(run(std::nullopt, std::nullopt), kTr, false), Outcome::unjudged);
  EXPECT_EQ(classify(RunTimes{0.0, std::nullopt, std::nullopt,
                              -std::numeric_limits<double>::infinity()}, kTr),
            Outcome::unjudged);  // not even the first sample judged
  // The window of a stop at 1.0 ends at 1.0 + 2 t_r = 2.0, the last judged time: known.
  EXPECT_EQ(is_false_stop(run(1.0, std::nullopt), kTr, NAN), std::optional<bool>(true));
  EXPECT_EQ(is_false_stop(run(1.1, std::nullopt), kTr, NAN), std::nullopt);
  EXPECT_EQ(is_false_stop(run(1.1, 1.5), kTr, NAN), std::optional<bool>(false));
  EXPECT_EQ(is_false_stop(run(std::nullopt, std::nullopt), kTr, NAN), std::optional<bool>(false));
  // Counts are of judged runs: an unjudged one is a caller's error, not a silent class.
  OutcomeCounts counts;
  EXPECT_THROW(counts.add(Outcome::unjudged, false, true, NAN), std::logic_error);
}

TEST(Outcome, NamesRoundTrip) {
  for (Outcome o : {Outcome::no_contact, Outcome::unavoidable, Outcome::in_time, Outcome::late,
                    Outcome::missed, Outcome::unjudged}) {
    EXPECT_EQ(outcome_from_string(to_string(o)), o);
  }
  EXPECT_FALSE(outcome_from_string("stopped").has_value());
}

TEST(Outcome, CountsSplitContactsAndKeepLeadsOfStoppedAvoidableRuns) {
  OutcomeCounts c;
  c.add(Outcome::no_contact, true, true, NAN);
  c.add(Outcome::unavoidable, false, false, 0.1);
  c.add(Outcome::in_time, false, true, 2.0);
  c.add(Outcome::late, false, false, 0.3);
  c.add(Outcome::missed, false, false, NAN);
  c.finish();
  EXPECT_EQ(c.runs, 5u);
  EXPECT_EQ(c.contacts, 4u);
  EXPECT_EQ(c.unavoidable + c.in_time + c.late + c.missed, c.contacts);
  EXPECT_EQ(c.false_stops, 1u);
  EXPECT_EQ(c.not_warned, 2u);  // the unavoidable one is not counted
  ASSERT_EQ(c.leads_s.size(), 2u);
  EXPECT_DOUBLE_EQ(c.leads_s.front(), 0.3);
}

}  // namespace
}  // namespace capwatch
