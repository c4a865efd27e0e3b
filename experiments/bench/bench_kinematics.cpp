// ns per forward-kinematics call: one IRB 120 chain (6 joints -> origins, axes, flange) and the
// default two-robot cell (12 joints -> 12 world-frame capsules), over seeded configurations within
// the joint limits so that sin/cos see realistic arguments.
#include "capwatch/core/rng.hpp"
#include "capwatch/kinematics/cell.hpp"
#include "capwatch/kinematics/model_loading.hpp"

#include <benchmark/benchmark.h>

#include <string>
#include <vector>

namespace {

constexpr std::size_t kConfigurations = 1024;
constexpr std::uint64_t kSeed = 20261214;
const std::string kData = std::string(CAPWATCH_SOURCE_DIR) + "/data/";

std::vector<std::vector<double>> configurations(const std::vector<double>& lower,
                                                const std::vector<double>& upper) {
  capwatch::Rng rng(kSeed);
  std::vector<std::vector<double>> out(kConfigurations);
  for (auto& q : out) {
    for (std::size_t j = 0; j < lower.size(); ++j) q.push_back(rng.uniform(lower[j], upper[j]));
  }
  return out;
}

void bench_chain_fk(benchmark::State& state, const std::string& model) {
  const capwatch::kinematics::SerialChain chain = capwatch::kinematics::load_chain(kData + model);
  std::vector<double> lower, upper;
  for (const auto& j : chain.joints()) {
    lower.push_back(j.lower);
    upper.push_back(j.upper);
  }
  const auto qs = configurations(lower, upper);
  capwatch::kinematics::FkResult fk = chain.make_result();
  std::size_t i = 0;
  for (auto _ : state) {
    chain.forward(qs[i], fk);
    benchmark::DoNotOptimize(fk.X_RF);
    i = (i + 1 == qs.size()) ? 0 : i + 1;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

void bench_cell_capsules(benchmark::State& state) {
  const capwatch::kinematics::Cell cell =
      capwatch::kinematics::Cell::load(kData + "cells/two_irb120.ini");
  capwatch::kinematics::CellState fk_state = cell.make_state();
  const auto qs = configurations(cell.lower_limits(), cell.upper_limits());
  std::vector<capwatch::Capsule> capsules = cell.make_capsule_buffer();
  std::size_t i = 0;
  for (auto _ : state) {
    cell.capsules_W(qs[i], fk_state, capsules);
    benchmark::DoNotOptimize(capsules.data());
    benchmark::ClobberMemory();
    i = (i + 1 == qs.size()) ? 0 : i + 1;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

}  // namespace

BENCHMARK_CAPTURE(bench_chain_fk, irb120_urdf, std::string("robots/irb120.urdf"))
    ->Name("fk/irb120_urdf")
    ->Unit(benchmark::kNanosecond);
BENCHMARK_CAPTURE(bench_chain_fk, irb120_dh, std::string("robots/irb120_dh.ini"))
    ->Name("fk/irb120_dh")
    ->Unit(benchmark::kNanosecond);
BENCHMARK(bench_cell_capsules)->Name("fk/two_irb120_cell_12_capsules")->Unit(benchmark::kNanosecond);

BENCHMARK_MAIN();
