// The paper's set-up end to end on the default cell: a `capwatch watchdog` server and two
// `capwatch stream` clients (one per robot) over loopback, on the shipped trajectories. A safe
// motion gives only GO, a colliding one gives STOP at least t_r before the contact (and on the same
// cycle as `capwatch replay`), a robot that drops out and rejoins with RESET resumes, and the
// commands reject bad input with exit 2. Streams run at 1000 rows/s (sensor times stay the file's)
// so that the whole file stays fast; staleness is relaxed because it is not under test here.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <unistd.h>

#include "capwatch/backends/all.hpp"
#include "capwatch/backends/exact.hpp"
#include "capwatch/service/cell_evaluator.hpp"
#include "cli.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/watchdog/ground_truth.hpp"
#include "capwatch/watchdog/replay.hpp"
#include "capwatch/service/stream_client.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/testing/temp_dir.hpp"
#include "service_test_support.hpp"

namespace capwatch::service {
namespace {

namespace fs = std::filesystem;
using svctest::LineClient;
using svctest::ServerThread;
using namespace std::chrono_literals;

const std::string kCell = std::string(CAPWATCH_SOURCE_DIR) + "/data/cells/two_irb120.ini";
std::string trajectory(const std::string& name) {
  return std::string(CAPWATCH_SOURCE_DIR) + "/data/trajectories/" + name;
}

struct CliRun {
  int rc = -1;
  std::string out, err;
};

CliRun cli_run(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  CliRun r;
  r.rc = cli::run(args, {out, err});
  r.out = out.str();
  r.err = err.str();
  return r;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// A shared start for the clients, a little in the future so that both threads are running.
std::string start_in(double seconds) {
  const double now_s =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  return format_double(now_s + seconds);
}

std::vector<std::string> stream_args(std::uint16_t port, const std::string& file,
                                     const std::string& robot, const std::string& start_at,
                                     const std::string& rate_hz = "1000") {
  return {"stream",  "--trajectory", file,     "--connect", std::to_string(port),
          "--robot", robot,          "--rate", rate_hz,     "--start-at",
          start_at};
}

// Both robots' clients on `file`, each in its own thread, from one shared start.
std::pair<CliRun, CliRun> stream_both(std::uint16_t port, const std::string& file,
                                      const std::string& rate_hz = "1000") {
  const std::string start = start_in(0.3);
  CliRun r1;
  std::thread t1([&] { r1 = cli_run(stream_args(port, file, "r1", start, rate_hz)); });
  CliRun r2 = cli_run(stream_args(port, file, "r2", start, rate_hz));
  t1.join();
  return {r1, r2};
}

double time_of(const std::string& decision) {
  std::istringstream in(decision);
  std::string word;
  double t = 0.0;
  in >> word >> t;
  return t;
}

class ServiceCell : public ::testing::Test {
 protected:
  ServiceCell()
      : cell(std::make_shared<const kinematics::Cell>(kinematics::Cell::load(kCell))),
        pairs(kinematics::inter_robot_pairs(*cell, kinematics::load_candidates(*cell, ""))),
        registry(make_registry()) {
    options.backend = "exact";
    // Neither staleness nor the queue bound is under test: a loaded machine must not trip them.
    server_options.service.stale_after_s = 5.0;
    server_options.service.max_pending_states = 1 << 14;
  }
  std::shared_ptr<const kinematics::Cell> cell;
  std::vector<PairIndex> pairs;
  Registry registry;
  ReplayOptions options;
  ServerOptions server_options;
};

// The one runtime: every shipped trajectory through `replay` and through the service's evaluator
// (the state machine's view of the cell) gives the same verdict sequence, cycle by cycle, for
// every criterion, skip policy and the paper solver as well as exact.
TEST_F(ServiceCell, ReplayAndTheServiceEvaluatorDecideIdenticallyOnEveryShippedTrajectory) {
  std::size_t compared = 0;
  for (const char* name : {"collide_s5.csv", "collide_s18.csv", "collide_fast_s5.csv",
                           "safe_s6.csv", "safe_s14.csv"}) {
    const Trajectory traj = read_trajectory_any(trajectory(name));
    for (const char* backend : {"exact", "paper"}) {
      for (const Criterion c : {Criterion::paper, Criterion::bound}) {
        for (const SkipPolicy p : {SkipPolicy::previous, SkipPolicy::stop}) {
          ReplayOptions o = options;
          o.backend = backend;
          o.watchdog.criterion = c;
          o.watchdog.skip_policy = p;
          // The ground truth is not compared here: given as "no contact" so it is not computed.
          const ReplayResult r = replay(*cell, pairs, traj, o, registry,
                                        std::optional<std::optional<double>>(std::nullopt));
          CellEvaluator eval(cell, pairs, o, registry);
          const WatchdogVerdict first = eval.evaluate(traj.q_rad[0], traj.t_s[0]);
          EXPECT_EQ(first.reason, StopReason::no_history);
          ASSERT_EQ(r.cycles.size(), traj.t_s.size() - 1);
          for (std::size_t i = 1; i < traj.t_s.size(); ++i) {
            const WatchdogVerdict v = eval.evaluate(traj.q_rad[i], traj.t_s[i]);
            const WatchdogVerdict& w = r.cycles[i - 1].verdict;
            ASSERT_EQ(v.stop, w.stop) << name << " " << backend << " cycle " << i;
            ASSERT_EQ(v.reason, w.reason) << name << " cycle " << i;
            ASSERT_EQ(v.deciding_pair, w.deciding_pair) << name << " cycle " << i;
            ASSERT_TRUE(v.margin_m == w.margin_m || (std::isnan(v.margin_m) && std::isnan(w.margin_m)))
                << name << " cycle " << i;
            ++compared;
          }
        }
      }
    }
  }
  EXPECT_GT(compared, 50000u);
}

TEST_F(ServiceCell, ASafeTrajectoryGivesOnlyGo) {
  // After the first cycle, which has no previous one for eq. (4) and answers STOP no_history.
  CellEvaluator eval(cell, pairs, options, registry);
  ServerThread server(eval, server_options);
  const auto [r1, r2] = stream_both(server.port(), trajectory("safe_s6.csv"));
  ASSERT_EQ(r1.rc, 0) << r1.err;
  ASSERT_EQ(r2.rc, 0) << r2.err;
  EXPECT_EQ(r1.out, r2.out);  // every connection hears every decision
  const auto lines = lines_of(r2.out);
  ASSERT_GE(lines.size(), 1000u);  // a client that starts late skips the rows already due
  EXPECT_EQ(lines[0].rfind("STOP ", 0), 0u);
  EXPECT_NE(lines[0].find(" no_history"), std::string::npos) << lines[0];
  for (std::size_t i = 1; i < lines.size(); ++i) {
    ASSERT_EQ(lines[i].rfind("GO ", 0), 0u) << "line " << i << ": " << lines[i];
  }
  EXPECT_EQ(time_of(lines.back()), 6.0);  // up to the last row
}

TEST_F(ServiceCell, ACollidingTrajectoryStopsBeforeContactMinusResponseTime) {
  const std::string file = trajectory("collide_s5.csv");
  const Trajectory traj = read_trajectory_any(file);
  const std::optional<double> contact_t_s = first_contact_time(*cell, pairs, traj, 8);
  ASSERT_TRUE(contact_t_s.has_value());
  const ReplayResult replayed = replay(*cell, pairs, traj, options, registry, contact_t_s);

  CellEvaluator eval(cell, pairs, options, registry);
  ServerThread server(eval, server_options);
  const auto [r1, r2] = stream_both(server.port(), file);
  ASSERT_EQ(r1.rc, 0) << r1.err;
  ASSERT_EQ(r2.rc, 0) << r2.err;
  std::optional<std::string> first_stop;
  for (const std::string& l : lines_of(r1.out)) {
    if (l.rfind("STOP ", 0) == 0 && l.find(" no_history") == std::string::npos) {
      first_stop = l;
      break;
    }
  }
  ASSERT_TRUE(first_stop.has_value()) << r1.out.substr(0, 2000);
  const double stop_t_s = time_of(*first_stop);
  EXPECT_LE(stop_t_s, *contact_t_s - options.watchdog.response_time_s) << *first_stop;
  // The service decides what replay decides on the same cycle: it is the same watchdog.
  ASSERT_TRUE(replayed.summary.first_stop_t_s.has_value());
  EXPECT_EQ(stop_t_s, *replayed.summary.first_stop_t_s);
  EXPECT_NE(first_stop->find(" predicted_contact " + replayed.summary.first_stop_pair + " "),
            std::string::npos)
      << *first_stop;
  // Latched from there on.
  const auto lines = lines_of(r2.out);
  EXPECT_EQ(lines.back().rfind("STOP 6 latched predicted_contact", 0), 0u) << lines.back();
}

TEST_F(ServiceCell, ARobotThatDropsOutAndRejoinsWithResetResumes) {
  // r2 streams the first 300 rows and leaves (a disconnect: STOP); it comes back with --reset and
  // the same start, joins at the row then due, and GO resumes for both robots.
  const std::string file = trajectory("safe_s14.csv");
  Trajectory head = read_trajectory_any(file);
  head.t_s.resize(300);
  head.q_rad.resize(300);
  const fs::path head_file = fs::temp_directory_path() / "capwatch_service_head_s14.csv";
  write_trajectory_csv(head, head_file.string());

  CellEvaluator eval(cell, pairs, options, registry);
  ServerThread server(eval, server_options);
  const std::string start = start_in(0.3);
  CliRun r1;
  std::thread t1([&] { r1 = cli_run(stream_args(server.port(), file, "r1", start)); });
  const CliRun r2_first = cli_run(stream_args(server.port(), head_file.string(), "r2", start));
  auto rejoin = stream_args(server.port(), file, "r2", start);
  rejoin.push_back("--reset");
  const CliRun r2_again = cli_run(rejoin);
  t1.join();
  fs::remove(head_file);

  ASSERT_EQ(r1.rc, 0) << r1.err;
  ASSERT_EQ(r2_first.rc, 0) << r2_first.err;
  ASSERT_EQ(r2_again.rc, 0) << r2_again.err;
  const auto l1 = lines_of(r1.out);
  std::size_t disconnect = l1.size(), resumed = l1.size();
  for (std::size_t i = 0; i < l1.size(); ++i) {
    if (disconnect == l1.size() && l1[i].find(" disconnect r2 disconnected") != std::string::npos) {
      disconnect = i;
    }
    if (disconnect < i && resumed == l1.size() && l1[i].find(" no_history") != std::string::npos) {
      resumed = i;
    }
  }
  ASSERT_LT(disconnect, l1.size()) << r1.out.substr(0, 3000);
  ASSERT_LT(resumed, l1.size());
  for (std::size_t i = resumed + 1; i < l1.size(); ++i) {
    ASSERT_EQ(l1[i].rfind("GO ", 0), 0u) << "line " << i << ": " << l1[i];
  }
  EXPECT_GT(l1.size() - resumed, 100u);
  EXPECT_EQ(time_of(l1.back()), 6.0);
  EXPECT_EQ(lines_of(r2_again.out).back(), l1.back());
}

// A backend whose calls block while its gate is closed: a library call that never returns.
struct Gate {
  std::mutex m;
  std::condition_variable cv;
  bool open = false;
  int blocked_calls = 0;
  void release() {
    {
      std::lock_guard lock(m);
      open = true;
    }
    cv.notify_all();
  }
};

class BlockingBackend : public DistanceBackend {
 public:
  BlockingBackend(std::unique_ptr<DistanceBackend> inner, std::shared_ptr<Gate> gate)
      : inner_(std::move(inner)), gate_(std::move(gate)) {}
  std::string_view name() const override { return "blocking"; }
  BackendCapabilities capabilities() const override { return inner_->capabilities(); }
  DistanceResult do_distance(const Capsule& a, const Capsule& b) override {
    std::unique_lock lock(gate_->m);
    if (!gate_->open) ++gate_->blocked_calls;
    gate_->cv.wait(lock, [&] { return gate_->open; });
    lock.unlock();
    return inner_->distance(a, b);
  }
  std::unique_ptr<DistanceBackend> clone() const override {
    return std::make_unique<BlockingBackend>(inner_->clone(), gate_);
  }

 private:
  std::unique_ptr<DistanceBackend> inner_;
  std::shared_ptr<Gate> gate_;
};

TEST_F(ServiceCell, AnEvaluationThatNeverReturnsStillGivesStaleStopsAndTheServerShutsDown) {
  // The served evaluator (make_service_evaluator, as `capwatch watchdog` builds it) on a backend
  // whose calls block until released: the robots still hear STOP stale within the deadline, the
  // staleness timer still runs, later cycles are answered at once, and the server shuts down
  // while the call is still blocked. The reads' 5 s limits are hang guards, not speed checks.
  auto gate = std::make_shared<Gate>();
  Registry blocking;
  register_exact(blocking);  // the fallback
  blocking.add({"blocking", "test", "0", "exact behind a gate", false, "", ""}, [gate](const BackendOptions& o) {
    return std::make_unique<BlockingBackend>(make_registry().create("exact", o), gate);
  });
  ReplayOptions o = options;
  o.backend = "blocking";
  const std::shared_ptr<CycleEvaluator> eval = make_service_evaluator(cell, pairs, o, blocking);
  ServerOptions so = server_options;
  so.service.stale_after_s = 0.05;
  so.identify_within_s = 600.0;
  auto server = std::make_unique<ServerThread>(*eval, so);
  // On a failed assertion the gate opens before the server is joined: a failure, not a hang.
  const std::unique_ptr<Gate, void (*)(Gate*)> release_on_exit(gate.get(),
                                                               [](Gate* g) { g->release(); });
  LineClient r1(server->port()), r2(server->port());
  ASSERT_TRUE(server->await_connections(2));
  for (long seq = 0; seq < 2; ++seq) {
    r1.send(svctest::state_line("r1", seq));
    r2.send(svctest::state_line("r2", seq));
  }
  const auto stale = r1.read_until_containing(" stale cycle ", 10);
  ASSERT_TRUE(stale.has_value());
  EXPECT_NE(stale->find(": no verdict within 0.05 s (the evaluation is still running)"),
            std::string::npos)
      << *stale;
  EXPECT_EQ(r1.read_line()->rfind("STOP ", 0), 0u);  // that cycle: STOP latched stale
  {
    std::lock_guard lock(gate->m);
    EXPECT_GE(gate->blocked_calls, 1);  // the call really is stuck
  }
  // The next cycle is answered while the call still hangs (the robots' states come more than
  // stale_after after their last, so a silence fault may come first).
  r1.send(svctest::state_line("r1", 2));
  r2.send(svctest::state_line("r2", 2));
  EXPECT_TRUE(r1.read_until_containing("STOP 0.008 latched stale", 10).has_value());
  // Then silence from both robots: the server's own timer still catches it.
  const auto silent = r2.read_until_containing(": no state for ", 10);
  ASSERT_TRUE(silent.has_value());
  EXPECT_NE(silent->find(" stale r"), std::string::npos) << *silent;
  server->stop();  // returns although the backend call is still blocked
  gate->release();
  // Released, the worker finishes the old call and serves again (and is idle, so it is joined).
  const WatchdogVerdict after = eval->evaluate(std::vector<double>(12, 0.0), 1.0);
  EXPECT_TRUE(after.stop);  // the first verdict after the gap has no history
}

TEST_F(ServiceCell, InlineALateVerdictDiscardsTheQueuedInputSoAQueuedResetReleasesNothing) {
  // --evaluation inline (make_service_evaluator, as `capwatch watchdog` builds it) on a backend
  // whose calls block while its gate is closed. While one cycle's call holds the reading thread
  // longer than --stale-after, r1 sends RESET and both robots two more cycles, which queue in the
  // kernel. Read after the stall they would look fresh, and the RESET would release the latch on
  // states older than the deadline (the case that once sent GO). Instead: the late verdict is
  // STOP stale and latched, everything queued is discarded (no decision for those cycles, no GO),
  // and only a RESET sent after the stall, with fresh cycles, resumes. Timeouts are hang guards.
  auto gate = std::make_shared<Gate>();
  gate->open = true;
  Registry blocking;
  register_exact(blocking);
  blocking.add({"blocking", "test", "0", "exact behind a gate", false, "", ""}, [gate](const BackendOptions& o) {
    return std::make_unique<BlockingBackend>(make_registry().create("exact", o), gate);
  });
  ReplayOptions o = options;
  o.backend = "blocking";
  const std::shared_ptr<CycleEvaluator> eval =
      make_service_evaluator(cell, pairs, o, blocking, EvaluationThread::inline_);
  ServerOptions so = server_options;
  so.service.stale_after_s = 0.05;
  so.identify_within_s = 600.0;
  std::ostringstream log;
  so.log = &log;
  ServerThread server(*eval, so);
  const std::unique_ptr<Gate, void (*)(Gate*)> release_on_exit(gate.get(),
                                                               [](Gate* g) { g->release(); });
  LineClient r1(server.port()), r2(server.port());
  ASSERT_TRUE(server.await_connections(2));
  const auto cycle = [&](long seq) {
    r1.send(svctest::state_line("r1", seq));
    r2.send(svctest::state_line("r2", seq));
  };
  cycle(0);
  cycle(1);
  ASSERT_EQ(r1.read_until_prefix("GO ", 5), "GO 0.004");
  {
    std::lock_guard lock(gate->m);
    gate->open = false;
  }
  cycle(2);
  for (int i = 0; i < 500; ++i) {  // until the call is stuck on the reading thread
    {
      std::lock_guard lock(gate->m);
      if (gate->blocked_calls > 0) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  r1.send("RESET\n");
  cycle(3);
  cycle(4);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // past --stale-after
  gate->release();
  const auto late = r1.read_until_containing(" stale cycle 2: ", 5);
  ASSERT_TRUE(late.has_value());
  EXPECT_EQ(*late,
            "STOP 0.008 stale cycle 2: no verdict within 0.05 s (the verdict came later and is "
            "discarded)");
  EXPECT_EQ(r1.read_line(), "STOP 0.008 latched stale");
  // Nothing queued is served: no decision for cycles 3 and 4, no GO (only the staleness timer's
  // faults may come, the robots being silent now).
  for (auto l = r1.read_line(std::chrono::milliseconds(300)); l;
       l = r1.read_line(std::chrono::milliseconds(300))) {
    EXPECT_NE(l->rfind("GO ", 0), 0u) << *l;
    EXPECT_EQ(l->find(" latched "), std::string::npos) << *l;
    EXPECT_NE(l->find(" no state for "), std::string::npos) << *l;
  }
  const ServerStats stats = server.query([](WatchdogServer& s) { return s.stats(); });
  EXPECT_EQ(stats.input_discards, 1u);
  // RESET and four state lines at least (part may have been read with cycle 2's lines).
  EXPECT_GE(stats.discarded_bytes, 6u);
  // The robots' next states skip the discarded sequence numbers: a sequence fault. A RESET after
  // it and fresh, consecutive cycles resume.
  cycle(5);
  EXPECT_TRUE(r1.read_until_containing(" sequence r1: seq 5 after 2 ", 5).has_value());
  EXPECT_TRUE(r1.read_until_containing(" sequence r2: seq 5 after 2 ", 5).has_value());
  r1.send("RESET\n");
  // RESET counts states read after it: r2's next ones must not be read before it is.
  std::this_thread::sleep_for(std::chrono::milliseconds(10));
  for (long seq = 6; seq < 9; ++seq) cycle(seq);
  EXPECT_TRUE(r1.read_until_prefix("GO ", 20).has_value());
  server.stop();
  EXPECT_NE(log.str().find("{\"event\":\"input_discarded\",\"bytes\":"), std::string::npos);
}

// The fake evaluator, but one call sleeps for `delay_ms` (set from the test's thread).
class StallingFake : public svctest::FakeEvaluator {
 public:
  WatchdogVerdict evaluate(std::span<const double> q_rad, double t_s) override {
    const int ms = delay_ms.exchange(0);
    if (ms > 0) {
      stalled = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    }
    return FakeEvaluator::evaluate(q_rad, t_s);
  }
  std::atomic<int> delay_ms{0};
  std::atomic<bool> stalled{false};
};

TEST(ServiceInline, ConnectionsOpenedDuringALateVerdictDoNotPassForFreshInput) {
  // While a late inline verdict holds the reading thread, both robots' connections drop and they
  // reconnect (a new stream may start anywhere), and a third connection sends RESET. All of it
  // waits in the kernel (the listen backlog and the new sockets' queues) through the stall. Were
  // it accepted and read afterwards, the RESET would be timed before the states and all of them
  // as fresh: the latch released and GO on states far older than --stale-after. None of it may
  // count: no GO until a RESET and states sent after the stall.
  auto fake = std::make_shared<StallingFake>();
  InlineEvaluator eval(fake);
  ServerOptions so;
  so.service.stale_after_s = 0.05;
  so.identify_within_s = 600.0;
  ServerThread server(eval, so);
  auto r1 = std::make_unique<LineClient>(server.port());
  auto r2 = std::make_unique<LineClient>(server.port());
  ASSERT_TRUE(server.await_connections(2));
  r1->send(svctest::state_line("r1", 0));
  r2->send(svctest::state_line("r2", 0));
  r1->send(svctest::state_line("r1", 1));
  r2->send(svctest::state_line("r2", 1));
  ASSERT_TRUE(r1->read_until_prefix("GO 0.004", 5).has_value());
  fake->delay_ms = 400;
  r1->send(svctest::state_line("r1", 2));
  r2->send(svctest::state_line("r2", 2));
  for (int i = 0; i < 500 && !fake->stalled; ++i) std::this_thread::sleep_for(1ms);
  ASSERT_TRUE(fake->stalled);
  r1->close();
  r2->close();
  std::this_thread::sleep_for(5ms);
  LineClient m(server.port());
  m.send("RESET\n");
  std::this_thread::sleep_for(5ms);
  LineClient n1(server.port());
  n1.send(svctest::state_line("r1", 0) + svctest::state_line("r1", 1));
  std::this_thread::sleep_for(5ms);
  LineClient n2(server.port());
  n2.send(svctest::state_line("r2", 0) + svctest::state_line("r2", 1));
  const auto queued_at = std::chrono::steady_clock::now();
  for (auto l = m.read_line(600ms); l; l = m.read_line(300ms)) {
    EXPECT_NE(l->rfind("GO ", 0), 0u)
        << *l << " (on states queued "
        << std::chrono::duration<double>(std::chrono::steady_clock::now() - queued_at).count()
        << " s and more before)";
  }
  EXPECT_EQ(server.query([](WatchdogServer& s) { return s.stats().input_discards; }), 1u);
  // A RESET and states sent after the stall resume.
  m.send("RESET\n");
  std::this_thread::sleep_for(10ms);
  for (long seq = 2; seq < 5; ++seq) {
    n1.send(svctest::state_line("r1", seq));
    n2.send(svctest::state_line("r2", seq));
  }
  EXPECT_TRUE(m.read_until_prefix("GO ", 20).has_value());
}

TEST(ServiceWorkerEvaluator, EveryVerdictIsTheInnerEvaluatorsInOrder) {
  // WorkerEvaluator hands each cycle to its thread and the verdict back: whether the worker is
  // still going to sleep, asleep for a while or just done, every evaluate_within() answers what
  // the inner evaluator answers for those joints (the same fake run directly), in order, and the
  // inner evaluator runs once per call. The 5 s limit is a hang guard, not a speed check.
  auto inner = std::make_shared<svctest::FakeEvaluator>();
  WorkerEvaluator worker(inner);
  svctest::FakeEvaluator direct;
  constexpr int kCycles = 200;
  for (int i = 0; i < kCycles; ++i) {
    if (i % 4 == 3) std::this_thread::sleep_for(std::chrono::microseconds(200));
    std::vector<double> q(12, 0.0);
    q[0] = 0.05 * (i % 23);
    q[6] = 0.03 * (i % 17);
    const double t_s = 0.004 * i;
    const std::optional<WatchdogVerdict> got =
        worker.evaluate_within(q, t_s, std::chrono::seconds(5));
    const WatchdogVerdict want = direct.evaluate(q, t_s);
    ASSERT_TRUE(got.has_value()) << "cycle " << i;
    EXPECT_EQ(got->stop, want.stop) << "cycle " << i;
    EXPECT_EQ(got->reason, want.reason) << "cycle " << i;
    EXPECT_TRUE(got->distance_m == want.distance_m ||
                (std::isnan(got->distance_m) && std::isnan(want.distance_m)))
        << "cycle " << i;
  }
  EXPECT_EQ(inner->calls.size(), static_cast<std::size_t>(kCycles));
  EXPECT_EQ(inner->times.back(), 0.004 * (kCycles - 1));
}

TEST(ServiceCli, WatchdogAndTwoStreamsAsProcessesOverLoopback) {
  // The installed binary as the server (it exits after --max-cycles), the clients in-process.
  const fs::path dir = fs::temp_directory_path() / "capwatch_service_cli";
  fs::create_directories(dir);
  const std::string log = (dir / "log.jsonl").string(), report = (dir / "latency.json").string();
  const std::string cmd = "timeout 120 " + std::string(CAPWATCH_CLI) + " watchdog --cell " + kCell +
                          " --backend exact --listen 127.0.0.1:0 --stale-after 5 --max-cycles 751" +
                          " --log " + log + " --latency-report " + report;
  FILE* server = ::popen(cmd.c_str(), "r");
  ASSERT_NE(server, nullptr);
  char first[256] = {};
  ASSERT_NE(std::fgets(first, sizeof first, server), nullptr);
  const std::string listening(first);
  ASSERT_EQ(listening.rfind("listening on 127.0.0.1:", 0), 0u) << listening;
  const auto port = static_cast<std::uint16_t>(std::stoi(listening.substr(23)));

  // 500 rows/s: the server's default queue (256 states) then absorbs half a second of one
  // client running late on a loaded machine.
  const auto [r1, r2] = stream_both(port, trajectory("collide_fast_s5.csv"), "500");
  std::string summary;
  for (char buf[512]; std::fgets(buf, sizeof buf, server) != nullptr;) summary += buf;
  const int status = ::pclose(server);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  ASSERT_EQ(r1.rc, 0) << r1.err;
  ASSERT_EQ(r2.rc, 0) << r2.err;
  EXPECT_EQ(summary.rfind("{\"cycles\":751,", 0), 0u) << summary;

  std::ifstream log_in(log);
  std::size_t cycles = 0;
  for (std::string l; std::getline(log_in, l);) {
    if (l.rfind("{\"event\":\"cycle\"", 0) == 0) ++cycles;
  }
  EXPECT_EQ(cycles, 751u);
  std::ifstream report_in(report);
  std::string latency;
  std::getline(report_in, latency);
  EXPECT_EQ(latency.rfind("{\"count\":751,\"p50_ns\":", 0), 0u) << latency;
  fs::remove_all(dir);
}

TEST(ServiceCli, BadInputExitsTwoNamingTheFlag) {
  const std::string safe = trajectory("safe_s6.csv");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases{
      {{"watchdog", "--cell", kCell, "--backend", "exact", "--listen", "127.0.0.1:99999"},
       "--listen"},
      {{"watchdog", "--cell", kCell, "--backend", "exact", "--listen", "0", "--criterion", "fast"},
       "--criterion"},
      {{"watchdog", "--cell", kCell, "--backend", "exact", "--listen", "0", "--stale-after", "0"},
       "--stale-after"},
      {{"watchdog", "--cell", kCell, "--backend", "exact", "--listen", "0", "--pairs", "some"},
       "--pairs"},
      {{"watchdog", "--cell", kCell, "--backend", "nope", "--listen", "0"}, "unknown backend"},
      {{"watchdog", "--cell", kCell, "--backend", "exact", "--listen", "0", "--evaluation", "fast"},
       "--evaluation"},
      {{"watchdog", "--cell", kCell, "--backend", "exact", "--listen", "0",
        "--realtime-priority", "99"},
       "--realtime-priority"},
      {{"watchdog", "--cell", kCell, "--backend", "exact", "--listen", "0",
        "--realtime-priority", "1.5"},
       "--realtime-priority"},
      {{"watchdog", "--cell", "missing.ini", "--backend", "exact", "--listen", "0"}, "missing.ini"},
      {{"stream", "--trajectory", safe, "--connect", "1", "--robot", "r9"}, "--robot"},
      {{"stream", "--trajectory", safe, "--connect", "nowhere:1", "--robot", "r1"}, "--connect"},
      {{"stream", "--trajectory", safe, "--connect", "1", "--robot", "r1", "--rate", "nan"},
       "--rate"},
      {{"stream", "--trajectory", "missing.csv", "--connect", "1", "--robot", "r1"}, "missing.csv"},
      // Port 0 is a free port for --listen only; a schedule already over would send nothing.
      {{"stream", "--trajectory", safe, "--connect", "0", "--robot", "r1"},
       "--connect: port 0 cannot be connected to"},
      {{"stream", "--trajectory", safe, "--connect", "1", "--robot", "r1", "--start-at",
        std::to_string(static_cast<long long>(std::time(nullptr)) - 1000)},
       "--start-at: the schedule ended"},
  };
  for (const auto& [args, needle] : cases) {
    const CliRun r = cli_run(args);
    EXPECT_EQ(r.rc, 2) << args[0] << " " << needle << ": " << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
}

TEST(ServiceCli, ALogThatWouldBlockIsRefusedBeforeListeningAndDevNullIsAnOutput) {
  // Proves --log and --latency-report onto a FIFO that no process reads, or a folder, are exit 2
  // naming the flag before the service listens: the open of such a FIFO blocked for ever (no
  // "listening" line). /dev/null stays an output (scripts/soak.sh logs there), and so does a FIFO
  // that a process reads. The FIFO is left as it was.
  testing::TempDir dir;
  const std::string fifo = dir.path("log.fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  for (const char* flag : {"--log", "--latency-report"}) {
    for (const auto& [path, why] :
         {std::pair<std::string, std::string>{fifo, "is a FIFO that no process reads"},
          {dir.path(""), "is a directory, not a file"}}) {
      const CliRun r = cli_run({"watchdog", "--cell", kCell, "--backend", "exact", "--listen", "0",
                                flag, path, "--max-cycles", "1"});
      EXPECT_EQ(r.rc, 2) << flag << " " << path << ": " << r.err;
      EXPECT_EQ(r.err.find("capwatch watchdog: " + path + ": " + flag + ": " + why), 0u) << r.err;
      EXPECT_EQ(r.out, "") << r.out;  // never listened
    }
  }
  EXPECT_TRUE(std::filesystem::is_fifo(fifo));
  // A FIFO with a reader (held open here, non-blocking) and /dev/null pass the check.
  const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(reader, 0);
  for (const std::string& path : {fifo, std::string("/dev/null")}) {
    const InputRecord record;
    EXPECT_NO_THROW(check_stream_output_path(path, "--log")) << path;
  }
  ::close(reader);
}

TEST(ServiceCli, ARealtimePriorityTheSystemRefusesIsRefusedWithExitTwo) {
  // As an unprivileged user (no CAP_SYS_NICE, rtprio limit 0) SCHED_FIFO is refused: the server
  // says so in one line naming the flag and exits 2 rather than run without it. Needs root, to
  // become that user, and util-linux's setpriv.
  if (::geteuid() != 0 || std::system("command -v setpriv >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "needs root and setpriv to run the server as an unprivileged user";
  }
  const std::string cmd = "setpriv --reuid=65534 --regid=65534 --clear-groups " +
                          std::string(CAPWATCH_CLI) + " watchdog --cell " + kCell +
                          " --backend exact --listen 127.0.0.1:0 --realtime-priority 50 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  for (char buf[512]; std::fgets(buf, sizeof buf, p) != nullptr;) out += buf;
  const int status = ::pclose(p);
  if (out.find("Permission denied") != std::string::npos && out.find("SCHED_FIFO") == std::string::npos) {
    GTEST_SKIP() << "the unprivileged user cannot read the build: " << out;
  }
  ASSERT_TRUE(WIFEXITED(status)) << out;
  EXPECT_EQ(WEXITSTATUS(status), 2) << out;
  EXPECT_EQ(out.rfind("capwatch watchdog: --realtime-priority: cannot run under SCHED_FIFO at "
                      "priority 50: ",
                      0),
            0u)
      << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
}

// What `capwatch watchdog` with these flags (after --cell) prints on stderr in a run of one
// complete cycle (--max-cycles 1: both robots stream collide_fast_s5.csv until it ends).
std::string one_cycle_stderr(const std::string& flags) {
  const fs::path err =
      fs::temp_directory_path() / ("capwatch_service_stderr_" + std::to_string(::getpid()) + ".txt");
  const std::string cmd = "timeout 60 " + std::string(CAPWATCH_CLI) + " watchdog --cell " + kCell +
                          flags + " --listen 127.0.0.1:0 --max-cycles 1 2>" + err.string();
  FILE* server = ::popen(cmd.c_str(), "r");
  EXPECT_NE(server, nullptr);
  if (server == nullptr) return {};
  char first[256] = {};
  const bool listening = std::fgets(first, sizeof first, server) != nullptr &&
                         std::string(first).rfind("listening on 127.0.0.1:", 0) == 0;
  EXPECT_TRUE(listening) << first;
  if (listening) {
    const auto port = static_cast<std::uint16_t>(std::stoi(std::string(first).substr(23)));
    const auto [r1, r2] = stream_both(port, trajectory("collide_fast_s5.csv"), "500");
    (void)r1;
    (void)r2;
  }
  for (char buf[512]; std::fgets(buf, sizeof buf, server) != nullptr;) {
  }
  ::pclose(server);
  std::ifstream in(err);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  fs::remove(err);
  return text;
}

TEST(ServiceCli, ABackendWithAWatchdogCaveatIsNotedBeforeTheServiceListens) {
  // Proves the runtime says, on stderr when it starts, what a backend measured to call overlapping
  // capsules clear is (the paper's solver as written over-estimates some distances, claims.md
  // claim 3; FCL's and libccd's GJK missed overlaps, accuracy.md), and says nothing of exact.
  for (const std::string backend : {"paper", "fcl-gjk", "libccd", "exact"}) {
    const std::string text = one_cycle_stderr(" --backend " + backend);
    if (backend == "paper") {
      EXPECT_EQ(text.rfind("capwatch watchdog: note: backend paper: the paper's solver as "
                           "written: in its cases B and C it over-estimates some distances",
                           0),
                0u)
          << text;
    } else if (backend != "exact") {
      EXPECT_EQ(text.rfind("capwatch watchdog: note: backend " + backend + ": ", 0), 0u) << text;
      EXPECT_NE(text.find("capsules that overlap"), std::string::npos) << text;
    } else {
      EXPECT_EQ(text.find("note:"), std::string::npos) << text;
    }
  }
}

TEST(ServiceCli, ACandidateFileThatLeavesOutPairsThatCanTouchIsNotedBeforeTheServiceListens) {
  // Proves the service says, on stderr when it starts, that a candidate file joining the robots
  // only by a pair that can never touch leaves the 22 pairs that can unwatched (it ran without a
  // word, and never stopped): the note of replay and evaluate, before "listening on".
  const fs::path dir =
      fs::temp_directory_path() / ("capwatch_candidates_note_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / "one_pair.csv";
  std::ofstream(file) << "a,b\nr1.link1,r2.link1\n";
  const std::string text = one_cycle_stderr(" --candidates " + file.string() + " --backend exact");
  EXPECT_EQ(text.rfind("capwatch watchdog: note: the candidate file '", 0), 0u) << text;
  EXPECT_NE(text.find(" leaves out 22 pairs of two robots whose reach bounds meet"),
            std::string::npos)
      << text;
  fs::remove_all(dir);
}

TEST(ServiceCli, ALogReaderThatGoesAwayIsReportedAndTheServiceGoesOn) {
  // Proves the service outlives the reader of its --log FIFO: the reader closes once the service
  // listens, so the first decision's log line meets a pipe without a reader. SIGPIPE killed the
  // service there, with no line and no summary (the robots saw EOF after a GO); now the write
  // fails, stderr names the log, and the run ends normally after its cycle.
  testing::TempDir dir;
  const std::string fifo = dir.path("log.fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // The reader the check wants; close-on-exec, or the service would inherit it and never lose it.
  const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  ASSERT_GE(reader, 0);
  const std::string err = dir.path("stderr.txt");
  const std::string cmd = "timeout 60 " + std::string(CAPWATCH_CLI) + " watchdog --cell " + kCell +
                          " --backend exact --log " + fifo +
                          " --listen 127.0.0.1:0 --max-cycles 1 2>" + err;
  FILE* server = ::popen(cmd.c_str(), "r");
  ASSERT_NE(server, nullptr);
  char first[256] = {};
  const bool listening = std::fgets(first, sizeof first, server) != nullptr &&
                         std::string(first).rfind("listening on 127.0.0.1:", 0) == 0;
  ::close(reader);
  EXPECT_TRUE(listening) << first;
  if (listening) {
    const auto port = static_cast<std::uint16_t>(std::stoi(std::string(first).substr(23)));
    (void)stream_both(port, trajectory("collide_fast_s5.csv"), "500");
  }
  std::string rest;
  for (char buf[512]; std::fgets(buf, sizeof buf, server) != nullptr;) rest += buf;
  const int status = ::pclose(server);
  const std::string text = testing::slurp(err);
  EXPECT_FALSE(WIFSIGNALED(status)) << "killed by signal " << WTERMSIG(status) << "; " << text;
  EXPECT_NE(text.find("(--log): writing"), std::string::npos) << text << "|stdout: " << rest;
  EXPECT_NE(text.find("the service goes on"), std::string::npos) << text;
}

TEST(ServiceCli, StreamToAPortWithNoServerExitsOne) {
  // A port that was free a moment ago: bound, read back, released.
  boost::asio::io_context io;
  boost::asio::ip::tcp::acceptor probe(io, {boost::asio::ip::make_address("127.0.0.1"), 0});
  const std::uint16_t port = probe.local_endpoint().port();
  probe.close();
  const CliRun r = cli_run({"stream", "--trajectory", trajectory("safe_s6.csv"), "--connect",
                            std::to_string(port), "--robot", "r1"});
  EXPECT_EQ(r.rc, 1);
  // Said as the failure it is (it was reported as an internal error).
  EXPECT_EQ(r.err.find("capwatch stream: cannot connect to 127.0.0.1:" + std::to_string(port)), 0u)
      << r.err;
}

}  // namespace
}  // namespace capwatch::service

namespace capwatch::service {
namespace {

TEST(ServiceEightRobots, EveryRobotOfTheRingGetsTheCellsVerdicts) {
  // The service on the generated ring of eight IRB 120 (data/cells/irb120_ring8.ini, its
  // cross-robot candidates): eight `capwatch stream` clients, one per robot, on a generated
  // trajectory of the cell. Every client hears the same decisions, the first is STOP no_history,
  // every later one is a verdict (GO, or STOP with a reason) at the file's sample times, and the
  // service decides what `replay` decides on the same cycle.
  const std::string cell_path = std::string(CAPWATCH_SOURCE_DIR) + "/data/cells/irb120_ring8.ini";
  const std::string candidates =
      std::string(CAPWATCH_SOURCE_DIR) + "/data/cells/irb120_ring8.candidates.csv";
  const auto cell = std::make_shared<const kinematics::Cell>(kinematics::Cell::load(cell_path));
  ASSERT_EQ(cell->robots().size(), 8u);
  const std::vector<PairIndex> pairs =
      kinematics::inter_robot_pairs(*cell, kinematics::load_candidates(*cell, candidates));
  const capwatch::testing::TempDir dir;
  const std::string traj_path = dir.path("ring8.csv");
  const CliRun gen = cli_run({"trajectory", "--cell", cell_path, "--candidates", candidates,
                              "--duration", "1", "--seed", "3", "--out", traj_path});
  ASSERT_EQ(gen.rc, 0) << gen.err;
  const Trajectory traj = read_trajectory_any(traj_path);
  ASSERT_EQ(traj.robot_names.size(), 8u);

  ReplayOptions options;
  options.backend = "exact";
  const Registry registry = make_registry();
  const ReplayResult replayed = replay(*cell, pairs, traj, options, registry,
                                       std::optional<std::optional<double>>(std::nullopt));
  ServerOptions server_options;
  server_options.service.stale_after_s = 5.0;
  server_options.service.max_pending_states = 1 << 14;
  CellEvaluator eval(cell, pairs, options, registry);
  ServerThread server(eval, server_options);
  const std::string start = start_in(0.5);
  std::vector<CliRun> runs(8);
  std::vector<std::thread> threads;
  for (std::size_t r = 0; r < 8; ++r) {
    threads.emplace_back([&, r] {
      runs[r] = cli_run(stream_args(server.port(), traj_path, "r" + std::to_string(r + 1), start));
    });
  }
  for (std::thread& t : threads) t.join();
  for (std::size_t r = 0; r < 8; ++r) {
    ASSERT_EQ(runs[r].rc, 0) << "r" << r + 1 << ": " << runs[r].err;
    EXPECT_EQ(runs[r].out, runs[0].out) << "r" << r + 1;
  }
  const auto lines = lines_of(runs[0].out);
  ASSERT_GE(lines.size(), 100u);
  EXPECT_EQ(lines[0].rfind("STOP ", 0), 0u) << lines[0];
  EXPECT_NE(lines[0].find(" no_history"), std::string::npos) << lines[0];
  std::size_t verdicts = 0;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    ASSERT_TRUE(lines[i].rfind("GO ", 0) == 0 || lines[i].rfind("STOP ", 0) == 0) << lines[i];
    ++verdicts;
  }
  EXPECT_GT(verdicts, 0u);
  // The first stop (if any) is replay's.
  std::optional<double> first_stop;
  for (std::size_t i = 1; i < lines.size() && !first_stop; ++i) {
    if (lines[i].rfind("STOP ", 0) == 0) first_stop = time_of(lines[i]);
  }
  EXPECT_EQ(first_stop.has_value(), replayed.summary.first_stop_t_s.has_value());
  if (first_stop && replayed.summary.first_stop_t_s) {
    EXPECT_EQ(*first_stop, *replayed.summary.first_stop_t_s);
  }
}

}  // namespace
}  // namespace capwatch::service
