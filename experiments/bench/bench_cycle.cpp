// One full watchdog cycle of the default two-IRB 120 cell per backend: FK of both robots (12 joints ->
// 12 capsules), every candidate pair through the backend's batch entry point, eq. (3) - along a
// shipped trajectory, single thread, warm. Besides Google Benchmark's mean, each cycle is timed on
// its own so that p50 / p99 / max are reported (counters cycle_p50_ns, cycle_p99_ns, cycle_max_ns).
#include "capwatch/backends/all.hpp"
#include "capwatch/core/watchdog.hpp"
#include "capwatch/experiments/replay.hpp"
#include "capwatch/kinematics/cell.hpp"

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
  kinematics::Cell cell = kinematics::Cell::load(kRoot + "/data/cells/two_irb120.ini");
  auto pairs = load_candidates(cell, "");
  if (scope == "inter") pairs = inter_robot_pairs(cell, pairs);
  const Trajectory traj = read_trajectory_csv(kRoot + "/data/trajectories/collide_s5.csv",
                                              robot_names(cell), joints_per_robot(cell));
  const Registry registry = make_registry();
  WatchdogConfig config;
  config.criterion = criterion;
  Watchdog watchdog(config, registry.create(backend), registry.create("exact"), pairs,
                    cell.num_components());
  std::vector<Capsule> caps = cell.make_capsule_buffer();
  std::vector<double> bounds(cell.num_components(), 0.0), qdot(cell.num_joints(), 1.0);
  cell.capsules_W(traj.q_rad[0], caps);
  watchdog.prime(caps);
  std::vector<double> cycle_ns;
  cycle_ns.reserve(1 << 20);
  std::size_t i = 1;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    cell.capsules_W(traj.q_rad[i], caps);
    if (criterion == Criterion::bound) cell_speed_bounds(cell, caps, qdot, bounds);
    benchmark::DoNotOptimize(watchdog.step(caps, 0.004, bounds));
    const auto t1 = std::chrono::steady_clock::now();
    if (cycle_ns.size() < cycle_ns.capacity()) {
      cycle_ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    }
    i = i + 1 == traj.t_s.size() ? 1 : i + 1;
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
