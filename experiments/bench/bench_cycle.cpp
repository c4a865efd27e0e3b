// One full watchdog cycle of the default two-IRB 120 cell per backend: FK of both robots (12 joints ->
// 12 capsules), every candidate pair through the backend's batch entry point, eq. (3) - along a
// shipped trajectory, single thread, warm. Besides Google Benchmark's mean, each cycle is timed on
// its own so that p50 / p99 / max are reported (counters cycle_p50_ns, cycle_p99_ns, cycle_max_ns).
#include "capwatch/backends/all.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/watchdog/cell_watchdog.hpp"
#include "capwatch/watchdog/trajectory.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

namespace {

const std::string kRoot = CAPWATCH_SOURCE_DIR;

void bench_cycle(benchmark::State& state, const std::string& backend, capwatch::Criterion criterion,
                 const std::string& scope) {
  using namespace capwatch;
  const kinematics::Cell cell = kinematics::Cell::load(kRoot + "/data/cells/two_irb120.ini");
  auto pairs = kinematics::load_candidates(cell, "");
  if (scope == "inter") pairs = kinematics::inter_robot_pairs(cell, pairs);
  const Trajectory traj = read_trajectory_csv(kRoot + "/data/trajectories/collide_s5.csv",
                                              cell.robot_names(), cell.joints_per_robot());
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
  auto pct = [&](double p) {
    return cycle_ns.empty() ? 0.0
                            : cycle_ns[std::min(cycle_ns.size() - 1,
                                                static_cast<std::size_t>(p * static_cast<double>(cycle_ns.size())))];
  };
  state.counters["pairs"] = static_cast<double>(pairs.size());
  state.counters["cycle_p50_ns"] = pct(0.50);
  state.counters["cycle_p99_ns"] = pct(0.99);
  state.counters["cycle_max_ns"] = cycle_ns.empty() ? 0.0 : cycle_ns.back();
}

}  // namespace

int main(int argc, char** argv) {
  const capwatch::Registry registry = capwatch::make_registry();
  for (const std::string& name : registry.names()) {
    for (const std::string scope : {"inter", "all"}) {
      benchmark::RegisterBenchmark(("cycle/" + name + "/paper/" + scope).c_str(), bench_cycle, name,
                                   capwatch::Criterion::paper, scope)
          ->Unit(benchmark::kNanosecond);
    }
    benchmark::RegisterBenchmark(("cycle/" + name + "/bound/inter").c_str(), bench_cycle, name,
                                 capwatch::Criterion::bound, std::string("inter"))
        ->Unit(benchmark::kNanosecond);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
