// capwatch accuracy: every chosen backend against `reference` on the seeded pair sets, as Markdown.
// The reference answer of each pair is computed once and shared by all backends.
#include "capwatch/backends/all.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/core/parse.hpp"
#include "capwatch/core/build_info.hpp"
#include "cli_support.hpp"
#include "watchdog_flags.hpp"
#include "capwatch/core/pair_sets.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <sstream>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <ostream>
#include <stdexcept>

namespace capwatch::cli {
namespace {

constexpr std::array kNonOk{Status::ill_conditioned, Status::parallel, Status::degenerate,
                            Status::unsupported, Status::failed};

struct Tally {
  std::size_t pairs = 0;
  std::size_t answered = 0;
  std::map<Status, std::size_t> non_ok;
  std::vector<double> abs_error_m;     ///< |distance - reference| of the answered pairs
  double max_over_m = 0.0;             ///< largest distance - reference (the unsafe side)
  std::size_t wrong_intersects = 0;    ///< intersects(a, b, 0) != (reference distance <= 0)
  std::size_t missed_collisions = 0;   ///< of those: reference overlaps, backend says clear
  std::size_t aborted = 0;             ///< pairs on which the library killed its process
  double seconds = 0.0;                ///< wall time of the backend's queries (not a benchmark)
};

// What one pair gave, sent from the worker process to the parent.
struct Outcome {
  std::uint64_t index = 0;
  double distance_m = 0.0;
  std::int32_t status = 0;
  std::int32_t intersects = 0;
};

void read_exactly(int fd, char* buf, std::size_t n, std::size_t& got) {
  got = 0;
  while (got < n) {
    const ssize_t k = ::read(fd, buf + got, n - got);
    if (k <= 0) return;  // EOF (the worker ended or died) or an error: the caller checks got
    got += static_cast<std::size_t>(k);
  }
}

// Runs the backend on pairs[first, last) in a forked worker that sends its outcomes in batches of
// `batch`, and feeds each outcome to `take`. Returns the index after the last outcome received:
// `last` when the worker finished, else a pair at or before the one it died on (exactly that pair
// when batch == 1). A library that calls abort() (FCL 0.7's EPA asserts on some near-parallel
// pairs) thus costs one pair instead of the whole run.
template <class Take>
std::size_t run_worker(DistanceBackend& backend, const std::vector<CapsulePair>& pairs,
                       std::size_t first, std::size_t last, std::size_t batch_size, Take&& take) {
  int fds[2];
  if (::pipe(fds) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::close(fds[0]);
    std::vector<Outcome> batch;
    batch.reserve(batch_size);
    auto flush = [&] {
      const char* p = reinterpret_cast<const char*>(batch.data());
      std::size_t left = batch.size() * sizeof(Outcome);
      while (left > 0) {
        const ssize_t k = ::write(fds[1], p, left);
        if (k <= 0) ::_exit(3);
        p += k;
        left -= static_cast<std::size_t>(k);
      }
      batch.clear();
    };
    for (std::size_t i = first; i < last; ++i) {
      const DistanceResult r = backend.distance(pairs[i].a, pairs[i].b);
      Outcome o;
      o.index = i;
      o.distance_m = r.distance_m;
      o.status = static_cast<std::int32_t>(r.status);
      o.intersects = backend.intersects(pairs[i].a, pairs[i].b, 0.0) ? 1 : 0;
      batch.push_back(o);
      // A system call per pair would dominate fast backends; a death loses at most the unflushed
      // batch, which the caller re-runs one pair per batch to find the pair that killed it.
      if (batch.size() == batch_size) flush();
    }
    flush();
    ::_exit(0);  // no destructors, no flushing of the parent's buffered output
  }
  ::close(fds[1]);
  std::size_t next = first;
  Outcome o;
  std::size_t got = 0;
  while (true) {
    read_exactly(fds[0], reinterpret_cast<char*>(&o), sizeof o, got);
    if (got != sizeof o) break;
    take(o);
    next = static_cast<std::size_t>(o.index) + 1;
  }
  ::close(fds[0]);
  int wstatus = 0;
  ::waitpid(pid, &wstatus, 0);
  return next;
}

constexpr std::size_t kBatch = 1024;

// Every pair of the set through isolated workers; returns the number of pairs that killed one.
template <class Take>
std::size_t run_isolated(DistanceBackend& backend, const std::vector<CapsulePair>& pairs,
                         Take&& take) {
  std::size_t aborted = 0;
  std::size_t first = 0;
  while (first < pairs.size()) {
    const std::size_t stop = run_worker(backend, pairs, first, pairs.size(), kBatch, take);
    if (stop == pairs.size()) break;
    // The worker died within [stop, stop + kBatch): re-run that range one pair per batch, so each
    // death points at exactly the pair that caused it.
    const std::size_t end = std::min(pairs.size(), stop + kBatch);
    std::size_t at = run_worker(backend, pairs, stop, end, 1, take);
    while (at < end) {
      ++aborted;
      at = run_worker(backend, pairs, at + 1, end, 1, take);
    }
    first = end;
  }
  return aborted;
}

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2e", v);
  return buf;
}

std::string non_ok_cell(const Tally& t) {
  std::string s;
  for (Status st : kNonOk) {
    const auto it = t.non_ok.find(st);
    if (it == t.non_ok.end()) continue;
    s += (s.empty() ? "" : ", ") + std::string(to_string(st)) + " " + std::to_string(it->second);
  }
  return s.empty() ? "-" : s;
}

void write_row(std::ostream& os, const std::string& backend, Tally& t) {
  std::string max_err = "-", p99_err = "-", max_over = "-";
  if (!t.abs_error_m.empty()) {
    auto& e = t.abs_error_m;
    // Nearest-rank p99: the smallest error that at least 99 % of the answered pairs do not exceed.
    const std::size_t rank =
        static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(e.size()))) - 1;
    std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(rank), e.end());
    p99_err = sci(e[rank]);
    max_err = sci(*std::max_element(e.begin(), e.end()));
    max_over = sci(t.max_over_m);
  }
  char seconds[32];
  std::snprintf(seconds, sizeof seconds, "%.1f", t.seconds);
  os << "| " << backend << " | " << t.pairs << " | " << t.answered << " | " << non_ok_cell(t)
     << " | " << t.aborted << " | " << max_err << " | " << p99_err << " | " << max_over << " | "
     << t.wrong_intersects << " | " << t.missed_collisions << " | " << seconds << " |\n";
}

std::vector<std::string> list_flag(const po::variables_map& vm, const char* flag,
                                   const std::vector<std::string>& all) {
  if (!vm.count(flag)) return all;
  return split_list(vm[flag].as<std::string>(), std::string("--") + flag);
}

std::size_t count_flag(const po::variables_map& vm, const char* flag) {
  return static_cast<std::size_t>(integer_flag(vm, flag, limits::pair_count));
}

constexpr const char* kUsage =
    "usage: capwatch accuracy [--pairs N] [--adversarial-pairs M] [--seed S] [--backends LIST]\n"
    "                         [--sets LIST] [--output FILE]\n"
    "\n"
    "Runs every chosen backend on seeded capsule pairs and compares it with the quad-precision\n"
    "`reference` backend. The set `random` has N pairs; every other set (the adversarial ones:\n"
    "near_parallel, crossing, touching, zero_length, far, overlapping) has M pairs. Sets are drawn\n"
    "from the seed, so a run is reproducible bit for bit.\n"
    "\n"
    "Output: Markdown, one table per set with one row per backend. Columns:\n"
    "  pairs        pairs in the set\n"
    "  ok           pairs the backend answered (status ok)\n"
    "  non-ok       count of each other status (ill_conditioned, parallel, degenerate,\n"
    "               unsupported, failed); such pairs carry no number and are left out of the errors\n"
    "  aborted      pairs on which the library killed the process (each backend runs in a child\n"
    "               process, so such a pair is counted and the run goes on); no outcome\n"
    "  max |err|    largest |distance - reference distance| over the answered pairs (metres)\n"
    "  p99 |err|    99th percentile (nearest rank) of the same\n"
    "  max over     largest distance - reference (metres): an over-estimate is the unsafe side\n"
    "  wrong isect  pairs where intersects(a, b, 0) disagrees with reference distance <= 0\n"
    "               (a backend that cannot decide answers true, see DistanceBackend::intersects)\n"
    "  missed       of those, pairs that overlap by the reference but the backend calls clear\n"
    "  s            wall seconds of the backend on the set (distance and intersects; a rough\n"
    "               figure, capwatch_bench_distance measures latency)\n"
    "In the touching set the reference distance is zero up to the rounding of the double inputs, so\n"
    "its intersects truth is decided at that level.\n"
    "A header records the settings, the revision, the compiler and its flags, and the backend\n"
    "versions.";

po::options_description accuracy_options() {
  po::options_description desc("options");
  desc.add_options()("pairs,n", po::value<std::string>()->default_value("100000"),
                     ("N: pairs in the random set" + limit_help(limits::pair_count)).c_str())(
      "adversarial-pairs,m", po::value<std::string>()->default_value("10000"),
      ("M: pairs in each adversarial set" + limit_help(limits::pair_count)).c_str())(
      "seed,s", po::value<std::string>()->default_value("1"),
      ("seed of every pair set" + limit_help(limits::seed)).c_str())(
      "backends,b", po::value<std::string>(),
      "comma-separated backend names (default: every compiled backend)")(
      "sets", po::value<std::string>(),
      "comma-separated pair sets (default: random and every adversarial set)")(
      "output,o", po::value<std::string>(), "write the tables to FILE (default: standard output)");
  return desc;
}

// The header names the run and the build, so that a table can be traced back to both.
void write_accuracy_header(std::ostream& os, std::size_t n_random, std::size_t n_adversarial,
                           std::uint64_t seed, const Registry& registry,
                           const std::vector<std::string>& backend_names) {
  const BuildInfo& build = build_info();
  os << "<!-- capwatch accuracy --pairs " << n_random << " --adversarial-pairs " << n_adversarial
     << " --seed " << seed << "; revision " << build.git_revision << "; " << build.compiler
     << " " << build.build_type << " " << build.compiler_flags << " -->\n\n";
  os << "Backends:";
  for (const BackendInfo& info : registry.list()) {
    if (std::find(backend_names.begin(), backend_names.end(), info.name) != backend_names.end()) {
      os << " " << info.name << " (" << info.library << " " << info.version << ");";
    }
  }
  os << "\n";
}

Tally tally_backend(DistanceBackend& backend, const std::vector<CapsulePair>& pairs,
                    const std::vector<double>& ref_m) {
  Tally t;
  t.pairs = pairs.size();
  t.abs_error_m.reserve(pairs.size());
  auto take = [&](const Outcome& o) {
    const std::size_t i = static_cast<std::size_t>(o.index);
    const auto status = static_cast<Status>(o.status);
    if (status == Status::ok) {
      ++t.answered;
      t.abs_error_m.push_back(std::abs(o.distance_m - ref_m[i]));
      t.max_over_m = std::max(t.max_over_m, o.distance_m - ref_m[i]);
    } else {
      ++t.non_ok[status];
    }
    const bool truth = ref_m[i] <= 0.0;
    if ((o.intersects != 0) != truth) {
      ++t.wrong_intersects;
      if (truth) ++t.missed_collisions;
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  t.aborted = run_isolated(backend, pairs, take);
  t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return t;
}

// One table: every backend on one pair set, against the reference.
void write_set_table(std::ostream& os, const std::string& set, std::size_t n, std::uint64_t seed,
                     DistanceBackend& reference,
                     std::vector<std::unique_ptr<DistanceBackend>>& backends) {
  const std::vector<CapsulePair> pairs = pair_set(set, n, seed);
  std::vector<double> ref_m(pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    ref_m[i] = reference.distance(pairs[i].a, pairs[i].b).distance_m;
  }
  os << "\n### " << set << " (" << n << " pairs, seed " << seed << ")\n\n"
     << "| backend | pairs | ok | non-ok | aborted | max \\|err\\| (m) | p99 \\|err\\| (m) "
        "| max over (m) | wrong isect | missed | s |\n"
     << "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|\n";
  for (auto& backend : backends) {
    Tally t = tally_backend(*backend, pairs, ref_m);
    write_row(os, std::string(backend->name()), t);
  }
}

}  // namespace

int cmd_accuracy(const std::vector<std::string>& args, Io io) {
  return guarded("accuracy", io, [&] {
    po::options_description desc = accuracy_options();
    po::variables_map vm;
    if (!parse_options(args, desc, kUsage, vm, io)) return kExitOk;
    check_output_files(vm, {"output"});

    const std::size_t n_random = count_flag(vm, "pairs");
    const std::size_t n_adversarial = count_flag(vm, "adversarial-pairs");
    const auto seed = static_cast<std::uint64_t>(integer_flag(vm, "seed", limits::seed));
    const Registry registry = make_registry();
    const std::vector<std::string> backend_names = list_flag(vm, "backends", registry.names());
    const std::vector<std::string> set_names = list_flag(vm, "sets", pair_set_names());
    // Check every name before the long run starts.
    std::vector<std::unique_ptr<DistanceBackend>> backends;
    for (const auto& name : backend_names) check_backend(registry, name, "--backends");
    for (const auto& name : backend_names) backends.push_back(registry.create(name));
    for (const auto& set : set_names) check_pair_set_name(set, "--sets");
    // With --output the tables are collected and written at the end, atomically.
    std::ostringstream file;
    std::ostream& os = vm.count("output") ? static_cast<std::ostream&>(file) : io.out;
    write_accuracy_header(os, n_random, n_adversarial, seed, registry, backend_names);

    auto reference = registry.create("reference");
    for (const std::string& set : set_names) {
      write_set_table(os, set, set == "random" ? n_random : n_adversarial, seed, *reference,
                      backends);
      os.flush();
      io.err << "accuracy: " << set << " done\n";
    }
    if (vm.count("output")) write_file_atomic(vm["output"].as<std::string>(), file.str(), "--output");
    return kExitOk;
  });
}

}  // namespace capwatch::cli
