// capwatch backends | pair | pairs: the distance queries of the CLI contract (DESIGN §2).
#include "capwatch/backends/all.hpp"
#include "capwatch/backends/exact_simd.hpp"
#include "capwatch/backends/guarded.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/io/files.hpp"
#include "backend_flags.hpp"
#include "cli_support.hpp"
#include "watchdog_flags.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/pairs_csv.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <ostream>
#include <sstream>

namespace capwatch::cli {

void add_backend_options(po::options_description& desc) {
  desc.add_options()("backend,b", po::value<std::string>()->required(),
                     "distance backend (capwatch backends lists them)")(
      "kappa-max", po::value<double>()->default_value(BackendOptions{}.kappa_max),
      ("paper backend: kappa_inf(A) above this (SI units) reports ill_conditioned" +
       limit_help(limits::kappa_max)).c_str());
  add_guard_flags(desc, "time box of one guarded query in seconds (default " +
                            format_double(kDefaultGuardTimeout_s) + ")");
}

namespace {

// The exit-code policy of pair and pairs when the guard failed a query (the worker crashed, was
// killed or exceeded the time box): every result is still written, stderr names the query.
const char* const kGuardExitHelp =
    "\nExit 0 when every query ran; exit 1 when the guard failed a query (the library crashed,\n"
    "aborted or spun past --guard-timeout): its status is failed, the rest is answered, and\n"
    "stderr says which query failed and why; exit 2 for bad input.";

}  // namespace

std::unique_ptr<DistanceBackend> make_backend(const po::variables_map& vm) {
  BackendOptions options;
  options.kappa_max = number_flag(vm, "kappa-max", limits::kappa_max);
  read_guard_flags(vm, options);
  return make_registry().create(vm["backend"].as<std::string>(), options);
}

namespace {

// Rows per batch of `pairs`: one round trip each when guarded.
constexpr std::size_t kPairsRowsPerBatch = 256;

// Every row's result, in batches; a batch the guard failed is redone row by row so that the row
// that crashed or spun fails alone. Each row the guard failed is named on io.err and counted.
std::vector<DistanceResult> distance_rows(DistanceBackend& backend,
                                          const std::vector<CapsulePair>& pairs,
                                          std::size_t& failed_rows, Io io) {
  std::vector<DistanceResult> out(pairs.size());
  std::vector<Capsule> capsules;
  std::vector<PairIndex> index;
  for (std::size_t first = 0; first < pairs.size(); first += kPairsRowsPerBatch) {
    const std::size_t n = std::min(kPairsRowsPerBatch, pairs.size() - first);
    capsules.clear();
    index.clear();
    for (std::size_t i = 0; i < n; ++i) {
      capsules.push_back(pairs[first + i].a);
      capsules.push_back(pairs[first + i].b);
      index.push_back({static_cast<std::uint32_t>(2 * i), static_cast<std::uint32_t>(2 * i + 1)});
    }
    distance_batch_isolating_failures(
        backend, capsules, index, std::span<DistanceResult>(out.data() + first, n),
        [&](std::size_t i, const std::string& failure) {
          ++failed_rows;
          io.err << "capwatch pairs: row " << first + i << ": failed: " << failure << "\n";
        });
  }
  return out;
}

}  // namespace

int cmd_backends(const std::vector<std::string>& args, Io io) {
  return guarded("backends", io, [&] {
    po::options_description desc("options");
    po::variables_map vm;
    if (!parse_options(args, desc,
                       "usage: capwatch backends\n\nOne line per compiled backend: name, library, "
                       "version, description, crash-safe\n(tab-separated). crash-safe is no for a "
                       "library that can abort, fault or spin on some\ninputs: --guard auto runs "
                       "it in a worker process, and the watchdog service refuses it\nunguarded. "
                       "Then one comment line, '# simd\t<target>\t<available>': the SIMD\ntarget "
                       "the exact batch kernel runs on (AVX3, AVX2, SSE4, EMU128 or SCALAR; none "
                       "in a\nbuild without SIMD) and the comma-separated targets this build and "
                       "CPU offer, best\nfirst. CAPWATCH_SIMD=<target> (or scalar, the last one) "
                       "forces a lower one for any\ncommand; a name that is not available is an "
                       "error (exit 2).",
                       vm, io)) {
      return kExitOk;
    }
    for (const BackendInfo& b : make_registry().list()) {
      io.out << b.name << '\t' << b.library << '\t' << b.version << '\t' << b.description << '\t'
              << (b.crash_safe ? "yes" : "no") << '\n';
    }
    std::string available;
    for (const std::string& t : exact_simd_targets()) available += (available.empty() ? "" : ",") + t;
    io.out << "# simd\t" << exact_simd_target() << '\t' << (available.empty() ? "none" : available)
           << '\n';
    return kExitOk;
  });
}

int cmd_pair(const std::vector<std::string>& args, Io io) {
  return guarded("pair", io, [&] {
    po::options_description desc("options");
    add_backend_options(desc);
    desc.add_options()("a", po::value<std::string>()->required(),
                       "capsule a: x0,y0,z0,x1,y1,z1,r (metres)")(
        "b", po::value<std::string>()->required(), "capsule b: x0,y0,z0,x1,y1,z1,r (metres)");
    po::variables_map vm;
    if (!parse_options(args, desc,
                       "usage: capwatch pair --backend B --a x0,y0,z0,x1,y1,z1,r --b ... "
                       "[--kappa-max K]\n         [--guard auto|on|off] [--guard-timeout S]\n\n"
                       "Prints one JSON object: backend, distance (signed surface distance), "
                       "axis_distance (segment distance), status, case (paper case id 1..9, 0 "
                       "where it does not apply), condition (kappa_inf), point_a, point_b. "
                       "Undefined numbers are null; an infinite one (the condition of a "
                       "parallel or degenerate pair) is 1e999, which JSON readers take as "
                       "infinity.\n" +
                           std::string(kGuardExitHelp),
                       vm, io)) {
      return kExitOk;
    }
    const Capsule a = parse_capsule_flag(vm["a"].as<std::string>(), "--a");
    const Capsule b = parse_capsule_flag(vm["b"].as<std::string>(), "--b");
    auto backend = make_backend(vm);
    note(io, "pair", unused_flag_note(vm, {vm["backend"].as<std::string>()}, nullptr));
    const DistanceResult r = backend->distance(a, b);
    const std::string failure = guard_failure(*backend);
    io.out << "{\"backend\":" << json_string(std::string(backend->name()))
           << ",\"distance\":" << json_number(r.distance_m)
           << ",\"axis_distance\":" << json_number(r.axis_distance_m)
           << ",\"status\":" << json_string(std::string(to_string(r.status)))
           << ",\"case\":" << r.case_id << ",\"condition\":" << json_number(r.condition)
           << ",\"point_a\":" << json_vec3(r.point_a_W) << ",\"point_b\":" << json_vec3(r.point_b_W)
           << "}\n";
    if (!failure.empty()) {
      io.err << "capwatch pair: failed: " << failure << "\n";
      return kExitFailure;
    }
    return kExitOk;
  });
}

int cmd_pairs(const std::vector<std::string>& args, Io io) {
  return guarded("pairs", io, [&] {
    po::options_description desc("options");
    add_backend_options(desc);
    desc.add_options()("input,i", po::value<std::string>()->required(),
                       std::string("pair CSV, header ") .append(kPairsInputHeader).c_str())(
        "output,o", po::value<std::string>(), "output CSV (default: standard output)");
    po::variables_map vm;
    if (!parse_options(args, desc,
                       "usage: capwatch pairs --backend B --input pairs.csv [--output out.csv] "
                       "[--kappa-max K]\n         [--guard auto|on|off] [--guard-timeout S]\n\n"
                       "Output header: " +
                           std::string(kPairsOutputHeader) +
                           "\nid = input data row from 0; undefined values are nan; case is 0 where "
                           "it does not apply; numbers in full precision (%.17g).\nThe whole input "
                           "is checked before anything is written.\nGuarded, the rows go to the "
                           "worker in batches of " + std::to_string(kPairsRowsPerBatch) +
                           "; a batch that fails is redone row by row,\nso that a row that "
                           "crashes or spins fails alone.\n" + kGuardExitHelp,
                       vm, io)) {
      return kExitOk;
    }
    check_output_files(vm, {"output"});
    auto backend = make_backend(vm);
    const std::vector<CapsulePair> pairs = read_pairs_csv(vm["input"].as<std::string>());
    note(io, "pairs", unused_flag_note(vm, {vm["backend"].as<std::string>()}, nullptr));
    std::size_t failed_rows = 0;
    const std::vector<DistanceResult> results = distance_rows(*backend, pairs, failed_rows, io);
    std::ostringstream body;
    body << kPairsOutputHeader << '\n';
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      body << format_pair_row(i, results[i]) << '\n';
    }
    if (vm.count("output")) {
      write_file_atomic(vm["output"].as<std::string>(), body.str(), "--output");
    } else {
      io.out << body.str();
    }
    return failed_rows == 0 ? kExitOk : kExitFailure;
  });
}

}  // namespace capwatch::cli
