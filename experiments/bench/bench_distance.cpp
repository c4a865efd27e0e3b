// ns per pair for every registered backend on seeded pair sets. Benchmarks are generated from the
// registry, so a new backend is measured without touching this file.
#include "capwatch/backends/all.hpp"
#include "capwatch/core/pair_sets.hpp"

#include <benchmark/benchmark.h>

#include <memory>
#include <string>

namespace {

constexpr std::size_t kPairs = 4096;
constexpr std::uint64_t kSeed = 20261214;

void bench_backend(benchmark::State& state, const std::string& backend_name,
                   const std::string& set_name) {
  const capwatch::Registry registry = capwatch::make_registry();
  auto backend = registry.create(backend_name);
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
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
