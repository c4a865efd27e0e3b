// The guarded mode (backends/guarded): a backend that aborts, faults, spins or throws fails that
// query within the time box, the next query goes to a fresh worker and is answered, and nothing is
// left behind (no child process, no descriptor); the registry guards exactly what GuardMode says;
// the real abort-prone libraries on their probed inputs give failed or the right answer; a watchdog
// cycle whose worker dies is STOP backend_failure; the CLI's pairs fails the bad row alone.
#include "capwatch/backends/all.hpp"
#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/guarded.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/io/pairs_csv.hpp"
#include "capwatch/core/watchdog.hpp"
#include "capwatch/testing/cli_run.hpp"
#include "capwatch/testing/temp_dir.hpp"

#include <Eigen/Core>
#include <gtest/gtest.h>

#include <dirent.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace capwatch {
namespace {

constexpr double kTestTimeout_s = 0.2;  // small: a spinning query costs this much

// Radii that make the fake backend misbehave; any other capsule gets the exact answer.
constexpr double kAbortRadius = 0.111;
constexpr double kSegvRadius = 0.222;
constexpr double kSpinRadius = 0.333;
constexpr double kThrowRadius = 0.444;

void misbehave(const Capsule& a) {
  if (a.radius_m == kAbortRadius) std::raise(SIGABRT);
  if (a.radius_m == kSegvRadius) {
    volatile int* volatile p = nullptr;
    *p = 1;
  }
  if (a.radius_m == kSpinRadius) {
    volatile unsigned long spins = 0;
    for (;;) spins = spins + 1;
  }
  if (a.radius_m == kThrowRadius) throw std::runtime_error("fake library error");
}

/// The exact backend, except on the radii above.
class FakeBackend final : public DistanceBackend {
 public:
  std::string_view name() const override { return "fake"; }
  BackendCapabilities capabilities() const override { return exact_.capabilities(); }
  DistanceResult do_distance(const Capsule& a, const Capsule& b) override {
    misbehave(a);
    return exact_.distance(a, b);
  }
  bool do_intersects(const Capsule& a, const Capsule& b, double inflate_m) override {
    misbehave(a);
    return exact_.intersects(a, b, inflate_m);
  }
  std::unique_ptr<DistanceBackend> clone() const override {
    return std::make_unique<FakeBackend>();
  }

 private:
  ExactBackend exact_;
};

Registry fake_registry() {
  Registry r;
  r.add({"fake", "test", "0", "misbehaves on chosen radii", /*crash_safe=*/false, /*aborts_on_pair_sets=*/"", /*watchdog_caveat=*/""},
        [](const BackendOptions&) { return std::make_unique<FakeBackend>(); });
  r.add({"fake-safe", "test", "0", "the same, said to be crash-safe", /*crash_safe=*/true, /*aborts_on_pair_sets=*/"", /*watchdog_caveat=*/""},
        [](const BackendOptions&) { return std::make_unique<FakeBackend>(); });
  register_guard(r);
  return r;
}

BackendOptions guard_options(GuardMode mode = GuardMode::automatic) {
  BackendOptions o;
  o.guard = mode;
  o.guard_timeout_s = kTestTimeout_s;
  return o;
}

Capsule capsule(double x0, double x1, double r) {
  Capsule c;
  c.p0_W = {x0, 0.0, 0.0};
  c.p1_W = {x1, 0.0, 0.0};
  c.radius_m = r;
  return c;
}

const Capsule kGoodA = capsule(0.0, 1.0, 0.1);
const Capsule kGoodB = {{0.5, -0.5, 1.0}, {0.5, 0.5, 1.0}, 0.2};

// Processes whose parent is this one (alive or zombie), from /proc.
int count_children() {
  int n = 0;
  DIR* d = opendir("/proc");
  if (!d) return -1;
  const std::string me = std::to_string(getpid());
  while (const dirent* e = readdir(d)) {
    std::ifstream f(std::string("/proc/") + e->d_name + "/stat");
    std::string line;
    if (!f || !std::getline(f, line)) continue;
    // pid (comm) state ppid ...: comm may hold spaces, so read after the last ')'.
    std::istringstream rest(line.substr(line.rfind(')') + 1));
    std::string state, ppid;
    rest >> state >> ppid;
    if (ppid == me) ++n;
  }
  closedir(d);
  return n;
}

int count_fds() {
  int n = 0;
  DIR* d = opendir("/proc/self/fd");
  while (readdir(d)) ++n;
  closedir(d);
  return n;
}

void expect_good_answer(DistanceBackend& b) {
  const DistanceResult want = ExactBackend().distance(kGoodA, kGoodB);
  const DistanceResult got = b.distance(kGoodA, kGoodB);
  ASSERT_TRUE(got.ok()) << guard_failure(b);
  EXPECT_EQ(got.distance_m, want.distance_m);
  EXPECT_EQ(got.point_a_W, want.point_a_W);
  EXPECT_EQ(got.point_b_W, want.point_b_W);
  EXPECT_TRUE(guard_failure(b).empty());
}

struct Misbehaviour {
  const char* name;
  double radius_m;
  const char* detail;  // a part of last_failure()
};

class GuardedFake : public ::testing::TestWithParam<Misbehaviour> {};

// Each misbehaviour fails its query (status failed, a detail naming the backend and the cause),
// the next query is answered exactly, and the process has no child and no descriptor left after.
TEST_P(GuardedFake, FailsTheQueryAndAnswersTheNext) {
  const int children_before = count_children();
  const int fds_before = count_fds();
  {
    auto b = fake_registry().create("fake", guard_options());
    auto* g = dynamic_cast<GuardedBackend*>(b.get());
    ASSERT_NE(g, nullptr);
    expect_good_answer(*b);
    const pid_t first = g->worker_pid();

    const DistanceResult r = b->distance(capsule(0.0, 1.0, GetParam().radius_m), kGoodB);
    EXPECT_EQ(r.status, Status::failed);
    EXPECT_TRUE(std::isnan(r.distance_m));
    EXPECT_NE(g->last_failure().find("fake: "), std::string::npos) << g->last_failure();
    EXPECT_NE(g->last_failure().find(GetParam().detail), std::string::npos) << g->last_failure();

    expect_good_answer(*b);
    if (std::string(GetParam().name) != "throw") {
      EXPECT_NE(g->worker_pid(), first);
    }
    EXPECT_EQ(count_children(), children_before + 1);  // the one live worker
  }
  EXPECT_EQ(count_children(), children_before);
  EXPECT_EQ(count_fds(), fds_before);
}

// The same for intersects(): a failed round trip answers true (unknown is contact).
TEST_P(GuardedFake, IntersectsFailsAsContact) {
  auto b = fake_registry().create("fake", guard_options());
  EXPECT_TRUE(b->intersects(capsule(0.0, 1.0, GetParam().radius_m), capsule(5.0, 6.0, 0.1), 0.0));
  EXPECT_FALSE(guard_failure(*b).empty());
  EXPECT_FALSE(b->intersects(kGoodA, capsule(5.0, 6.0, 0.1), 0.0));
  EXPECT_TRUE(guard_failure(*b).empty());
}

INSTANTIATE_TEST_SUITE_P(
    Misbehaviours, GuardedFake,
    ::testing::Values(Misbehaviour{"abort", kAbortRadius, "the worker was"},
                      Misbehaviour{"segv", kSegvRadius, "the worker was"},
                      Misbehaviour{"spin", kSpinRadius, "time box of 0.2 s"},
                      Misbehaviour{"throw", kThrowRadius, "fake library error"}),
    [](const auto& test_param) { return std::string(test_param.param.name); });

// Outside sanitizers the abort is reported as the signal it was.
TEST(Guarded, NamesTheSignal) {
  auto b = fake_registry().create("fake", guard_options());
  b->distance(capsule(0.0, 1.0, kAbortRadius), kGoodB);
  const std::string why = guard_failure(*b);
  EXPECT_TRUE(why.find("signal 6 (SIGABRT)") != std::string::npos ||
              why.find("exited with status") != std::string::npos)
      << why;
}

// A batch is one round trip: one bad pair fails the whole batch once (one failure counted, every
// result failed), and the next batch is answered exactly, pair by pair.
TEST(Guarded, BatchIsOneRoundTrip) {
  auto b = fake_registry().create("fake", guard_options());
  auto* g = dynamic_cast<GuardedBackend*>(b.get());
  const std::vector<Capsule> capsules = {kGoodA, kGoodB, capsule(0.0, 1.0, kAbortRadius),
                                         capsule(3.0, 4.0, 0.05)};
  const std::vector<PairIndex> bad = {{0, 1}, {2, 1}, {0, 3}};
  std::vector<DistanceResult> out(bad.size());
  b->distance_batch(capsules, bad, out);
  EXPECT_EQ(g->failures(), 1u);
  for (const DistanceResult& r : out) EXPECT_EQ(r.status, Status::failed);

  const std::vector<PairIndex> good = {{0, 1}, {1, 3}, {0, 3}};
  b->distance_batch(capsules, good, out);
  EXPECT_EQ(g->failures(), 1u);
  ExactBackend exact;
  for (std::size_t i = 0; i < good.size(); ++i) {
    const DistanceResult want = exact.distance(capsules[good[i].a], capsules[good[i].b]);
    ASSERT_TRUE(out[i].ok()) << i;
    EXPECT_EQ(out[i].distance_m, want.distance_m) << i;
  }
}

// A batch over more capsules and pairs than one round trip carries gives the same answers.
TEST(Guarded, LongBatchIsSplit) {
  auto b = fake_registry().create("fake", guard_options());
  std::vector<Capsule> capsules;
  for (std::uint32_t i = 0; i < kGuardMaxCapsulesPerTrip + 2; ++i) {
    capsules.push_back(capsule(0.01 * i, 0.01 * i + 0.5, 0.01 + 1e-6 * i));
  }
  std::vector<PairIndex> pairs;
  for (std::uint32_t i = 0; i < kGuardMaxPairsPerTrip + 3; ++i) {
    pairs.push_back({i, static_cast<std::uint32_t>(capsules.size() - 1 - i)});
  }
  std::vector<DistanceResult> out(pairs.size());
  b->distance_batch(capsules, pairs, out);
  EXPECT_TRUE(guard_failure(*b).empty()) << guard_failure(*b);
  ExactBackend exact;
  for (std::size_t i = 0; i < pairs.size(); i += 97) {
    EXPECT_EQ(out[i].distance_m,
              exact.distance(capsules[pairs[i].a], capsules[pairs[i].b]).distance_m) << i;
  }
}

// clone() gives an independent instance with its own worker; killing one leaves the other.
TEST(Guarded, CloneHasItsOwnWorker) {
  auto b = fake_registry().create("fake", guard_options());
  auto c = b->clone();
  auto* gb = dynamic_cast<GuardedBackend*>(b.get());
  auto* gc = dynamic_cast<GuardedBackend*>(c.get());
  ASSERT_NE(gc, nullptr);
  EXPECT_NE(gb->worker_pid(), gc->worker_pid());
  EXPECT_EQ(gc->timeout_s(), kTestTimeout_s);
  b->distance(capsule(0.0, 1.0, kSegvRadius), kGoodB);
  expect_good_answer(*c);
  expect_good_answer(*b);
}

// The worker dies with its parent: a process that made a guarded backend and exited leaves no
// worker running.
TEST(Guarded, WorkerDiesWithItsParent) {
  int p[2];
  ASSERT_EQ(pipe(p), 0);
  const pid_t parent = fork();
  ASSERT_GE(parent, 0);
  if (parent == 0) {
    auto b = fake_registry().create("fake", guard_options());
    const pid_t w = dynamic_cast<GuardedBackend*>(b.get())->worker_pid();
    (void)!write(p[1], &w, sizeof w);
    _exit(0);  // no destructor: only PR_SET_PDEATHSIG and EOF end the worker
  }
  close(p[1]);
  pid_t worker = -1;
  ASSERT_EQ(read(p[0], &worker, sizeof worker), static_cast<ssize_t>(sizeof worker));
  close(p[0]);
  ASSERT_EQ(waitpid(parent, nullptr, 0), parent);
  ASSERT_GT(worker, 0);
  // Hang guard only: the worker is gone (or a zombie of init) well within this.
  bool gone = false;
  for (int i = 0; i < 500 && !gone; ++i) {
    std::ifstream f("/proc/" + std::to_string(worker) + "/stat");
    std::string line;
    gone = !f || !std::getline(f, line) || line.substr(line.rfind(')') + 2, 1) == "Z";
    if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(gone);
}

// GuardMode decides: auto guards exactly the backends that are not crash-safe, on guards every
// one, off none; a time box outside its limits is bad input; a registry without a guard refuses
// to create a backend that must run guarded.
TEST(GuardRegistry, ModeDecides) {
  const Registry r = fake_registry();
  auto guarded = [&](const char* name, GuardMode m) {
    return dynamic_cast<GuardedBackend*>(r.create(name, guard_options(m)).get()) != nullptr;
  };
  EXPECT_TRUE(guarded("fake", GuardMode::automatic));
  EXPECT_FALSE(guarded("fake-safe", GuardMode::automatic));
  EXPECT_TRUE(guarded("fake-safe", GuardMode::on));
  EXPECT_FALSE(guarded("fake", GuardMode::off));
  EXPECT_FALSE(guarded("fake", BackendOptions{}.guard));  // the library default is off

  BackendOptions bad = guard_options(GuardMode::on);
  bad.guard_timeout_s = kMaxGuardTimeout_s * 2;
  EXPECT_THROW(r.create("fake", bad), InputError);
  bad.guard_timeout_s = std::nan("");
  EXPECT_THROW(r.create("fake", bad), InputError);

  Registry bare;
  bare.add({"fake", "test", "0", "", false, "", ""},
           [](const BackendOptions&) { return std::make_unique<FakeBackend>(); });
  EXPECT_THROW(bare.create("fake", guard_options()), std::logic_error);
  EXPECT_EQ(guard_mode_from_string("auto"), GuardMode::automatic);
  EXPECT_FALSE(guard_mode_from_string("maybe").has_value());
}

// Every compiled backend says whether it is crash-safe; the abort-prone library paths say no.
TEST(GuardRegistry, CompiledBackendsAreMarked) {
  const Registry r = make_registry();
  for (const char* safe : {"paper", "exact", "reference"}) EXPECT_TRUE(r.info(safe).crash_safe);
  for (const char* unsafe : {"fcl-gjk", "libccd", "bullet-gjk"}) {
    if (r.contains(unsafe)) {
      EXPECT_FALSE(r.info(unsafe).crash_safe) << unsafe;
    }
  }
}

// A watchdog cycle whose guarded backend dies is STOP backend_failure, and the next cycle is
// decided normally again.
TEST(GuardedWatchdog, DeadWorkerIsBackendFailure) {
  WatchdogConfig config;
  config.criterion = Criterion::paper;
  Watchdog w(config, fake_registry().create("fake", guard_options()),
             std::make_unique<ExactBackend>(), {{0, 1}}, 2);
  const std::vector<Capsule> bad = {capsule(0.0, 1.0, kAbortRadius), capsule(0.0, 1.0, 0.1)};
  std::vector<Capsule> far = {kGoodA, kGoodB};
  far[1].p0_W.z() = far[1].p1_W.z() = 5.0;
  w.prime(bad);
  const WatchdogVerdict v = w.step(bad, 0.004);
  EXPECT_TRUE(v.stop);
  EXPECT_EQ(v.reason, StopReason::backend_failure);
  w.reset();
  w.prime(far);
  const WatchdogVerdict next = w.step(far, 0.004);
  EXPECT_FALSE(next.stop) << to_string(next.reason);
}

// The probed inputs that abort or spin FCL's GJK and libccd on main: two identical points,
// concentric spheres, collinear capsules touching end to end. Guarded, each gives failed (with a
// detail) or the reference's answer, and the process survives to answer a good pair.
// The tolerance of the GJK libraries in the conformance suite (their termination criteria).
constexpr double kGjkTolerance_m = 5e-3;

TEST(GuardedLibraries, ProbedInputsNeverCrash) {
  const Registry r = make_registry();
  const Capsule point = capsule(0.3, 0.3, 0.0);
  const std::vector<std::pair<Capsule, Capsule>> probes = {
      {point, point},
      {capsule(0.5, 0.5, 0.1), capsule(0.5, 0.5, 0.2)},
      {capsule(0.0, 1.0, 0.1), capsule(1.2, 2.0, 0.1)},
  };
  auto reference = r.create("reference");
  int tried = 0;
  for (const char* name : {"fcl-gjk", "libccd"}) {
    if (!r.contains(name)) continue;
    ++tried;
    auto b = r.create(name, guard_options());
    ASSERT_NE(dynamic_cast<GuardedBackend*>(b.get()), nullptr) << name;
    for (const auto& [a, c] : probes) {
      const DistanceResult got = b->distance(a, c);
      const DistanceResult want = reference->distance(a, c);
      if (got.status == Status::failed) {
        EXPECT_TRUE(std::isnan(got.distance_m)) << name;  // never a made-up number
      } else if (got.ok()) {
        EXPECT_NEAR(got.distance_m, want.distance_m, kGjkTolerance_m) << name;
      } else {
        EXPECT_EQ(got.status, Status::unsupported) << name;  // libccd: no separation distance
      }
      b->intersects(a, c, 0.0);  // any answer, but an answer
    }
    // The decorator changes no answer: the good pair's result is the unguarded one, bit for bit.
    const DistanceResult good = b->distance(kGoodA, kGoodB);
    EXPECT_TRUE(guard_failure(*b).empty()) << name << ": " << guard_failure(*b);
    const DistanceResult direct = r.create(name)->distance(kGoodA, kGoodB);
    EXPECT_EQ(good.status, direct.status) << name;
    if (direct.ok()) {
      EXPECT_EQ(good.distance_m, direct.distance_m) << name;
    }
  }
  if (tried == 0) GTEST_SKIP() << "no abort-prone library backend in this build";
}

// The pairs on which FCL's EPA does unbounded work (axes meeting at an endpoint of one of them):
// identical, reversed, coaxial-contained and concentric capsules, a sphere on the other's axis,
// segments sharing an end at angles from 1 to 179 degrees, T junctions. Pair k is the k-th kind,
// moved and turned by k so that no two are alike.
std::vector<std::pair<Capsule, Capsule>> epa_unbounded_pairs(int n) {
  std::vector<std::pair<Capsule, Capsule>> pairs;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d o_W(0.01 * k, -0.02 * k, 0.5);
    const double t = 0.03 * k;  // the first segment's direction in the xy plane
    const Eigen::Vector3d u_W(std::cos(t), std::sin(t), 0.0);
    const Eigen::Vector3d v_W(-std::sin(t), std::cos(t), 0.0);
    const double r = 0.02 + 0.001 * k;
    const Capsule a{o_W, o_W + 0.4 * u_W, r};
    const double angle = (1 + k % 179) * M_PI / 180.0;
    const Eigen::Vector3d w_W = std::cos(angle) * u_W + std::sin(angle) * v_W;
    switch (k % 7) {
      case 0: pairs.push_back({a, a}); break;
      case 1: pairs.push_back({a, {a.p1_W, a.p0_W, 0.5 * r}}); break;
      case 2: pairs.push_back({a, {o_W + 0.1 * u_W, o_W + 0.3 * u_W, 2.0 * r}}); break;
      case 3: pairs.push_back({{o_W, o_W, r}, {o_W, o_W, 3.0 * r}}); break;
      case 4: pairs.push_back({a, {o_W + 0.2 * u_W, o_W + 0.2 * u_W, r}}); break;
      case 5: pairs.push_back({a, {o_W, o_W + 0.3 * w_W, r}}); break;
      default: pairs.push_back({a, {o_W + 0.2 * u_W, o_W + 0.2 * u_W + 0.3 * w_W, r}}); break;
    }
  }
  return pairs;
}

// fcl-gjk, guarded with the small time box, answers a batch of 200 such pairs in one round trip
// (no timeout, no dead worker: bounded work) with failed and NaN for each, and each of them is a
// deep overlap (reference: at least 0.99 of the summed radii), so failed-as-contact is right;
// pairs whose axes cross inside both segments are still answered by FCL, within its tolerance.
// Unfixed, FCL spins on several of these pairs and the round trip times out.
TEST(GuardedLibraries, FclGjkAnswersEpaUnboundedPairsAsFailed) {
  const Registry r = make_registry();
  if (!r.contains("fcl-gjk")) GTEST_SKIP() << "no fcl-gjk in this build";
  auto b = r.create("fcl-gjk", guard_options(GuardMode::on));
  auto* guarded = dynamic_cast<GuardedBackend*>(b.get());
  ASSERT_NE(guarded, nullptr);
  auto reference = r.create("reference");

  const auto pairs = epa_unbounded_pairs(200);
  std::vector<Capsule> capsules;
  std::vector<PairIndex> index;
  for (const auto& [a, c] : pairs) {
    index.push_back({static_cast<std::uint32_t>(capsules.size()),
                     static_cast<std::uint32_t>(capsules.size() + 1)});
    capsules.push_back(a);
    capsules.push_back(c);
  }
  std::vector<DistanceResult> out(pairs.size());
  b->distance_batch(capsules, index, out);
  EXPECT_TRUE(guard_failure(*b).empty()) << guard_failure(*b);
  EXPECT_EQ(guarded->failures(), 0u);
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    SCOPED_TRACE(i);
    const auto& [a, c] = pairs[i];
    EXPECT_EQ(out[i].status, Status::failed);
    EXPECT_TRUE(std::isnan(out[i].distance_m));
    EXPECT_LE(reference->distance(a, c).distance_m, -0.99 * (a.radius_m + c.radius_m));
  }

  // Crossing inside both segments: FCL answers.
  const Capsule x{{0.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, 0.1};
  for (const Capsule& y : {Capsule{{0.5, -0.5, 0.0}, {0.5, 0.5, 0.0}, 0.1},
                           Capsule{{0.3, -0.5, 0.05}, {0.6, 0.5, 0.05}, 0.2}}) {
    const DistanceResult got = b->distance(x, y);
    ASSERT_TRUE(got.ok()) << guard_failure(*b);
    EXPECT_NEAR(got.distance_m, reference->distance(x, y).distance_m, kGjkTolerance_m);
  }
}

// capwatch pairs with FCL's GJK on a file whose middle row aborts it: that row is failed and named
// on stderr, exit 1, and the other rows are the unguarded answers.
TEST(GuardedCli, PairsFailsTheBadRowAlone) {
  if (!make_registry().contains("fcl-gjk")) GTEST_SKIP() << "no fcl-gjk in this build";
  testing::TempDir dir;
  const std::string header = std::string(kPairsInputHeader) + "\n";
  const std::string good0 = "0,0,0,1,0,0,0.1,0.5,-0.5,1,0.5,0.5,1,0.2\n";
  const std::string bad = "0,0,0,1,0,0,0.5,2,0,0,3,0,0,0.5\n";  // collinear caps touching
  const std::string good2 = "0,0,0,0,1,0,0.05,1,0,0,1,1,0,0.05\n";
  const std::string all = dir.file("all.csv", header + good0 + bad + good2);
  const std::string good = dir.file("good.csv", header + good0 + good2);

  const testing::CliRun r = testing::cli_run(
      {"pairs", "--backend", "fcl-gjk", "--guard-timeout", "0.5", "--input", all});
  const testing::CliRun want = testing::cli_run(
      {"pairs", "--backend", "fcl-gjk", "--guard", "off", "--input", good});
  ASSERT_EQ(want.rc, 0) << want.err;
  std::istringstream got_lines(r.out), want_lines(want.out);
  std::vector<std::string> g, w;
  for (std::string l; std::getline(got_lines, l);) g.push_back(l);
  for (std::string l; std::getline(want_lines, l);) w.push_back(l);
  ASSERT_EQ(g.size(), 4u) << r.out << r.err;
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(g[0], w[0]);
  EXPECT_EQ(g[1], w[1]);
  EXPECT_EQ(g[3].substr(g[3].find(',')), w[2].substr(w[2].find(',')));  // id 2 there, 1 here
  if (r.rc == 1) {
    EXPECT_NE(g[2].find(",failed,"), std::string::npos) << g[2];
    EXPECT_NE(r.err.find("row 1: failed: fcl-gjk: "), std::string::npos) << r.err;
  } else {
    EXPECT_EQ(r.rc, 0) << r.err;  // a build whose FCL answers this row
  }
}

// The service refuses an abort-prone backend run unguarded (exit 2, saying why and how), before
// it listens.
TEST(GuardedCli, WatchdogRefusesAnUnguardedUnsafeBackend) {
  if (!make_registry().contains("fcl-gjk")) GTEST_SKIP() << "no fcl-gjk in this build";
  const testing::CliRun r = testing::cli_run(
      {"watchdog", "--backend", "fcl-gjk", "--guard", "off", "--listen", "0"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("not crash-safe"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--guard auto"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

}  // namespace
}  // namespace capwatch
