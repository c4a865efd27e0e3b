// ns per pair for every registered backend on seeded pair sets. Benchmarks are generated from the
// registry, so a new backend is measured without touching this file.
//  - distance/<backend>/<set>: one distance() call per iteration (time per iteration = ns/pair);
//  - distance_batch/<backend>/<set>: one signed_distance_batch() of kPairs pairs per iteration,
//    counter ns_per_pair. The exact backend's kernel runs on the SIMD target in the context line
//    exact_simd_target; CAPWATCH_SIMD=<target> forces a lower one (see exact_simd.hpp);
//  - distance_batch/exact@<target>/<set>: the same on each SIMD target this CPU supports, forced
//    for the benchmark only, so that one run compares them all;
//  - segment_kernel/exact/<set>: the exact method's arithmetic alone (segment_closest_points: no
//    backend interface, no input validation, no result check), one call per iteration, for what
//    distance/exact/<set> adds around it.
//  - distance_chain/exact/random, segment_kernel_chain/exact/random: the same calls made one after
//    another: each call's first coordinate is moved by 0 x the previous call's distance, so that it
//    cannot start before that call has ended. Time per iteration is then the latency of one call
//    (plus that multiply and add), where the figures above are the throughput of independent calls:
//    how far successive calls overlap (docs/results/ablation.md).
#include "capwatch/backends/all.hpp"
#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/exact_simd.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/pair_sets.hpp"

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <ctime>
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

void bench_segment_kernel(benchmark::State& state, const std::string& set_name) {
  const auto pairs = capwatch::pair_set(set_name, kPairs, kSeed);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& p = pairs[i];
    benchmark::DoNotOptimize(
        capwatch::segment_closest_points(p.a.p0_W, p.a.p1_W, p.b.p0_W, p.b.p1_W));
    i = (i + 1 == pairs.size()) ? 0 : i + 1;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

// One call after another (see the file comment): `kernel` chooses segment_closest_points over
// distance().
void bench_chain(benchmark::State& state, bool kernel) {
  const capwatch::Registry registry = capwatch::make_registry();
  auto backend = registry.create("exact");
  const auto pairs = capwatch::pair_set("random", kPairs, kSeed);
  std::size_t i = 0;
  double carry = 0.0;
  for (auto _ : state) {
    const auto& p = pairs[i];
    capwatch::Capsule a = p.a;
    a.p0_W.x() += 0.0 * carry;  // a NaN carry would poison every later call: checked below
    carry = kernel ? capwatch::segment_closest_points(a.p0_W, a.p1_W, p.b.p0_W, p.b.p1_W).distance
                   : backend->distance(a, p.b).distance_m;
    i = (i + 1 == pairs.size()) ? 0 : i + 1;
  }
  benchmark::DoNotOptimize(carry);
  if (!std::isfinite(carry)) state.SkipWithError("a call of the chain had no finite answer");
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

double thread_cpu_ns() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e9 + static_cast<double>(t.tv_nsec);
}

// The batch entry point on one buffer holding the set's capsules in pair order (a0, b0, a1, b1,
// ...), pairs (2i, 2i + 1).
void bench_backend_batch(benchmark::State& state, const std::string& backend_name,
                         const std::string& set_name, const std::string& simd_target) {
  // Forced for this benchmark only; the target chosen at start-up (CAPWATCH_SIMD) comes back.
  const std::string start_target = capwatch::exact_simd_target();
  if (!simd_target.empty()) capwatch::exact_simd_force(simd_target);
  const capwatch::Registry registry = capwatch::make_registry();
  auto backend = registry.create(backend_name);
  const auto set = capwatch::pair_set(set_name, kPairs, kSeed);
  std::vector<capwatch::Capsule> capsules;
  std::vector<capwatch::PairIndex> pairs;
  for (const auto& p : set) {
    pairs.push_back({static_cast<std::uint32_t>(capsules.size()),
                     static_cast<std::uint32_t>(capsules.size() + 1)});
    capsules.push_back(p.a);
    capsules.push_back(p.b);
  }
  const capwatch::CapsuleBuffer buffer(capsules);
  std::vector<double> distance_m(pairs.size());
  const double start_ns = thread_cpu_ns();
  for (auto _ : state) {
    backend->signed_distance_batch(buffer, pairs, distance_m);
    benchmark::DoNotOptimize(distance_m.data());
    benchmark::ClobberMemory();
  }
  const double cpu_ns = thread_cpu_ns() - start_ns;
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * pairs.size()));
  // CPU time of this thread per pair: on a shared machine, wall time also counts other processes.
  state.counters["ns_per_pair"] =
      cpu_ns / static_cast<double>(state.iterations() * pairs.size());
  state.SetLabel(backend_name == "exact" ? capwatch::exact_simd_target() : "");
  if (!simd_target.empty()) capwatch::exact_simd_force(start_target == "none" ? "" : start_target);
}

}  // namespace

int main(int argc, char** argv) {
  std::string simd_target;
  try {
    simd_target = capwatch::exact_simd_target();  // applies CAPWATCH_SIMD
  } catch (const capwatch::InputError& e) {
    std::fprintf(stderr, "capwatch_bench_distance: %s\n", e.what());
    return 2;
  }
  const capwatch::Registry registry = capwatch::make_registry();
  for (const std::string& name : registry.names()) {
    for (const std::string set : {"random", "near_parallel", "overlapping"}) {
      benchmark::RegisterBenchmark(("distance/" + name + "/" + set).c_str(), bench_backend, name,
                                   set)
          ->Unit(benchmark::kNanosecond);
    }
  }
  for (const std::string set : {"random", "near_parallel", "overlapping"}) {
    benchmark::RegisterBenchmark(("segment_kernel/exact/" + set).c_str(), bench_segment_kernel, set)
        ->Unit(benchmark::kNanosecond);
  }
  benchmark::RegisterBenchmark("distance_chain/exact/random", bench_chain, false)
      ->Unit(benchmark::kNanosecond);
  benchmark::RegisterBenchmark("segment_kernel_chain/exact/random", bench_chain, true)
      ->Unit(benchmark::kNanosecond);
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
  for (const std::string& name : registry.names()) {
    for (const std::string set : {"random", "near_parallel", "overlapping"}) {
      benchmark::RegisterBenchmark(("distance_batch/" + name + "/" + set).c_str(),
                                   bench_backend_batch, name, set, std::string())
          ->Unit(benchmark::kMicrosecond);
    }
  }
  for (const std::string& target : capwatch::exact_simd_targets()) {
    for (const std::string set : {"random", "near_parallel", "overlapping"}) {
      benchmark::RegisterBenchmark(("distance_batch/exact@" + target + "/" + set).c_str(),
                                   bench_backend_batch, std::string("exact"), set, target)
          ->Unit(benchmark::kMicrosecond);
    }
  }
  benchmark::AddCustomContext("exact_simd_target", simd_target);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
