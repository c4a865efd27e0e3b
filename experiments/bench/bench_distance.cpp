// ns per pair for every registered backend on seeded pair sets. Benchmarks are generated from the
// registry, so a new backend is measured without touching this file.
#include "capwatch/backends/all.hpp"
#include "capwatch/core/pair_sets.hpp"

#include <benchmark/benchmark.h>

#include <memory>
#include <string>
#include <vector>

namespace {

constexpr std::size_t kPairs = 4096;
constexpr std::uint64_t kSeed = 20261214;

// One distance() per iteration over the pair set, the backend made with `options`.
void bench_calls(benchmark::State& state, const std::string& backend_name,
                 const std::string& set_name, const capwatch::BackendOptions& options) {
  const capwatch::Registry registry = capwatch::make_registry();
  auto backend = registry.create(backend_name, options);
  const auto pairs = capwatch::pair_set(set_name, kPairs, kSeed);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& p = pairs[i];
    benchmark::DoNotOptimize(backend->distance(p.a, p.b));
    i = (i + 1 == pairs.size()) ? 0 : i + 1;
  }
  // One iteration is one pair: the reported time per iteration is ns per pair.
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

void bench_backend(benchmark::State& state, const std::string& backend_name,
                   const std::string& set_name) {
  bench_calls(state, backend_name, set_name, {});
}

capwatch::BackendOptions guarded_options() {
  capwatch::BackendOptions options;
  options.guard = capwatch::GuardMode::on;
  return options;
}

// One guarded distance() per iteration: a round trip to the worker plus the backend's own time
// (compare distance/<backend>/random for the overhead per call).
void bench_guarded(benchmark::State& state, const std::string& backend_name) {
  bench_calls(state, backend_name, "random", guarded_options());
}

// One guarded distance_batch() of state.range(0) pairs per iteration: one round trip per batch (a
// watchdog cycle is one such batch). Items are pairs, so items/s gives ns per pair.
void bench_guarded_batch(benchmark::State& state, const std::string& backend_name) {
  const capwatch::Registry registry = capwatch::make_registry();
  auto backend = registry.create(backend_name, guarded_options());
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto set = capwatch::pair_set("random", n, kSeed);
  std::vector<capwatch::Capsule> capsules;
  std::vector<capwatch::PairIndex> pairs;
  for (std::size_t i = 0; i < n; ++i) {
    capsules.push_back(set[i].a);
    capsules.push_back(set[i].b);
    pairs.push_back({static_cast<std::uint32_t>(2 * i), static_cast<std::uint32_t>(2 * i + 1)});
  }
  std::vector<capwatch::DistanceResult> out(n);
  for (auto _ : state) {
    backend->distance_batch(capsules, pairs, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}

}  // namespace

int main(int argc, char** argv) {
  const capwatch::Registry registry = capwatch::make_registry();
  for (const std::string& name : registry.names()) {
    for (const std::string set : {"random", "near_parallel", "overlapping"}) {
      benchmark::RegisterBenchmark(("distance/" + name + "/" + set).c_str(), bench_backend, name,
                                   set)
          ->Unit(benchmark::kNanosecond);
    }
  }
  for (const std::string& name : registry.names()) {
    // Real time: the work is in the worker process, which the CPU timer of this one does not see.
    benchmark::RegisterBenchmark(("distance_guarded/" + name).c_str(), bench_guarded, name)
        ->UseRealTime()
        ->Unit(benchmark::kNanosecond);
    benchmark::RegisterBenchmark(("distance_guarded_batch/" + name).c_str(), bench_guarded_batch,
                                 name)
        ->Arg(1)
        ->Arg(64)
        ->Arg(1024)
        ->UseRealTime()
        ->Unit(benchmark::kMicrosecond);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
