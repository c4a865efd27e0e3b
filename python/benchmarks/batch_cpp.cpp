// The C++ side of python/benchmarks/bench_python.py: the same batch as Backend.distance_batch(a, b)
// (capsules a then b, pairs (i, N + i)), timed around DistanceBackend::distance_batch alone.
//   capwatch_python_batch_bench BACKEND ROWS.f64 N REPEATS  ->  one line: the median seconds
// ROWS.f64 holds N rows of a followed by N rows of b, 7 float64 each (numpy's tofile).
#include "capwatch/backends/all.hpp"
#include "capwatch/core/backend.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 5) {
    std::cerr << "usage: capwatch_python_batch_bench BACKEND ROWS.f64 N REPEATS\n";
    return 2;
  }
  const std::string name = argv[1];
  const std::size_t n = std::stoul(argv[3]);
  const int repeats = std::stoi(argv[4]);
  std::vector<double> rows(14 * n);
  std::ifstream in(argv[2], std::ios::binary);
  in.read(reinterpret_cast<char*>(rows.data()), static_cast<std::streamsize>(rows.size() * 8));
  if (!in) {
    std::cerr << "cannot read " << 14 * n << " float64 from " << argv[2] << "\n";
    return 2;
  }
  std::vector<capwatch::Capsule> capsules(2 * n);
  for (std::size_t i = 0; i < 2 * n; ++i) {
    const double* r = rows.data() + 7 * i;
    capsules[i].p0_W = {r[0], r[1], r[2]};
    capsules[i].p1_W = {r[3], r[4], r[5]};
    capsules[i].radius_m = r[6];
  }
  std::vector<capwatch::PairIndex> pairs(n);
  for (std::size_t i = 0; i < n; ++i) {
    pairs[i] = {static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(n + i)};
  }
  auto backend = capwatch::make_registry().create(name);
  std::vector<capwatch::DistanceResult> out(n);
  std::vector<double> times;
  double checksum = 0.0;
  for (int k = 0; k < repeats; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    backend->distance_batch(capsules, pairs, out);
    const auto t1 = std::chrono::steady_clock::now();
    times.push_back(std::chrono::duration<double>(t1 - t0).count());
    checksum += out[n / 2].axis_distance_m;
  }
  std::sort(times.begin(), times.end());
  std::printf("%.9g %.17g\n", times[times.size() / 2], checksum);
  return 0;
}
