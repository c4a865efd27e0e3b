// The watchdog service over real loopback sockets (an in-process server on an ephemeral port, a
// scripted evaluator): decisions reach every connection, each fault of the input stream arrives as
// STOP with its reason, a flood leaves the buffers bounded and the server answering, and latency is
// recorded per cycle. Every read has a deadline and every loop a count.
#include <gtest/gtest.h>

#include <algorithm>
#include <mutex>
#include <random>
#include <sched.h>
#include <sstream>
#include <thread>

#include "capwatch/core/error.hpp"
#include "service_test_support.hpp"

namespace capwatch::service {
namespace {

using namespace std::chrono_literals;
using svctest::FakeEvaluator;
using svctest::LineClient;
using svctest::ServerThread;
using svctest::state_line;

// Staleness is not under test unless a test says so: a loaded machine must not fail it.
// Nor is the identification deadline: the tests' monitors listen without saying MONITOR.
ServerOptions relaxed() {
  ServerOptions o;
  o.service.stale_after_s = 5.0;
  o.identify_within_s = 600.0;
  return o;
}

// r1 and r2 connected, through the startup cycle (no_history) to a GO seen by `watcher`.
void run_to_go(LineClient& r1, LineClient& r2, LineClient& watcher) {
  r1.send(state_line("r1", 0));
  r2.send(state_line("r2", 0));
  ASSERT_EQ(watcher.read_line(), "STOP 0 no_history");
  r1.send(state_line("r1", 1));
  r2.send(state_line("r2", 1));
  ASSERT_EQ(watcher.read_line(), "GO 0.004");
}

TEST(ServiceServer, EveryConnectionGetsEveryDecision) {
  // The robots and a monitor that never sends: the decision goes to all three.
  FakeEvaluator eval;
  ServerThread server(eval, relaxed());
  LineClient r1(server.port()), r2(server.port()), monitor(server.port());
  ASSERT_TRUE(server.await_connections(3));
  run_to_go(r1, r2, monitor);
  for (LineClient* c : {&r1, &r2}) {
    EXPECT_EQ(c->read_line(), "STOP 0 no_history");
    EXPECT_EQ(c->read_line(), "GO 0.004");
  }
  r1.send(state_line("r1", 2, 0.7));
  r2.send(state_line("r2", 2, 0.7));
  EXPECT_EQ(monitor.read_line(),
            "STOP 0.008 predicted_contact r1.link1-r2.link1 "
            "margin=-0.3999999999999999 distance=-0.3999999999999999");
}

TEST(ServiceServer, ALogThatCannotBeWrittenIsReportedAtItsFirstLineAndTheServiceGoesOn) {
  // Proves the owner hears of a log that cannot be written at the first line that fails, once,
  // while the decisions go on: a full disk or /dev/full lost the log until exit without a word.
  std::ostringstream log;
  log.setstate(std::ios::badbit);  // every write fails, as on /dev/full
  std::mutex mutex;
  std::vector<std::string> failures;
  ServerOptions o = relaxed();
  o.log = &log;
  o.on_log_failure = [&](const std::string& what) {
    const std::lock_guard<std::mutex> lock(mutex);
    failures.push_back(what);
  };
  FakeEvaluator eval;
  ServerThread server(eval, o);
  LineClient r1(server.port()), r2(server.port()), monitor(server.port());
  ASSERT_TRUE(server.await_connections(3));
  run_to_go(r1, r2, monitor);
  r1.send(state_line("r1", 2));
  r2.send(state_line("r2", 2));
  EXPECT_EQ(monitor.read_line(), "GO 0.008");
  const std::lock_guard<std::mutex> lock(mutex);
  ASSERT_EQ(failures.size(), 1u);
  // The first line the server logs (here the reset of its start) names the event or the cycle.
  EXPECT_TRUE(failures[0] == "a reset event" || failures[0].rfind("cycle ", 0) == 0)
      << failures[0];
}

TEST(ServiceServer, StatesSplitAcrossReadsAndSeveralPerReadAreCutIntoLines) {
  FakeEvaluator eval;
  ServerThread server(eval, relaxed());
  LineClient r1(server.port()), r2(server.port());
  ASSERT_TRUE(server.await_connections(2));
  const std::string a = state_line("r1", 0) + state_line("r1", 1);
  r1.send(a.substr(0, 7));
  std::this_thread::sleep_for(20ms);  // a separate read, most likely; correct either way
  r1.send(a.substr(7));
  r2.send(state_line("r2", 0) + state_line("r2", 1));
  EXPECT_EQ(r2.read_line(), "STOP 0 no_history");
  EXPECT_EQ(r2.read_line(), "GO 0.004");
}

// Each fault, sent over the wire to a running server, reaches a monitor as STOP with its reason.
struct WireFault {
  const char* name;
  const char* reason;
  void (*inject)(LineClient& r1, LineClient& r2, std::uint16_t port);
};

const WireFault kWireFaults[] = {
    {"malformed", "malformed",
     [](LineClient& r1, LineClient&, std::uint16_t) { r1.send("r1 2 0.008 0 0\n"); }},
    {"unknown_robot", "unknown_robot",
     [](LineClient&, LineClient&, std::uint16_t port) {
       LineClient other(port);
       other.send(state_line("r7", 2));
       other.read_line(2s);  // keep the connection until the server has read the line
     }},
    {"robot_conflict", "robot_conflict",
     [](LineClient&, LineClient&, std::uint16_t port) {
       LineClient other(port);
       other.send(state_line("r2", 2));
       other.read_line(2s);
     }},
    {"nan_joint", "bad_joint",
     [](LineClient& r1, LineClient&, std::uint16_t) { r1.send("r1 2 0.008 0 nan 0 0 0 0\n"); }},
    {"infinite_joint", "bad_joint",
     [](LineClient& r1, LineClient&, std::uint16_t) { r1.send("r1 2 0.008 0 0 -inf 0 0 0\n"); }},
    {"out_of_limit_joint", "bad_joint",
     [](LineClient&, LineClient& r2, std::uint16_t) { r2.send(state_line("r2", 2, 3.0)); }},
    {"sequence_skips", "sequence",
     [](LineClient& r1, LineClient&, std::uint16_t) { r1.send(state_line("r1", 4)); }},
    {"sequence_backwards", "sequence",
     [](LineClient& r1, LineClient&, std::uint16_t) { r1.send(state_line("r1", 0)); }},
    {"time_backwards", "time",
     [](LineClient& r1, LineClient&, std::uint16_t) { r1.send("r1 2 0.001 0 0 0 0 0 0\n"); }},
    {"oversized", "oversized",
     [](LineClient& r1, LineClient&, std::uint16_t) { r1.send(std::string(5000, '7') + "\n"); }},
    {"disconnect", "disconnect", [](LineClient&, LineClient& r2, std::uint16_t) { r2.close(); }},
};

class ServiceServerFault : public ::testing::TestWithParam<WireFault> {};

TEST_P(ServiceServerFault, StopsWithItsReasonAndKeepsServing) {
  FakeEvaluator eval;
  ServerThread server(eval, relaxed());
  LineClient r1(server.port()), r2(server.port()), monitor(server.port());
  ASSERT_TRUE(server.await_connections(3));
  run_to_go(r1, r2, monitor);
  GetParam().inject(r1, r2, server.port());
  const auto line = monitor.read_until_prefix("STOP", 10);
  ASSERT_TRUE(line.has_value());
  EXPECT_EQ(line->rfind(std::string("STOP 0.004 ") + GetParam().reason + " ", 0), 0u) << *line;
  EXPECT_TRUE(server.query([](WatchdogServer& s) { return s.stopped(); }));
  // Still serving: a new connection is accepted and answered.
  LineClient late(server.port());
  late.send("RESET\n");
  late.send(state_line("r9", 0));
  EXPECT_TRUE(late.read_until_prefix("STOP", 10).has_value());
}

INSTANTIATE_TEST_SUITE_P(EveryFault, ServiceServerFault, ::testing::ValuesIn(kWireFaults),
                         [](const auto& p) { return std::string(p.param.name); });

TEST(ServiceServer, ASilentRobotIsCaughtByTheServerClock) {
  // No line arrives, so only the server's own timer can notice: within the generous 2 s bound.
  FakeEvaluator eval;
  ServerOptions o = relaxed();
  o.service.stale_after_s = 0.05;
  ServerThread server(eval, o);
  LineClient r1(server.port()), r2(server.port()), monitor(server.port());
  ASSERT_TRUE(server.await_connections(3));
  run_to_go(r1, r2, monitor);
  const auto t0 = std::chrono::steady_clock::now();
  const auto line = monitor.read_until_prefix("STOP", 10, 2s);
  ASSERT_TRUE(line.has_value());
  EXPECT_EQ(line->rfind("STOP 0.004 stale r", 0), 0u) << *line;
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 40ms);  // not before the limit (timer slack)
}

TEST(ServiceServer, AFloodOfOversizedAndGarbageLinesLeavesBuffersBoundedAndTheServerAnswering) {
  FakeEvaluator eval;
  ServerOptions o = relaxed();
  ServerThread server(eval, o);
  LineClient r1(server.port()), r2(server.port()), monitor(server.port());
  ASSERT_TRUE(server.await_connections(3));
  run_to_go(r1, r2, monitor);

  // 4 MiB without a newline, then 20,000 lines of garbage (half printable, half random bytes),
  // from a client that never reads what the server sends back.
  LineClient attacker(server.port());
  const std::string blob(1 << 20, 'x');
  for (int i = 0; i < 4; ++i) attacker.send(blob);
  attacker.send("\n");
  std::mt19937 rng(7);
  std::string garbage;
  for (int i = 0; i < 20000; ++i) {
    if (i % 2 == 0) {
      garbage += "garbage " + std::to_string(i) + "\n";
    } else {
      for (int k = 0; k < 40; ++k) {
        char c = static_cast<char>(rng() % 256);
        garbage += c == '\n' ? '?' : c;
      }
      garbage += '\n';
    }
  }
  attacker.send(garbage);
  std::uint64_t sent_bytes = 4 * blob.size() + 1 + garbage.size();
  for (long seq = 0; seq <= 1; ++seq) {
    sent_bytes += state_line("r1", seq).size() + state_line("r2", seq).size();  // run_to_go
  }

  // Wait (bounded) until the server has read it all.
  bool drained = false;
  for (int i = 0; i < 500 && !drained; ++i) {
    drained =
        server.query([](WatchdogServer& s) { return s.stats().bytes_received; }) >= sent_bytes;
    if (!drained) std::this_thread::sleep_for(10ms);
  }
  ASSERT_TRUE(drained);
  const auto [counters, stats] =
      server.query([](WatchdogServer& s) { return std::make_pair(s.counters(), s.stats()); });
  EXPECT_EQ(counters.fault_count(Fault::oversized), 1u);  // one line, discarded to its newline
  EXPECT_EQ(counters.fault_count(Fault::unknown_robot), 20000u);
  EXPECT_EQ(counters.suppressed_faults, 19999u);  // broadcast once per kind and connection
  EXPECT_LE(stats.input_high_water_bytes, o.max_line_bytes);
  EXPECT_LE(stats.output_high_water_bytes, o.max_output_bytes);

  // The monitor heard the first of each, and the robots can be reset and get GO again.
  EXPECT_TRUE(monitor.read_until_prefix("STOP 0.004 oversized", 5).has_value());
  EXPECT_TRUE(monitor.read_until_prefix("STOP 0.004 unknown_robot", 5).has_value());
  r1.send("RESET\n");
  std::this_thread::sleep_for(5ms);
  for (long seq = 2; seq <= 4; ++seq) {
    r1.send(state_line("r1", seq));
    r2.send(state_line("r2", seq));
  }
  EXPECT_TRUE(monitor.read_until_prefix("GO ", 10).has_value());
}

// Waits (up to 5 s) until the server has read n bytes: a line is handled in the read that
// delivers it, so the lines in those bytes have been handled.
bool await_bytes(ServerThread& server, std::uint64_t n) {
  for (int i = 0; i < 500; ++i) {
    if (server.query([](WatchdogServer& s) { return s.stats().bytes_received; }) >= n) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

// True when the server has closed the connection: the read ends (EOF) before its deadline.
bool closed_by_server(LineClient& c) { return !c.read_line(5s).has_value(); }

TEST(ServiceServer, AConnectionThatDoesNotIdentifyIsClosedWithOneLineSayingWhy) {
  // An idle connection is closed after identify_within with one CLOSE line; a robot (a state line)
  // and a monitor (MONITOR) that identified stay.
  FakeEvaluator eval;
  ServerOptions o = relaxed();
  o.service.stale_after_s = 0.2;  // the timer that checks the deadline ticks every 50 ms
  o.identify_within_s = 0.3;
  ServerThread server(eval, o);
  LineClient robot(server.port()), monitor(server.port());
  ASSERT_TRUE(server.await_connections(2));
  robot.send(state_line("r1", 0));
  monitor.send("MONITOR\n");
  ASSERT_TRUE(await_bytes(server, state_line("r1", 0).size() + 8));
  LineClient idle(server.port());
  // (r1 goes stale meanwhile: that STOP reaches every connection, the idle one too)
  EXPECT_EQ(idle.read_until_prefix("CLOSE ", 10),
            "CLOSE unidentified no state line or MONITOR within 0.3 s");
  EXPECT_TRUE(closed_by_server(idle));
  const ServerStats stats = server.query([](WatchdogServer& s) { return s.stats(); });
  EXPECT_EQ(stats.unidentified, 1u);
  // The robot, silent since its one state, may be closed as silent (the next test) by now, but
  // never as unidentified; the monitor is never closed.
  const auto robot_close = robot.read_until_prefix("CLOSE ", 1);
  if (robot_close) {
    EXPECT_EQ(*robot_close, "CLOSE silent no state for longer than 0.3 s");
  }
  EXPECT_FALSE(monitor.read_until_prefix("CLOSE ", 1).has_value());
  EXPECT_GE(server.query([](WatchdogServer& s) { return s.stats(); }).open_connections, 1u);
}

TEST(ServiceServer, TheIdentificationDeadlineIsKeptWhenStaleAfterIsLong) {
  // The staleness timer ticks every stale_after / 4, but at least every identify_within / 4: with
  // --stale-after 20 an idle connection was closed only at the first tick, 5 s after it came, not
  // after --identify-within 0.3 s. It must now be closed well before that tick (within 2.5 s:
  // half of it, eight times the deadline; a protocol deadline, not a speed).
  FakeEvaluator eval;
  ServerOptions o = relaxed();
  o.service.stale_after_s = 20.0;
  o.identify_within_s = 0.3;
  ServerThread server(eval, o);
  LineClient idle(server.port());
  EXPECT_EQ(idle.read_until_prefix("CLOSE ", 10, std::chrono::milliseconds(2500)),
            "CLOSE unidentified no state line or MONITOR within 0.3 s");
}

TEST(ServiceServer, AnAbsentRobotGetsAPlaceWhenIdleConnectionsFillTheServer) {
  // Four slots: r2 streams, three idle connections fill the rest. r1 returns: the oldest idle one
  // gives way with a CLOSE evicted line, and r1's states make cycles with r2's.
  FakeEvaluator eval;
  ServerOptions o = relaxed();
  o.max_connections = 4;
  ServerThread server(eval, o);
  LineClient r2(server.port());
  ASSERT_TRUE(server.await_connections(1));
  r2.send(state_line("r2", 0));
  ASSERT_TRUE(await_bytes(server, state_line("r2", 0).size()));  // r2 is bound
  LineClient idle1(server.port());
  ASSERT_TRUE(server.await_connections(2));
  LineClient idle2(server.port()), idle3(server.port());
  ASSERT_TRUE(server.await_connections(4));
  LineClient r1(server.port());
  EXPECT_EQ(idle1.read_line(),
            "CLOSE evicted the server is full and this connection has not identified; the slot "
            "is kept for r1");
  EXPECT_TRUE(closed_by_server(idle1));
  r1.send(state_line("r1", 0));
  EXPECT_EQ(r1.read_line(), "STOP 0 no_history");
  EXPECT_EQ(server.query([](WatchdogServer& s) { return s.stats().evicted; }), 1u);
}

TEST(ServiceServer, WhenTheServerIsFullAndEveryRobotConnectedANewOneIsRefusedWithOneLine) {
  // Three slots and two robots: one monitor fits, a second MONITOR is beyond the monitors' share
  // (the other slots are the robots'), and with both robots and the monitor in, a new connection
  // has no absent robot to stand for and is refused.
  FakeEvaluator eval;
  ServerOptions o = relaxed();
  o.max_connections = 3;
  ServerThread server(eval, o);
  LineClient m1(server.port()), m2(server.port());
  ASSERT_TRUE(server.await_connections(2));
  m1.send("MONITOR\n");
  ASSERT_TRUE(await_bytes(server, 8));  // m1 is a monitor before m2 says it
  m2.send("MONITOR\n");
  EXPECT_EQ(m2.read_line(),
            "CLOSE full 1 monitors at most, the other slots are kept for the robots");
  EXPECT_TRUE(closed_by_server(m2));
  LineClient r1(server.port()), r2(server.port());
  ASSERT_TRUE(server.await_connections(3));
  r1.send(state_line("r1", 0));
  r2.send(state_line("r2", 0));
  EXPECT_EQ(m1.read_line(), "STOP 0 no_history");  // both robots are bound
  LineClient late(server.port());
  EXPECT_EQ(late.read_line(), "CLOSE full 3 connections open and every robot is connected");
  EXPECT_TRUE(closed_by_server(late));
  const ServerStats stats = server.query([](WatchdogServer& s) { return s.stats(); });
  EXPECT_EQ(stats.refused, 1u);
  EXPECT_EQ(stats.monitors_refused, 1u);
  EXPECT_EQ(stats.open_connections, 3u);
}

TEST(ServiceServer, ATenMegabyteLineAndABinaryLineEachGiveOneShortPrintableLine) {
  // The line limit holds for any length, and echoed input is quoted_excerpt's: one short line of
  // printable ASCII whatever bytes came in.
  FakeEvaluator eval;
  ServerThread server(eval, relaxed());
  LineClient r1(server.port()), r2(server.port()), monitor(server.port());
  ASSERT_TRUE(server.await_connections(3));
  run_to_go(r1, r2, monitor);
  const auto printable_and_short = [](const std::string& line) {
    return line.size() < 400 && std::all_of(line.begin(), line.end(), [](char c) {
             return c >= 0x20 && c < 0x7f;
           });
  };
  {
    LineClient big(server.port());
    big.send(std::string(10 << 20, 'x') + "\n");
    const auto line = monitor.read_line();
    ASSERT_TRUE(line.has_value());
    EXPECT_EQ(line->rfind("STOP 0.004 oversized connection ", 0), 0u) << *line;
    EXPECT_NE(line->find(": line longer than 4096 bytes, discarded"), std::string::npos) << *line;
    EXPECT_TRUE(printable_and_short(*line)) << *line;
  }
  LineClient binary(server.port());
  std::string garbage;
  std::mt19937 rng(3);
  for (int k = 0; k < 3000; ++k) {
    const char c = static_cast<char>(rng() % 256);
    garbage += (c == '\n' || c == ' ' || c == '\t' || c == '\r') ? '\x01' : c;
  }
  binary.send(garbage + "\n");
  const auto line = monitor.read_until_prefix("STOP 0.004 unknown_robot", 5);
  ASSERT_TRUE(line.has_value());
  EXPECT_TRUE(printable_and_short(*line)) << *line;
  EXPECT_NE(line->find("... (3000 bytes) is not a robot of the cell"), std::string::npos) << *line;
}

TEST(ServiceServer, ARobotThatReconnectsResumesAfterReset) {
  FakeEvaluator eval;
  ServerThread server(eval, relaxed());
  auto r1 = std::make_unique<LineClient>(server.port());
  LineClient r2(server.port()), monitor(server.port());
  ASSERT_TRUE(server.await_connections(3));
  run_to_go(*r1, r2, monitor);
  r1->close();
  EXPECT_TRUE(monitor.read_until_prefix("STOP 0.004 disconnect r1 disconnected", 5).has_value());
  r1 = std::make_unique<LineClient>(server.port());
  ASSERT_TRUE(server.await_connections(3));
  r1->send("RESET\n");
  std::this_thread::sleep_for(5ms);      // the states below arrive after the RESET
  for (long seq = 2; seq <= 3; ++seq) {  // r2's stream goes on; r1's new one starts anywhere
    r1->send(state_line("r1", seq));
    r2.send(state_line("r2", seq));
  }
  EXPECT_EQ(monitor.read_until_prefix("STOP 0.008", 5), "STOP 0.008 no_history");
  EXPECT_EQ(monitor.read_line(), "GO 0.012");
}

TEST(ServiceServer, ASilentRobotConnectionIsClosedSoThatTheRobotCanRejoin) {
  // A robot whose peer went away without closing (a reboot: the socket stays open, nothing comes)
  // held its name: the reconnection got robot_conflict for every line until TCP gave up. After
  // identify_within of silence the server closes it with one line, and the robot rejoins with a
  // RESET and a fresh stream.
  FakeEvaluator eval;
  ServerOptions o = relaxed();
  o.service.stale_after_s = 0.2;  // the timer ticks every 50 ms
  o.identify_within_s = 0.3;
  ServerThread server(eval, o);
  LineClient r1(server.port()), r2(server.port()), monitor(server.port());
  ASSERT_TRUE(server.await_connections(3));
  monitor.send("MONITOR\n");
  run_to_go(r1, r2, monitor);
  // Both robots fall silent with their connections open: each is closed with one line, the
  // monitor (which never sends states) stays.
  for (LineClient* robot : {&r1, &r2}) {
    EXPECT_EQ(robot->read_until_prefix("CLOSE ", 10),
              "CLOSE silent no state for longer than 0.3 s");
    EXPECT_TRUE(closed_by_server(*robot));
  }
  LineClient again1(server.port()), again2(server.port());
  ASSERT_TRUE(server.await_connections(3));
  again1.send("RESET\n");
  std::this_thread::sleep_for(5ms);  // the states below arrive after the RESET
  for (long seq = 2; seq <= 3; ++seq) {
    again1.send(state_line("r1", seq));
    again2.send(state_line("r2", seq));
  }
  EXPECT_TRUE(monitor.read_until_prefix("GO 0.012", 10).has_value());
  EXPECT_EQ(server.query([](WatchdogServer& s) { return s.stats(); }).open_connections, 3u);
}

TEST(ServiceServer, RecordsTheLatencyOfEveryCycle) {
  FakeEvaluator eval;
  ServerThread server(eval, relaxed());
  LineClient r1(server.port()), r2(server.port());
  ASSERT_TRUE(server.await_connections(2));
  constexpr long kCycles = 200;
  for (long seq = 0; seq < kCycles; ++seq) {
    r1.send(state_line("r1", seq));
    r2.send(state_line("r2", seq));
    ASSERT_TRUE(r2.read_line().has_value());
  }
  const stats::Distribution s = server.query([](WatchdogServer& w) { return w.latency_ns(); });
  EXPECT_EQ(s.count, static_cast<std::size_t>(kCycles));
  EXPECT_GT(s.p50, 0.0);
  EXPECT_LE(s.p50, s.p99);
  EXPECT_LE(s.p99, s.max);
}

TEST(ServiceServer, TheLogHasOneJsonLinePerEvent) {
  // Every reset, cycle and fault is one JSON line, in order; a cycle's line carries its end-to-end
  // latency and the part of it the hand-off and evaluation took.
  FakeEvaluator eval;
  std::ostringstream log;
  ServerOptions o = relaxed();
  o.log = &log;
  {
    ServerThread server(eval, o);
    LineClient r1(server.port()), r2(server.port());
    ASSERT_TRUE(server.await_connections(2));
    run_to_go(r1, r2, r2);
    r1.send("r1 bad\n");
    EXPECT_TRUE(r2.read_until_prefix("STOP", 5).has_value());
  }  // joined: the log is complete
  std::istringstream in(log.str());
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  // Then the clients' disconnects as they go out of scope, before the server's shutdown.
  ASSERT_GE(lines.size(), 4u) << log.str();
  for (std::size_t i = 4; i < lines.size(); ++i) {
    EXPECT_NE(lines[i].find("\"reason\":\"disconnect\""), std::string::npos) << lines[i];
  }
  EXPECT_EQ(lines[0], "{\"event\":\"reset\",\"seq\":0,\"t\":0}");
  EXPECT_EQ(lines[1].rfind("{\"event\":\"cycle\",\"seq\":0,\"t\":0,\"decision\":\"STOP\","
                           "\"reason\":\"no_history\"",
                           0),
            0u)
      << lines[1];
  EXPECT_NE(lines[2].find("\"decision\":\"GO\""), std::string::npos) << lines[2];
  // The hand-off and evaluation are part of the end-to-end span: 0 <= evaluation <= latency.
  const auto field = [&](const std::string& l, const std::string& key) -> long long {
    const auto at = l.find("\"" + key + "\":");
    if (at == std::string::npos) return -1;
    return std::stoll(l.substr(at + key.size() + 3));
  };
  const long long latency_ns = field(lines[2], "latency_ns");
  const long long evaluation_ns = field(lines[2], "evaluation_ns");
  EXPECT_GE(evaluation_ns, 0) << lines[2];
  EXPECT_LE(evaluation_ns, latency_ns) << lines[2];
  EXPECT_EQ(lines[3],
            "{\"event\":\"fault\",\"t\":0.0040000000000000001,\"reason\":\"malformed\","
            "\"detail\":\"r1: expected 9 fields, got 2\"}");
}

TEST(ServiceEndpoint, ParsesHostPortAndDefaultsToLoopback) {
  EXPECT_EQ(parse_endpoint("7000", "--listen").address().to_string(), "127.0.0.1");
  EXPECT_EQ(parse_endpoint("7000", "--listen").port(), 7000);
  EXPECT_EQ(parse_endpoint("localhost:0", "--listen").address().to_string(), "127.0.0.1");
  EXPECT_EQ(parse_endpoint("::1:81", "--listen").address().to_string(), "::1");
  for (const char* bad : {"", "host:", "127.0.0.1:70000", "127.0.0.1:x", "example.org:80"}) {
    EXPECT_THROW(parse_endpoint(bad, "--listen"), InputError) << bad;
  }
}

}  // namespace
}  // namespace capwatch::service

namespace capwatch::service {
namespace {

TEST(ServiceRealtime, OnlyTheAnsweringThreadRunsUnderSchedFifo) {
  // use_realtime_scheduling (--realtime-priority) on a thread of the test's own (the test process
  // keeps its scheduler): that thread runs SCHED_FIFO at the priority, and a thread it starts
  // afterwards (as the evaluation worker and a guarded backend's worker process are) runs under
  // the default scheduler, so that one that spins cannot keep the answering thread from its
  // processor. Skipped where the system refuses SCHED_FIFO.
  int policy = -1, priority = -1, child_policy = -1;
  std::string refused;
  std::thread answering([&] {
    try {
      use_realtime_scheduling(10, "--realtime-priority");
    } catch (const InputError& e) {
      refused = e.what();
      return;
    }
    sched_param p{};
    policy = sched_getscheduler(0) & ~SCHED_RESET_ON_FORK;
    sched_getparam(0, &p);
    priority = p.sched_priority;
    std::thread started([&] { child_policy = sched_getscheduler(0); });
    started.join();
  });
  answering.join();
  if (!refused.empty()) GTEST_SKIP() << refused;
  EXPECT_EQ(policy, SCHED_FIFO);
  EXPECT_EQ(priority, 10);
  EXPECT_EQ(child_policy, SCHED_OTHER);
}

TEST(ServiceRealtime, APriorityOutsideOneToNinetyEightIsRefused) {
  // 99 is the kernel's own watchdog threads' level; 0 means no real-time scheduling at all and is
  // never passed here (the CLI's default).
  for (const int p : {0, 99, -3}) {
    EXPECT_THROW(use_realtime_scheduling(p, "--realtime-priority"), InputError) << p;
  }
}

}  // namespace
}  // namespace capwatch::service
