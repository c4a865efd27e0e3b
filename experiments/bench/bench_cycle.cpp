// One full watchdog cycle per backend: FK of every robot, every candidate pair through the
// watchdog's batch (exact: the lean batch over one capsule buffer), eq. (3) - along a shipped
// trajectory, single thread, warm. Besides Google Benchmark's mean, each cycle is timed on its own
// so that p50 / p99 / max are reported (counters cycle_p50_ns, cycle_p99_ns, cycle_max_ns).
//  - cycle/<backend>/<criterion>/<scope>: the default two-IRB 120 cell, scope inter (pairs of two
//    robots) or all (every candidate pair);
//  - cycle/<backend>/paper/inter@<cell>: the scaling benchmark on the generated cells
//    data/cells/<cell>.ini (2 to 16 robots, every cross-robot candidate pair; robot k follows
//    robot (k mod 2) + 1 of the trajectory) for exact (its best SIMD target), exact@scalar (the
//    kernel forced onto its portable scalar target), fcl and bullet;
//  - clock/steady_interval: two steady_clock readings back to back, timed as a cycle is (counters
//    interval_p50_ns, interval_p99_ns): the clock's own share of every cycle_p50_ns;
//  - config_batch/<cell>: a configuration batch (kinematics/config_batch.hpp) of 8 seeded random
//    configurations: FK of the whole cell and the exact signed distance of every cross-robot
//    candidate pair (the cycle's inter scope) in each (in SIMD lanes, one configuration per lane,
//    in a SIMD build), counter ns_per_config (thread CPU time per configuration) and lanes (1 when
//    the batch ran in lanes).
#include "capwatch/backends/all.hpp"
#include "capwatch/backends/exact_simd.hpp"
#include "capwatch/core/rng.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/kinematics/config_batch.hpp"
#include "capwatch/watchdog/cell_watchdog.hpp"
#include "capwatch/watchdog/trajectory.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <string>
#include <vector>

namespace {

const std::string kRoot = CAPWATCH_SOURCE_DIR;
constexpr std::uint64_t kSeed = 20261214;

double thread_cpu_ns() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e9 + static_cast<double>(t.tv_nsec);
}

// The p-quantile of sorted readings (the entry at p * size, the last for p near 1; 0 for none).
double percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0.0;
  const auto at = static_cast<std::size_t>(p * static_cast<double>(sorted.size()));
  return sorted[std::min(sorted.size() - 1, at)];
}

// The two-robot trajectory for a cell of any number of robots: robot k follows robot (k mod 2).
capwatch::Trajectory trajectory_for(const capwatch::kinematics::Cell& cell) {
  using namespace capwatch;
  const kinematics::Cell two = kinematics::Cell::load(kRoot + "/data/cells/two_irb120.ini");
  const Trajectory t = read_trajectory_csv(kRoot + "/data/trajectories/collide_s5.csv",
                                           two.robot_names(), two.joints_per_robot());
  if (cell.robots().size() == 2) return t;
  Trajectory out;
  out.robot_names = cell.robot_names();
  out.joints_per_robot = cell.joints_per_robot();
  out.t_s = t.t_s;
  for (const auto& q : t.q_rad) {
    std::vector<double> row;
    for (std::size_t r = 0; r < cell.robots().size(); ++r) {
      row.insert(row.end(), q.begin() + static_cast<std::ptrdiff_t>(6 * (r % 2)),
                 q.begin() + static_cast<std::ptrdiff_t>(6 * (r % 2) + 6));
    }
    out.q_rad.push_back(std::move(row));
  }
  return out;
}

void bench_cycle(benchmark::State& state, const std::string& backend, capwatch::Criterion criterion,
                 const std::string& scope, const std::string& cell_name,
                 const std::string& simd_target) {
  using namespace capwatch;
  const std::string start_target = exact_simd_target();
  if (!simd_target.empty()) exact_simd_force(simd_target);
  const std::string cell_path = kRoot + "/data/cells/" + cell_name + ".ini";
  const kinematics::Cell cell = kinematics::Cell::load(cell_path);
  const std::string candidates = kRoot + "/data/cells/" + cell_name + ".candidates.csv";
  auto pairs = kinematics::load_candidates(cell, cell_name == "two_irb120" ? "" : candidates);
  if (scope == "inter") pairs = kinematics::inter_robot_pairs(cell, pairs);
  const Trajectory traj = trajectory_for(cell);
  const Registry registry = make_registry();
  CellWatchdogOptions options;
  options.backend = backend;
  options.watchdog.criterion = criterion;
  // The production cycle: joint checks, FK, speed bounds, eq. (3). Along the trajectory and round
  // again (a restart primes untimed).
  CellWatchdog watchdog(cell, pairs, options, registry);
  watchdog.step(traj.t_s[0], traj.q_rad[0]);
  std::vector<double> cycle_ns;
  cycle_ns.reserve(1 << 20);
  std::size_t i = 1;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(watchdog.step(traj.t_s[i], traj.q_rad[i]).verdict.margin_m);
    const auto t1 = std::chrono::steady_clock::now();
    if (cycle_ns.size() < cycle_ns.capacity()) {
      cycle_ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    }
    if (++i == traj.t_s.size()) {
      state.PauseTiming();
      watchdog.reset();
      watchdog.step(traj.t_s[0], traj.q_rad[0]);
      i = 1;
      state.ResumeTiming();
    }
  }
  std::sort(cycle_ns.begin(), cycle_ns.end());
  const auto pct = [&](double p) { return percentile(cycle_ns, p); };
  state.counters["pairs"] = static_cast<double>(pairs.size());
  state.counters["robots"] = static_cast<double>(cell.robots().size());
  state.counters["cycle_p50_ns"] = pct(0.50);
  state.counters["cycle_p99_ns"] = pct(0.99);
  state.counters["cycle_max_ns"] = cycle_ns.empty() ? 0.0 : cycle_ns.back();
  if (backend == "exact") state.SetLabel(exact_simd_target());
  if (!simd_target.empty()) exact_simd_force(start_target == "none" ? "" : start_target);
}

// What the clock itself adds to a cycle's reading: bench_cycle's two readings with nothing between.
void bench_clock(benchmark::State& state) {
  std::vector<double> interval_ns;
  interval_ns.reserve(1 << 20);
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto t1 = std::chrono::steady_clock::now();
    if (interval_ns.size() < interval_ns.capacity()) {
      interval_ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    }
  }
  std::sort(interval_ns.begin(), interval_ns.end());
  state.counters["interval_p50_ns"] = percentile(interval_ns, 0.50);
  state.counters["interval_p99_ns"] = percentile(interval_ns, 0.99);
}

void bench_config_batch(benchmark::State& state, const std::string& cell_name) {
  using namespace capwatch;
  const kinematics::Cell cell = kinematics::Cell::load(kRoot + "/data/cells/" + cell_name + ".ini");
  const std::string candidates = kRoot + "/data/cells/" + cell_name + ".candidates.csv";
  // The cycle's inter scope: every candidate pair of two different robots.
  const auto pairs = kinematics::inter_robot_pairs(
      cell, kinematics::load_candidates(cell, cell_name == "two_irb120" ? "" : candidates));
  kinematics::ConfigurationBatch batch(cell, pairs);
  const std::size_t per_batch = batch.max_configurations();
  // 64 batches of seeded random configurations within the joint limits, walked round.
  constexpr std::size_t kBatches = 64;
  Rng rng(kSeed);
  std::vector<std::vector<double>> qs(kBatches);
  for (auto& q : qs) {
    for (std::size_t c = 0; c < per_batch; ++c) {
      for (std::size_t j = 0; j < cell.num_joints(); ++j) {
        q.push_back(rng.uniform(cell.lower_limits()[j], cell.upper_limits()[j]));
      }
    }
  }
  auto exact = make_registry().create("exact");
  std::vector<double> distance_m(per_batch * pairs.size());
  std::size_t i = 0;
  const double start_ns = thread_cpu_ns();
  for (auto _ : state) {
    batch.set_configurations(qs[i]);
    batch.signed_distances(*exact, distance_m);
    benchmark::DoNotOptimize(distance_m.data());
    benchmark::ClobberMemory();
    i = (i + 1 == qs.size()) ? 0 : i + 1;
  }
  const double cpu_ns = thread_cpu_ns() - start_ns;
  const double configs = static_cast<double>(state.iterations() * per_batch);
  state.SetItemsProcessed(static_cast<std::int64_t>(configs));
  state.counters["pairs"] = static_cast<double>(pairs.size());
  state.counters["ns_per_config"] = cpu_ns / configs;
  state.counters["lanes"] = batch.ran_in_lanes() ? 1.0 : 0.0;
  state.SetLabel(exact_simd_target());
}

}  // namespace

int main(int argc, char** argv) {
  const capwatch::Registry registry = capwatch::make_registry();
  for (const std::string& name : registry.names()) {
    for (const std::string scope : {"inter", "all"}) {
      benchmark::RegisterBenchmark(("cycle/" + name + "/paper/" + scope).c_str(), bench_cycle, name,
                                   capwatch::Criterion::paper, scope, std::string("two_irb120"),
                                   std::string())
          ->Unit(benchmark::kNanosecond);
    }
    benchmark::RegisterBenchmark(("cycle/" + name + "/bound/inter").c_str(), bench_cycle, name,
                                 capwatch::Criterion::bound, std::string("inter"),
                                 std::string("two_irb120"), std::string())
        ->Unit(benchmark::kNanosecond);
  }
  // The scaling benchmark: exact (best target), exact forced scalar, and the libraries' closed forms.
  for (const std::string cell : {"irb120_ring2", "irb120_ring4", "irb120_ring8", "irb120_ring16"}) {
    for (const std::string backend : {"exact", "exact@scalar", "fcl", "bullet"}) {
      const bool scalar = backend == "exact@scalar";
      if (!scalar && !registry.contains(backend)) continue;
      benchmark::RegisterBenchmark(("cycle/" + backend + "/paper/inter@" + cell).c_str(),
                                   bench_cycle, scalar ? std::string("exact") : backend,
                                   capwatch::Criterion::paper, std::string("inter"), cell,
                                   scalar ? std::string("scalar") : std::string())
          ->Unit(benchmark::kNanosecond);
    }
  }
  benchmark::RegisterBenchmark("clock/steady_interval", bench_clock)->Unit(benchmark::kNanosecond);
  for (const std::string cell :
       {"two_irb120", "irb120_ring2", "irb120_ring4", "irb120_ring8", "irb120_ring16"}) {
    benchmark::RegisterBenchmark(("config_batch/" + cell).c_str(), bench_config_batch, cell)
        ->Unit(benchmark::kNanosecond);
  }
  benchmark::AddCustomContext("exact_simd_target", capwatch::exact_simd_target());
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
