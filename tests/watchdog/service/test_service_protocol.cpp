// The watchdog service's protocol state machine (no sockets, injected time): what a cycle is, when
// GO is possible at all, that every fault of the input stream answers STOP with its reason and
// latches, and that only a RESET followed by a complete fresh cycle releases the latch.
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <string>
#include <vector>

#include "capwatch/service/protocol.hpp"
#include "service_test_support.hpp"

namespace capwatch::service {
namespace {

using namespace std::chrono_literals;

using svctest::FakeEvaluator;

class Recorder : public DecisionSink {
 public:
  void publish(const Decision& d) override { events.push_back(d); }
  void discard_queued_input() override { discards.push_back(events.size()); }
  /// For each discard_queued_input(): how many events had been published before it.
  std::vector<std::size_t> discards;
  std::vector<std::string> broadcast() const {
    std::vector<std::string> out;
    for (const Decision& d : events) {
      if (d.broadcast) out.push_back(d.line);
    }
    return out;
  }
  std::vector<Decision> events;
};

constexpr WatchdogService::ConnectionId kR1 = 1, kR2 = 2;

/// A client of both robots whose sensor times the test chooses: each send() is one cycle, read
/// `dserver` after the last and stamped dt_s after it, r1's first joint at q1.
struct TwoRobotClient {
  WatchdogService& service;
  Clock::time_point at;
  long seq = 0;
  double t = 0.0;
  void send(double dt_s, Clock::duration dserver, const char* q1 = "0") {
    at += dserver;
    t += dt_s;
    std::string text;
    append_number(text, t);
    const std::string rest = " " + text + " " + q1 + " 0 0 0 0 0";
    service.on_line(kR1, "r1 " + std::to_string(seq) + rest, at);
    service.on_line(kR2, "r2 " + std::to_string(seq) + rest, at);
    ++seq;
  }
};

class ServiceProtocol : public ::testing::Test {
 protected:
  std::string state_line(const std::string& robot, long seq, double t_s, double q1) {
    std::string s = robot + " " + std::to_string(seq) + " ";
    append_number(s, t_s);
    s += " ";
    append_number(s, q1);
    s += " 0 0 0 0 0";
    return s;
  }
  void line(WatchdogService::ConnectionId c, const std::string& text) { svc.on_line(c, text, now); }
  // Both robots' states of sequence number seq (at 4 ms * seq, all joints 0) to the service s of a
  // test's own config, read at now.
  void both_states(WatchdogService& s, long seq) {
    const double t_s = 0.004 * static_cast<double>(seq);
    s.on_line(kR1, state_line("r1", seq, t_s, 0.0), now);
    s.on_line(kR2, state_line("r2", seq, t_s, 0.0), now);
  }
  void state(WatchdogService::ConnectionId c, const std::string& robot, long seq, double q1 = 0.0) {
    line(c, state_line(robot, seq, 0.004 * static_cast<double>(seq), q1));
  }
  // One sensor period: both robots send sequence number seq, 4 ms after the previous one.
  void cycle(long seq, double q1_r1 = 0.0, double q1_r2 = 0.0) {
    now += 4ms;
    state(kR1, "r1", seq, q1_r1);
    state(kR2, "r2", seq, q1_r2);
  }
  // Past the startup cycle (no_history) into GO.
  void run_to_go() {
    cycle(0);
    cycle(1);
    ASSERT_EQ(last(), "GO 0.004");
    ASSERT_FALSE(svc.stopped());
    next_seq = 2;
  }
  std::string last() const {
    const auto b = sink.broadcast();
    return b.empty() ? "" : b.back();
  }
  std::size_t sent() const { return sink.broadcast().size(); }
  // The reason code of the last broadcast STOP line ("STOP <t> <reason> ...").
  std::string last_reason() const {
    const std::string l = last();
    const auto a = l.find(' '), b = l.find(' ', a + 1);
    if (l.rfind("STOP ", 0) != 0 || b == std::string::npos) return "";
    const auto c = l.find(' ', b + 1);
    return l.substr(b + 1, c == std::string::npos ? std::string::npos : c - b - 1);
  }

  FakeEvaluator eval;
  Recorder sink;
  Clock::time_point now = Clock::time_point(1h);
  WatchdogService svc{eval, ServiceConfig{}, sink, now};
  long next_seq = 0;
};

TEST_F(ServiceProtocol, StartsStoppedAndTheFirstCompleteCycleAnswersNoHistory) {
  // Nothing is GO before every robot has reported; the first cycle releases the startup latch,
  // and the paper's velocity needs a second cycle.
  EXPECT_TRUE(svc.stopped());
  EXPECT_EQ(svc.latched_reason(), "startup");
  cycle(0);
  EXPECT_EQ(sink.broadcast(), (std::vector<std::string>{"STOP 0 no_history"}));
  EXPECT_FALSE(svc.stopped());  // no_history does not latch
  EXPECT_EQ(eval.resets, 1);
  cycle(1);
  EXPECT_EQ(last(), "GO 0.004");
  EXPECT_EQ(svc.counters().go, 1u);
}

TEST_F(ServiceProtocol, ACycleIsOneSequenceNumberFromEveryRobot) {
  // States of a robot that is ahead wait for the others; each cycle pairs equal sequence numbers.
  run_to_go();
  now += 4ms;
  state(kR1, "r1", 2, 0.1);
  state(kR1, "r1", 3, 0.2);
  state(kR1, "r1", 4, 0.3);
  EXPECT_EQ(sent(), 2u);
  state(kR2, "r2", 2, 0.0);
  EXPECT_EQ(last(), "GO 0.008");
  state(kR2, "r2", 3, 0.0);
  EXPECT_EQ(last(), "GO 0.012");
  ASSERT_EQ(eval.calls.size(), 4u);
  EXPECT_EQ(eval.calls[2][0], 0.1);
  EXPECT_EQ(eval.calls[3][0], 0.2);
}

TEST_F(ServiceProtocol, TheEvaluatorGetsJointsInCellOrderWhateverTheArrivalOrder) {
  now += 4ms;
  line(kR2, "r2 0 0 0.5 0.6 0.7 0.8 0.9 1.0");
  line(kR1, "r1 0 0 0.1 0.2 0.3 0.4 0.5 0.6");
  ASSERT_EQ(eval.calls.size(), 1u);
  EXPECT_EQ(eval.calls[0],
            (std::vector<double>{0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0}));
}

TEST_F(ServiceProtocol, TheCycleTimeIsTheNewestSensorTimeOfItsStates) {
  // Within the spread one instant allows (rounding of each robot's clock), the newest time.
  now += 4ms;
  line(kR1, "r1 0 1.5 0 0 0 0 0 0");
  line(kR2, "r2 0 1.5000005 0 0 0 0 0 0");
  EXPECT_EQ(last(), "STOP 1.5000005 no_history");
  EXPECT_EQ(eval.times.back(), 1.5000005);
}

TEST_F(ServiceProtocol, StatesOfOneCycleStampedWithDifferentTimesAreATimeFault) {
  // A sequence number is one instant: a robot whose clock says otherwise (here 0.25 s apart, or
  // a clock that stepped) would put eq. (4)'s velocities on the wrong time base.
  run_to_go();
  now += 4ms;
  line(kR1, "r1 2 0.008 0 0 0 0 0 0");
  line(kR2, "r2 2 0.258 0 0 0 0 0 0");
  const auto b = sink.broadcast();
  ASSERT_GE(b.size(), 2u);
  EXPECT_EQ(b[b.size() - 2],
            "STOP 0.258 time cycle 2: r1 t=0.008 but r2 t=0.258 (one sequence number is one "
            "instant)");
  EXPECT_EQ(b.back(), "STOP 0.258 latched time");
  EXPECT_TRUE(svc.stopped());
}

TEST_F(ServiceProtocol, ASensorClockThatRunsAheadOfTheServersIsATimeFault) {
  // Both robots agree, but claim a second between states read 4 ms apart: every speed of eq. (4)
  // would come out 250 times too small. A sensor clock ahead by at most stale_after passes.
  run_to_go();
  now += 4ms;
  line(kR1, "r1 2 0.0234375 0 0 0 0 0 0");  // 19.4 ms of sensor time in 4 ms: within 4 + 20
  line(kR2, "r2 2 0.0234375 0 0 0 0 0 0");
  EXPECT_EQ(last(), "GO 0.0234375");
  now += 4ms;
  line(kR1, "r1 3 1.0234375 0 0 0 0 0 0");
  line(kR2, "r2 3 1.0234375 0 0 0 0 0 0");
  const auto b = sink.broadcast();
  ASSERT_GE(b.size(), 2u);
  EXPECT_EQ(b[b.size() - 2], "STOP 1.0234375 time cycle 3: sensor time advanced 1 s in 0.004 s of "
                             "server time");
  EXPECT_EQ(b.back(), "STOP 1.0234375 latched time");
  // A sensor clock behind the server's only makes speeds larger: no fault.
  FakeEvaluator e;
  Recorder r;
  WatchdogService s(e, ServiceConfig{}, r, now);
  for (long seq = 0; seq < 4; ++seq) {
    now += 15ms;
    const std::string t = std::to_string(0.004 * static_cast<double>(seq));
    s.on_line(kR1, "r1 " + std::to_string(seq) + " " + t + " 0 0 0 0 0 0", now);
    s.on_line(kR2, "r2 " + std::to_string(seq) + " " + t + " 0 0 0 0 0 0", now);
  }
  EXPECT_EQ(s.counters().fault_count(Fault::time), 0u);
  EXPECT_EQ(s.counters().go, 3u);
}

TEST_F(ServiceProtocol, ASensorClockThatRunsFastEveryCycleIsATimeFaultOnceItsLeadPassesTheAllowance) {
  // Proves the lead of the sensor clock is bounded over many cycles, not only per cycle: a clock at
  // 5 times the server's (20 ms of sensor time every 4 ms, each step inside the per-cycle allowance
  // of 4 ms + stale_after) gains 16 ms a cycle. The base settles for stale_after (20 ms) of server
  // time on the most promptly read cycle that leads the first by at most stale_after (cycle 1, 16
  // ms ahead); cycles 2 to 5, further ahead, are `settling`, not GO, and the first cycle after the
  // span (6) leads cycle 1 by 80 ms, a time fault. Before the bound every cycle passed and the stop
  // came late (0.218 s before a contact that replay at the true times stops 1.2 s ahead of); before
  // the settling base was held to stale_after, cycle 5 became the base and cycle 6 was GO.
  FakeEvaluator e;
  Recorder r;
  WatchdogService s(e, ServiceConfig{}, r, now);
  auto at = now;
  long seq = 0;
  for (; seq < 20 && s.counters().fault_count(Fault::time) == 0; ++seq) {
    at += 4ms;
    const std::string t = std::to_string(0.02 * static_cast<double>(seq));
    s.on_line(kR1, "r1 " + std::to_string(seq) + " " + t + " 0 0 0 0 0 0", at);
    s.on_line(kR2, "r2 " + std::to_string(seq) + " " + t + " 0 0 0 0 0 0", at);
  }
  EXPECT_EQ(s.counters().fault_count(Fault::time), 1u);
  EXPECT_EQ(seq, 7);  // the fault came with cycle 6
  EXPECT_EQ(s.counters().go, 1u);
  const auto b = r.broadcast();
  ASSERT_GE(b.size(), 7u);
  EXPECT_EQ(b[1], "GO 0.02");
  EXPECT_EQ(b[2], "STOP 0.04 settling sensor time leads the server's by 0.032 s since cycle 0");
  EXPECT_EQ(b[5], "STOP 0.1 settling sensor time leads the server's by 0.08 s since cycle 0");
  EXPECT_EQ(b[6], "STOP 0.12 time cycle 6: sensor time advanced 0.1 s in 0.02 s of server time "
                  "since cycle 1 (more than --stale-after plus 0.1%: the states came late, or the "
                  "clock runs fast)");
}

TEST_F(ServiceProtocol, AClientThatStallsAtTheStartAndCatchesUpIsNoTimeFault) {
  // Proves a first cycle read late is not the base of the lead: a client that stalls 30 ms before
  // its first state, then sends the seven that came due at once and goes on at 250 Hz, leads the
  // server's clock by 28 ms from cycle 0 to cycle 7, but no cycle after the catch-up leads the
  // promptly read ones; the base settles on those. The first version latched it at cycle 6. The
  // cycles that lead cycle 0 by more than stale_after before the base has settled (6 to 12: the
  // catch-up's last two and those read before 50 ms) are answered `settling`; every later one GO.
  FakeEvaluator e;
  Recorder r;
  WatchdogService s(e, ServiceConfig{}, r, now);
  const auto start = now;
  for (long k = 0; k < 200; ++k) {
    // Due at 4 ms * k after the start of the schedule; sent at the later of that and 30 ms (the
    // stall), read 0.5 ms after the catch-up burst began.
    const auto due = start + k * 4ms;
    const auto read = k == 0 ? start + 30ms : std::max(due, start + 30ms + 500us);
    std::string t;
    append_number(t, 0.004 * static_cast<double>(k));
    s.on_line(kR1, "r1 " + std::to_string(k) + " " + t + " 0 0 0 0 0 0", read);
    s.on_line(kR2, "r2 " + std::to_string(k) + " " + t + " 0 0 0 0 0 0", read);
  }
  EXPECT_EQ(s.counters().fault_count(Fault::time), 0u);
  EXPECT_FALSE(s.stopped());
  EXPECT_EQ(s.counters().go, 192u);
  const auto b = r.broadcast();
  ASSERT_EQ(b.size(), 200u);
  for (std::size_t k = 1; k < b.size(); ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(b[k].rfind(k >= 6 && k <= 12 ? "STOP " : "GO ", 0), 0u) << b[k];
    if (k >= 6 && k <= 12) {
      EXPECT_NE(b[k].find(" settling "), std::string::npos) << b[k];
    }
  }
}

TEST_F(ServiceProtocol, TimeASensorClockLaggedIsNoCreditForALaterLead) {
  // Proves the lead is measured from the furthest behind the sensor clock has been: a clock that
  // runs at 1/40 of the server's for 2 s (lagging 1.95 s) and then at 3 times (each 4 ms read
  // stamped 12 ms apart, inside the per-cycle allowance) is a time fault within three cycles of
  // running fast; from a fixed base the lag was credit that the fast clock spent without a fault.
  FakeEvaluator e;
  Recorder r;
  WatchdogService s(e, ServiceConfig{}, r, now);
  TwoRobotClient client{s, now};
  const auto send = [&](double dt_s) { client.send(dt_s, 4ms); };
  for (int k = 0; k < 500; ++k) send(0.0001);  // slow: sensor time lags
  ASSERT_EQ(s.counters().fault_count(Fault::time), 0u);
  int fast = 0;
  for (; fast < 300 && s.counters().fault_count(Fault::time) == 0; ++fast) send(0.012);
  EXPECT_EQ(s.counters().fault_count(Fault::time), 1u);
  EXPECT_LE(fast, 3);
}

TEST_F(ServiceProtocol, NoCycleLeadingTheFirstByMoreThanStaleAfterIsGoWhileTheBaseSettles) {
  // Proves the clock rule holds from the first cycle on, at the start and after a RESET: a client
  // that sends cycles 1 ms apart, stamped 20.5 ms apart, had 21 GOs before its time fault (each
  // cycle passes the per-cycle allowance, and each new base of the settling forgave the lead). Now
  // only cycle 1 (19.5 ms ahead) is GO: it leads the first by less than stale_after (20 ms), the
  // bound the rule promises, and is the base the span settles on, so the first cycle after the span
  // is a time fault (it was GO 0.41 s ahead while the base could be a cycle that was `settling`).
  // After a RESET the first session's base still holds: the second cycle, 39 ms ahead of it, is
  // the fault, and no cycle is GO (a client that reset at every stop gained one allowance each).
  for (const bool after_reset : {false, true}) {
    SCOPED_TRACE(after_reset);
    FakeEvaluator e;
    Recorder r;
    WatchdogService s(e, ServiceConfig{}, r, now);
    TwoRobotClient client{s, now};
    const auto send = [&](double dt_s, Clock::duration dserver, const char* q1 = "0") {
      client.send(dt_s, dserver, q1);
    };
    if (after_reset) {  // an honest start, a predicted contact (latched), RESET
      for (int k = 0; k < 10; ++k) send(0.004, 4ms);
      send(0.004, 4ms, "0.6");  // q1 of both robots 0.6: the fake's contact
      ASSERT_TRUE(s.stopped());
      s.on_line(kR2, "RESET", client.at);
    }
    const std::uint64_t go_before = s.counters().go;
    const std::size_t lines_before = r.broadcast().size();
    for (int k = 0; k < 40 && s.counters().fault_count(Fault::time) == 0; ++k) {
      send(0.0205, 1ms);
    }
    EXPECT_EQ(s.counters().fault_count(Fault::time), 1u);
    EXPECT_EQ(s.counters().go - go_before, after_reset ? 0u : 1u);
    const auto b = r.broadcast();
    std::size_t settling = 0;
    for (std::size_t k = lines_before; k < b.size(); ++k) {
      settling += b[k].find(" settling ") != std::string::npos ? 1 : 0;
    }
    if (after_reset) {
      EXPECT_EQ(settling, 0u);
      std::string fault;
      for (std::size_t k = lines_before; k < b.size(); ++k) {
        if (b[k].find(" time cycle ") != std::string::npos) fault = b[k];
      }
      EXPECT_NE(fault.find(" of server time since the first session's cycle "), std::string::npos)
          << fault;
      EXPECT_NE(fault.find("a RESET gives the clock no new allowance"), std::string::npos) << fault;
    } else {
      EXPECT_GE(settling, 15u);
    }
  }
}

TEST_F(ServiceProtocol, ASensorClockThatDriftsWithinTheRateAllowedPassesAnHour) {
  // Proves the bound over many cycles leaves real clocks alone: with cycles 1 s apart and
  // stale_after 1.5 s, a clock 0.05 % fast leads by 1.8 s after an hour, more than stale_after but
  // within stale_after + 0.1 % of the hour (kMaxSensorClockRate), and passes; one 0.2 % fast leads by
  // 7.2 s and is a time fault before the hour is out.
  ServiceConfig config;
  config.stale_after_s = 1.5;
  for (const double rate : {1.0005, 1.002}) {
    FakeEvaluator e;
    Recorder r;
    WatchdogService s(e, config, r, now);
    auto at = now;
    for (long k = 0; k < 3600; ++k) {
      at += 1s;
      std::string t;
      append_number(t, rate * static_cast<double>(k));
      s.on_line(kR1, "r1 " + std::to_string(k) + " " + t + " 0 0 0 0 0 0", at);
      s.on_line(kR2, "r2 " + std::to_string(k) + " " + t + " 0 0 0 0 0 0", at);
    }
    SCOPED_TRACE(rate);
    if (rate < 1.001) {
      EXPECT_EQ(s.counters().fault_count(Fault::time), 0u);
      EXPECT_FALSE(s.stopped());
    } else {
      EXPECT_GE(s.counters().fault_count(Fault::time), 1u);
    }
    EXPECT_EQ(s.counters().fault_count(Fault::stale), 0u);
  }
}

TEST_F(ServiceProtocol, BlanksTabsAndACarriageReturnAreAccepted) {
  now += 4ms;
  line(kR1, "  r1\t0  0 0 0 0 0 0 0 \r");
  line(kR2, "r2 0 0 0 0 0 0 0 0\r");
  EXPECT_EQ(last(), "STOP 0 no_history");
  EXPECT_EQ(svc.counters().fault_count(Fault::malformed), 0u);
}

TEST_F(ServiceProtocol, PredictedContactLatchesUntilResetAndACompleteCycle) {
  run_to_go();
  cycle(2, 0.6, 0.6);
  EXPECT_EQ(last(),
            "STOP 0.008 predicted_contact r1.link1-r2.link1 margin=-0.19999999999999996 "
            "distance=-0.19999999999999996");
  EXPECT_TRUE(svc.stopped());
  cycle(3);  // safe again, but latched: the robots were told to stop
  EXPECT_EQ(last(), "STOP 0.012 latched predicted_contact");
  EXPECT_EQ(eval.calls.size(), 4u);  // still evaluated (and logged) while latched
  line(kR1, "RESET");
  EXPECT_TRUE(svc.reset_pending());
  cycle(4);
  EXPECT_EQ(last(), "STOP 0.016 no_history");  // released; the watchdog starts afresh
  EXPECT_EQ(eval.resets, 2);
  EXPECT_FALSE(svc.stopped());
  cycle(5);
  EXPECT_EQ(last(), "GO 0.02");
}

TEST_F(ServiceProtocol, ResetCountsOnlyStatesThatArriveAfterIt) {
  run_to_go();
  cycle(2, 0.9, 0.9);
  ASSERT_TRUE(svc.stopped());
  now += 4ms;
  state(kR1, "r1", 3);
  line(kR2, "RESET");
  state(kR2, "r2", 3);  // cycle 3 holds r1's state from before the RESET
  EXPECT_EQ(last(), "STOP 0.012 latched predicted_contact");
  cycle(4);
  EXPECT_EQ(last(), "STOP 0.016 no_history");
  EXPECT_FALSE(svc.stopped());
}

TEST_F(ServiceProtocol, AFaultAfterResetCancelsIt) {
  run_to_go();
  cycle(2, 0.9, 0.9);
  line(kR1, "RESET");
  line(kR1, "r1 garbage");
  EXPECT_FALSE(svc.reset_pending());
  cycle(3);
  EXPECT_EQ(last(), "STOP 0.012 latched malformed");
}

TEST_F(ServiceProtocol, ResetWhileRunningChangesNothing) {
  run_to_go();
  line(kR1, "RESET");
  EXPECT_FALSE(svc.reset_pending());
  cycle(2);
  EXPECT_EQ(last(), "GO 0.008");
  EXPECT_EQ(eval.resets, 1);
}

// Each malformed line, on a running service: STOP malformed, then latched.
TEST_F(ServiceProtocol, EveryKindOfMalformedLineStops) {
  const std::vector<std::pair<std::string, std::string>> cases{
      {"", "r1: empty line"},
      {"r1 2 0.008 0 0 0 0 0", "r1: expected 9 fields, got 8"},
      {"r1 2 0.008 0 0 0 0 0 0 0", "r1: expected 9 fields, got 10"},
      {"r1 x 0.008 0 0 0 0 0 0", "r1: sequence number 'x' is not a non-negative integer"},
      {"r1 -2 0.008 0 0 0 0 0 0", "r1: sequence number '-2' is not a non-negative integer"},
      {"r1 2.5 0.008 0 0 0 0 0 0", "r1: sequence number '2.5' is not a non-negative integer"},
      {"r1 2 soon 0 0 0 0 0 0", "r1: time 'soon' is not a number"},
      {"r1 2 0.008 0 0 zero 0 0 0", "r1: q3 'zero' is not a number"},
      {"r1 2 0.008 0 0 0 0 0 1e999", "r1: q6 '1e999' is out of the range of a double"},
      {"r1 2 0.008 +-1.5 0 0 0 0 0", "r1: q1 '+-1.5' is not a number"},
      {"r1 2 0.008 ++1.5 0 0 0 0 0", "r1: q1 '++1.5' is not a number"},
  };
  for (const auto& [text, detail] : cases) {
    FakeEvaluator e;
    Recorder r;
    WatchdogService s(e, ServiceConfig{}, r, now - 1ms);
    s.on_line(kR1, "r1 0 0 0 0 0 0 0 0", now);
    s.on_line(kR2, "r2 0 0 0 0 0 0 0 0", now);
    s.on_line(kR1, "r1 1 0.004 0 0 0 0 0 0", now);
    s.on_line(kR2, "r2 1 0.004 0 0 0 0 0 0", now);
    ASSERT_EQ(r.broadcast().back(), "GO 0.004");
    s.on_line(kR1, text, now);
    EXPECT_EQ(r.broadcast().back(), "STOP 0.004 malformed " + detail) << text;
    EXPECT_TRUE(s.stopped()) << text;
    EXPECT_EQ(s.counters().fault_count(Fault::malformed), 1u) << text;
  }
}

TEST_F(ServiceProtocol, AnUnknownRobotStops) {
  run_to_go();
  line(3, "r9 2 0.008 0 0 0 0 0 0");
  EXPECT_EQ(last(), "STOP 0.004 unknown_robot 'r9' is not a robot of the cell");
  EXPECT_TRUE(svc.stopped());
}

TEST_F(ServiceProtocol, EchoedNamesAreShortAndPrintable) {
  // quoted_excerpt's form: non-printable bytes as \xHH, cut at 80 characters with the length.
  line(3, std::string("r\x01") + std::string(100, 'x') + " 0 0 0 0 0 0 0 0");
  EXPECT_EQ(last(), "STOP nan unknown_robot 'r\\x01" + std::string(78, 'x') +
                        "'... (102 bytes) is not a robot of the cell");
}

TEST_F(ServiceProtocol, AConnectionIsPendingUntilItSendsAStateOrMonitor) {
  // The roles the server's slot rules read: a state line binds a robot, MONITOR makes a monitor,
  // garbage and RESET leave a connection pending.
  line(3, "garbage");
  line(3, "RESET");
  EXPECT_EQ(svc.role(3), ConnectionRole::pending);
  EXPECT_EQ(svc.role(99), ConnectionRole::pending);  // never seen
  line(4, "MONITOR");
  EXPECT_EQ(svc.role(4), ConnectionRole::monitor);
  EXPECT_EQ(svc.robots_absent(), 2u);
  EXPECT_EQ(svc.absent_robot_names(), "r1 r2");
  state(kR2, "r2", 0);
  EXPECT_EQ(svc.role(kR2), ConnectionRole::robot);
  EXPECT_EQ(svc.absent_robot_names(), "r1");
  svc.on_close(kR2, "", now);
  EXPECT_EQ(svc.robots_absent(), 2u);
}

// Both robots' states of cycle `seq` (t = 0.004 seq, every joint 0), 4 ms after the last ones.
void both_robots(WatchdogService& svc, Clock::time_point& now, long seq) {
  now += 4ms;
  for (const char* r : {"r1", "r2"}) {
    std::string s = std::string(r) + " " + std::to_string(seq) + " ";
    append_number(s, 0.004 * static_cast<double>(seq));
    svc.on_line(r[1] == '1' ? kR1 : kR2, s + " 0 0 0 0 0 0", now);
  }
}

// The fake, but with evaluations that give no verdict in time while `overdue` is set.
class OverdueEvaluator : public FakeEvaluator {
 public:
  std::optional<WatchdogVerdict> evaluate_within(std::span<const double> q_rad, double t_s,
                                                 Clock::duration limit) override {
    limits.push_back(limit);
    if (overdue) return std::nullopt;
    return evaluate(q_rad, t_s);
  }
  // As a worker: the evaluation that gave no verdict is still running.
  bool left_running() const override { return overdue; }
  bool overdue = false;
  std::vector<Clock::duration> limits;
};

TEST(ServiceProtocolDeadline, AnEvaluationWithoutAVerdictInTimeIsStaleAndLatches) {
  // The evaluation gets stale_after; no verdict in it is one broadcast `stale` fault, and every
  // cycle until a verdict comes is answered `latched stale` (never GO), then RESET resumes. The
  // wait held the service's thread for the whole limit: the transport is told once, just before
  // the fault, to drop what queued meanwhile; the cycles answered at once later hold nothing.
  OverdueEvaluator eval;
  Recorder sink;
  Clock::time_point now = Clock::time_point(1h);
  WatchdogService svc{eval, ServiceConfig{}, sink, now};
  const auto cycle = [&](long seq) { both_robots(svc, now, seq); };
  cycle(0);
  cycle(1);
  ASSERT_EQ(sink.broadcast().back(), "GO 0.004");
  eval.overdue = true;
  cycle(2);
  cycle(3);
  const auto b = sink.broadcast();
  ASSERT_EQ(b.size(), 5u);
  EXPECT_EQ(b[2],
            "STOP 0.008 stale cycle 2: no verdict within 0.02 s (the evaluation is still running)");
  EXPECT_EQ(b[3], "STOP 0.008 latched stale");
  EXPECT_EQ(b[4], "STOP 0.012 latched stale");
  EXPECT_EQ(svc.counters().fault_count(Fault::stale), 1u);
  ASSERT_EQ(sink.discards.size(), 1u);
  EXPECT_EQ(sink.events[sink.discards[0]].line, b[2]);  // the discard, then the fault
  EXPECT_EQ(eval.limits.back(), std::chrono::duration_cast<Clock::duration>(20ms));
  eval.overdue = false;
  svc.on_line(kR1, "RESET", now);
  cycle(4);
  cycle(5);
  EXPECT_EQ(sink.broadcast().back(), "GO 0.02");
}

// The fake, but as an evaluator on the service's thread whose verdict comes too late while `late`
// is set (InlineEvaluator's nullopt: nothing is still running).
class LateEvaluator : public FakeEvaluator {
 public:
  std::optional<WatchdogVerdict> evaluate_within(std::span<const double> q_rad, double t_s,
                                                 Clock::duration) override {
    const WatchdogVerdict v = evaluate(q_rad, t_s);
    if (late) return std::nullopt;
    return v;
  }
  bool late = false;
};

TEST(ServiceProtocolDeadline, AVerdictThatCameLateIsStaleLatchesAndDiscardsTheQueuedInput) {
  // A late verdict on the service's thread: a `stale` fault that says the verdict came later, the
  // cycle answered `latched stale` (never GO), and the transport told to drop what queued while
  // the thread was held (just before the fault), once per late cycle, each one its own fault. A verdict
  // in time afterwards asks for nothing; RESET and two fresh cycles resume.
  LateEvaluator eval;
  Recorder sink;
  Clock::time_point now = Clock::time_point(1h);
  WatchdogService svc{eval, ServiceConfig{}, sink, now};
  const auto cycle = [&](long seq) { both_robots(svc, now, seq); };
  cycle(0);
  cycle(1);
  ASSERT_EQ(sink.broadcast().back(), "GO 0.004");
  EXPECT_TRUE(sink.discards.empty());
  eval.late = true;
  cycle(2);
  ASSERT_EQ(sink.discards.size(), 1u);
  const std::size_t fault_at = sink.discards[0];  // the first event after the discard
  EXPECT_EQ(sink.events[fault_at].kind, Decision::Kind::fault);
  EXPECT_EQ(sink.events[fault_at].line,
            "STOP 0.008 stale cycle 2: no verdict within 0.02 s (the verdict came later and is "
            "discarded)");
  EXPECT_EQ(sink.broadcast().back(), "STOP 0.008 latched stale");
  cycle(3);
  EXPECT_EQ(sink.discards.size(), 2u);
  EXPECT_EQ(svc.counters().fault_count(Fault::stale), 2u);
  EXPECT_EQ(sink.broadcast().back(), "STOP 0.012 latched stale");
  eval.late = false;
  cycle(4);
  EXPECT_EQ(sink.broadcast().back(), "STOP 0.016 latched stale");
  EXPECT_EQ(sink.discards.size(), 2u);
  svc.on_line(kR1, "RESET", now);
  cycle(5);
  cycle(6);
  EXPECT_EQ(sink.broadcast().back(), "GO 0.024");
}

TEST_F(ServiceProtocol, ARobotOnTwoConnectionsOrTwoRobotsOnOneStop) {
  run_to_go();
  line(3, "r1 2 0.008 0 0 0 0 0 0");
  EXPECT_EQ(last(), "STOP 0.004 robot_conflict r1 already streams on connection 1");
  line(kR1, "r2 2 0.008 0 0 0 0 0 0");
  EXPECT_EQ(last(), "STOP 0.004 robot_conflict the connection of r1 sent a state for r2");
  EXPECT_EQ(svc.counters().fault_count(Fault::robot_conflict), 2u);
}

TEST_F(ServiceProtocol, AStateFromAMonitorStopsAndIsNotARobotsState) {
  // Proves a connection that said MONITOR cannot stream a robot: its state line is a fault
  // (STOP robot_conflict) and the connection stays a monitor; before, it became r1's connection
  // and its states gave GO.
  run_to_go();
  line(7, "MONITOR");
  line(7, "r1 2 0.008 0 0 0 0 0 0");
  EXPECT_EQ(last(), "STOP 0.004 robot_conflict connection 7 said MONITOR and sent a state line");
  EXPECT_EQ(svc.role(7), ConnectionRole::monitor);
  EXPECT_TRUE(svc.stopped());
}

TEST_F(ServiceProtocol, AMalformedLineDoesNotClaimTheRobotItNames) {
  line(3, "r1 garbage");
  EXPECT_EQ(last(), "STOP nan malformed r1: expected 9 fields, got 2");
  now += 4ms;
  state(kR1, "r1", 0);  // r1's own client is not a conflict
  state(kR2, "r2", 0);
  EXPECT_EQ(svc.counters().fault_count(Fault::robot_conflict), 0u);
}

TEST_F(ServiceProtocol, NanInfiniteAndOutOfLimitJointsStop) {
  const std::vector<std::pair<std::string, std::string>> cases{
      {"nan", "r2.q1=nan"},
      {"inf", "r2.q1=inf"},
      {"-inf", "r2.q1=-inf"},
      {"2.5", "r2.q1=2.5 outside [-2, 2]"},
      {"-2.0000001", "r2.q1=-2.0000001 outside [-2, 2]"},
  };
  for (const auto& [value, detail] : cases) {
    FakeEvaluator e;
    Recorder r;
    WatchdogService s(e, ServiceConfig{}, r, now - 1ms);
    s.on_line(kR1, "r1 0 0 0 0 0 0 0 0", now);
    s.on_line(kR2, "r2 0 0 0 0 0 0 0 0", now);
    s.on_line(kR2, "r2 1 0.004 " + value + " 0 0 0 0 0", now);
    EXPECT_EQ(r.broadcast().back(), "STOP 0 bad_joint " + detail) << value;
    EXPECT_TRUE(s.stopped());
    s.on_line(kR1, "r1 1 0.004 0 0 0 0 0 0", now);
    EXPECT_EQ(e.calls.size(), 1u) << "a rejected state never reaches the evaluator";
  }
}

TEST_F(ServiceProtocol, ALimitValueItselfIsAccepted) {
  now += 4ms;
  line(kR1, "r1 0 0 2 -2 0 0 0 0");
  line(kR2, "r2 0 0 0 0 0 0 0 0");
  EXPECT_EQ(last(), "STOP 0 no_history");
  EXPECT_EQ(svc.counters().fault_count(Fault::bad_joint), 0u);
}

TEST_F(ServiceProtocol, ASequenceThatSkipsOrGoesBackwardsStops) {
  run_to_go();
  now += 4ms;
  state(kR1, "r1", 3);
  EXPECT_EQ(last(), "STOP 0.004 sequence r1: seq 3 after 1 skips 1 state(s)");
  state(kR2, "r2", 1);
  EXPECT_EQ(last(), "STOP 0.004 sequence r2: seq 1 after 1 goes backwards");
  state(kR1, "r1", 2);
  EXPECT_EQ(svc.counters().fault_count(Fault::sequence), 3u);
  EXPECT_EQ(sent(), 4u);  // r1's second sequence fault is not broadcast again
  // The largest sequence number, then 0: a fault, computed without overflow (UBSan would flag
  // last_seq + 1 here).
  line(kR2, "r2 9223372036854775807 0.008 0 0 0 0 0 0");
  line(kR2, "r2 0 0.012 0 0 0 0 0 0");
  EXPECT_EQ(svc.counters().fault_count(Fault::sequence), 5u);
}

TEST_F(ServiceProtocol, ATimeThatDoesNotIncreaseOrIsNotFiniteStops) {
  run_to_go();
  now += 4ms;
  line(kR1, "r1 2 0.004 0 0 0 0 0 0");
  EXPECT_EQ(last(), "STOP 0.004 time r1: t=0.004 does not increase (previous 0.004)");
  line(kR2, "r2 2 nan 0 0 0 0 0 0");
  EXPECT_EQ(last(), "STOP 0.004 time r2: t=nan is not finite");
}

TEST_F(ServiceProtocol, ASilentRobotIsCaughtByTheServerClock) {
  run_to_go();
  now += 4ms;
  state(kR1, "r1", 2);
  now += 19ms;  // r2 last spoke 23 ms ago, r1 19 ms ago
  svc.on_tick(now);
  EXPECT_EQ(last(), "STOP 0.008 stale r2: no state for 0.023 s");
  EXPECT_TRUE(svc.stopped());
  svc.on_tick(now + 1ms);  // once per silence
  EXPECT_EQ(svc.counters().fault_count(Fault::stale), 1u);
}

TEST_F(ServiceProtocol, NoStaleFaultWithinTheLimit) {
  run_to_go();
  now += 19ms;
  svc.on_tick(now);
  EXPECT_FALSE(svc.stopped());
  EXPECT_EQ(svc.counters().fault_count(Fault::stale), 0u);
}

TEST_F(ServiceProtocol, ACycleWhoseStateWaitedTooLongIsStale) {
  // Neither robot is silent for 20 ms, but r2's sequence numbers lag: cycle 3 combines a fresh
  // state of r2 with one of r1 that is 25 ms old.
  run_to_go();
  now += 4ms;
  state(kR1, "r1", 2);
  state(kR1, "r1", 3);
  now += 10ms;
  state(kR2, "r2", 2);
  EXPECT_EQ(last(), "GO 0.008");
  now += 15ms;
  state(kR2, "r2", 3);
  const auto b = sink.broadcast();
  ASSERT_GE(b.size(), 2u);
  EXPECT_EQ(b[b.size() - 2],
            "STOP 0.012 stale cycle 3: r1's state waited 0.025 s for the others");
  EXPECT_EQ(b.back(), "STOP 0.012 latched stale");
}

TEST_F(ServiceProtocol, ASilenceLongerThanStaleAfterIsStaleEvenWhenNoTickSawIt) {
  // The timer ticks every stale_after / 4; a silence of 21 ms that ends between two ticks is
  // still a silence: the state that ends it reports it, and the cycle it completes is not GO.
  run_to_go();
  now += 21ms;
  state(kR1, "r1", 2);
  EXPECT_EQ(last(), "STOP 0.004 stale r1: no state for 0.021 s");
  state(kR2, "r2", 2);
  EXPECT_EQ(last(), "STOP 0.008 latched stale");
  EXPECT_EQ(svc.counters().go, 1u);  // run_to_go's only
  // Once per silence: the tick that comes next does not report it again.
  svc.on_tick(now + 1ms);
  EXPECT_EQ(svc.counters().fault_count(Fault::stale), 2u);  // r1's and r2's silences
}

TEST_F(ServiceProtocol, CyclesDecidedOneAfterAnotherFromOneReadBecomeStale) {
  // Four cycles read at one instant, each evaluation taking 2 ms, stale_after 5 ms: the cycles
  // are decided at 2, 4, 6 and 8 ms after their states were read (at least), so the third cannot
  // be GO. Wall-clock sleeps: a slow machine only makes the evaluations longer, and then the
  // stale fault comes earlier, never later. Their sensor times are 1 ms apart, so that their lead
  // over the server's clock (4 ms at the fourth) stays within stale_after: a time fault would
  // otherwise come first.
  FakeEvaluator e;
  Recorder r;
  ServiceConfig config;
  config.stale_after_s = 0.005;
  WatchdogService s(e, config, r, now);
  both_states(s, 0);
  now += 4ms;
  e.delay = 2ms;
  for (long seq = 1; seq <= 4; ++seq) {
    std::string t;
    append_number(t, 0.004 + 0.001 * static_cast<double>(seq - 1));
    s.on_line(kR1, "r1 " + std::to_string(seq) + " " + t + " 0 0 0 0 0 0", now);
    s.on_line(kR2, "r2 " + std::to_string(seq) + " " + t + " 0 0 0 0 0 0", now);
  }
  EXPECT_EQ(s.counters().fault_count(Fault::time), 0u);
  EXPECT_LE(s.counters().go, 2u);
  EXPECT_EQ(s.counters().fault_count(Fault::stale), 1u);
  EXPECT_TRUE(s.stopped());
  bool stale_seen = false;
  for (const Decision& d : r.events) {
    if (d.kind == Decision::Kind::fault && d.reason == "stale") {
      stale_seen = true;
      EXPECT_NE(d.detail.find("after its oldest state was read"), std::string::npos) << d.detail;
    }
    if (d.kind == Decision::Kind::cycle && !d.stop) {
      EXPECT_FALSE(stale_seen) << "a GO after the stale fault";
      EXPECT_GE(d.evaluation, 2ms);  // each cycle's evaluation time is in its decision
    }
  }
}

TEST_F(ServiceProtocol, TimeTheTransportSpentAfterALineCountsInTheNextCyclesDecision) {
  // on_served: the transport reports its clock after it served a line (a send or a log write
  // that blocked). Two cycles read at one instant, instant evaluations, stale_after 5 ms: with
  // 6 ms reported served between them, the second cycle is decided 6 ms after its states were
  // read, so it is stale, not GO (before on_served only evaluations counted, and it was GO); a
  // later report of an earlier time does not take that back.
  FakeEvaluator e;
  Recorder r;
  ServiceConfig config;
  config.stale_after_s = 0.005;
  WatchdogService s(e, config, r, now);
  for (long seq = 0; seq <= 2; ++seq) {  // startup, no_history, GO: one cycle every 4 ms
    if (seq > 0) now += 4ms;
    both_states(s, seq);
  }
  ASSERT_EQ(r.broadcast().back(), "GO 0.008");
  ASSERT_EQ(s.counters().go, 1u);
  s.on_served(now + 6ms);  // the thread then spent 6 ms on that cycle's line
  s.on_served(now - 1s);   // a report of an earlier time never moves the decision time back
  both_states(s, 3);  // read with the last one, at the same instant
  EXPECT_EQ(s.counters().go, 1u);
  EXPECT_EQ(s.counters().fault_count(Fault::stale), 1u);
  EXPECT_TRUE(s.stopped());
}

TEST_F(ServiceProtocol, ARobotsSilenceCountsFromItsLastAcceptedStateOrItsBind) {
  // What the server's CLOSE silent reads: a robot bound by a line that was then rejected (a NaN
  // joint at boot) has sent no accepted state, and its silence counts from the bind, so that it
  // cannot hold the robot's name for ever; after a state, from that state.
  line(kR1, "r1 0 0 nan 0 0 0 0 0");
  ASSERT_EQ(svc.role(kR1), ConnectionRole::robot);
  EXPECT_EQ(svc.robot_silent_for(kR1, now + 7s), 7s);
  EXPECT_EQ(svc.robot_silent_for(kR2, now + 7s), Clock::duration::zero());  // not seen yet
  now += 2s;
  state(kR2, "r2", 0);
  EXPECT_EQ(svc.robot_silent_for(kR2, now + 1s), 1s);
  EXPECT_EQ(svc.robot_silent_for(kR1, now), 2s);
}

TEST_F(ServiceProtocol, AHeldThreadIsStaleAndDiscardsWhatQueued) {
  // The transport's thread was busy (a log write that blocked) for longer than stale_after after
  // a read: a stale fault, then everything queued meanwhile is discarded.
  run_to_go();
  svc.on_held(30ms, now + 30ms);
  EXPECT_EQ(last(), "STOP 0.004 stale the service's thread was held 0.03 s after a read; what "
                    "queued meanwhile is discarded");
  ASSERT_EQ(sink.discards.size(), 1u);
  EXPECT_EQ(sink.discards[0], sink.events.size() - 1);  // before the fault was published
  EXPECT_TRUE(svc.stopped());
}

TEST_F(ServiceProtocol, ADisconnectStops) {
  run_to_go();
  svc.on_close(kR2, "", now);
  EXPECT_EQ(last(), "STOP 0.004 disconnect r2 disconnected");
  svc.on_close(7, "", now);  // a connection that never sent a state: nothing to report
  EXPECT_EQ(svc.counters().fault_count(Fault::disconnect), 1u);
}

TEST_F(ServiceProtocol, AMonitorConnectionMayComeAndGo) {
  run_to_go();
  svc.on_close(9, "", now);
  cycle(2);
  EXPECT_EQ(last(), "GO 0.008");
}

TEST_F(ServiceProtocol, AnOversizedLineStops) {
  run_to_go();
  svc.on_oversized(kR1, 4096, now);
  EXPECT_EQ(last(), "STOP 0.004 oversized r1: line longer than 4096 bytes, discarded");
  EXPECT_TRUE(svc.stopped());
}

TEST_F(ServiceProtocol, ARobotTooFarAheadStopsAndItsQueueStaysBounded) {
  run_to_go();
  for (long seq = 2; seq < 2 + 256 + 8; ++seq) state(kR1, "r1", seq);
  std::string t;
  append_number(t, 0.004 * (2 + 256));  // the first state beyond the queue
  EXPECT_EQ(last(), "STOP " + t + " sequence r1 is 256 states ahead of r2");
  EXPECT_EQ(svc.counters().dropped_states, 8u);
}

TEST_F(ServiceProtocol, ARobotStreamingAloneWhileStoppedUsesBoundedMemory) {
  for (long seq = 0; seq < 1000; ++seq) state(kR1, "r1", seq);
  EXPECT_EQ(sent(), 0u);
  EXPECT_EQ(svc.counters().dropped_states, 1000u - 256u);
  EXPECT_EQ(svc.counters().fault_count(Fault::sequence), 0u);
}

TEST_F(ServiceProtocol, RobotsThatJoinAtDifferentSequenceNumbersAreAligned) {
  // r1 has been streaming for a while when r2 joins at 12: r1's states 10 and 11 can never be
  // matched, and cycle 12 is the first.
  now += 4ms;
  for (long seq = 10; seq <= 14; ++seq) state(kR1, "r1", seq);
  state(kR2, "r2", 12);
  EXPECT_EQ(last(), "STOP 0.048 no_history");
  EXPECT_EQ(svc.counters().dropped_states, 2u);
  state(kR2, "r2", 13);
  EXPECT_EQ(last(), "GO 0.052000000000000005");  // 13 * 0.004, to the last bit
}

TEST_F(ServiceProtocol, ARobotThatReconnectsResumesAfterReset) {
  run_to_go();
  svc.on_close(kR2, "", now);
  ASSERT_TRUE(svc.stopped());
  cycle(2);  // r2's state goes to a new connection (2 was closed): it binds afresh
  EXPECT_EQ(last(), "STOP 0.008 latched disconnect");
  line(kR2, "RESET");
  cycle(3);
  EXPECT_EQ(last(), "STOP 0.012 no_history");
  cycle(4);
  EXPECT_EQ(last(), "GO 0.016");
}

TEST_F(ServiceProtocol, AFloodOfOneFaultIsCountedButBroadcastOnce) {
  run_to_go();
  for (int i = 0; i < 1000; ++i) line(kR1, "r1 garbage");
  EXPECT_EQ(sent(), 3u);  // no_history, GO, one STOP malformed
  EXPECT_EQ(svc.counters().fault_count(Fault::malformed), 1000u);
  EXPECT_EQ(svc.counters().suppressed_faults, 999u);
  EXPECT_EQ(svc.counters().lines, 1004u);
}

TEST_F(ServiceProtocol, TheTickPeriodIsAQuarterOfStaleAfter) {
  EXPECT_EQ(svc.tick_period(), std::chrono::duration_cast<Clock::duration>(5ms));
}

TEST(ServiceNumbers, AppendNumberIsShortestRoundTrip) {
  // A decision's time is the sensor's time to the last bit, in as few characters as possible.
  for (const double v : {0.0, 0.004, 1.0 / 3.0, 1e-300, 123456.789, -2.5}) {
    std::string s;
    append_number(s, v);
    double back = 0.0;
    std::from_chars(s.data(), s.data() + s.size(), back);
    EXPECT_EQ(back, v) << s;
  }
  std::string s;
  append_number(s, 0.004);
  EXPECT_EQ(s, "0.004");
  s.clear();
  append_number(s, std::nan(""));
  EXPECT_EQ(s, "nan");
}

}  // namespace
}  // namespace capwatch::service
