// capwatch backends | pair | pairs: the distance queries of the CLI contract (DESIGN §2).
#include "capwatch/backends/all.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/io/files.hpp"
#include "cli_support.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/pairs_csv.hpp"

#include <cmath>
#include <fstream>
#include <ostream>
#include <sstream>

namespace capwatch::cli {
namespace {

void add_backend_options(po::options_description& desc) {
  desc.add_options()("backend,b", po::value<std::string>()->required(),
                     "distance backend (capwatch backends lists them)")(
      "kappa-max", po::value<double>()->default_value(BackendOptions{}.kappa_max),
      ("paper backend: kappa_inf(A) above this (SI units) reports ill_conditioned" +
       limit_help(limits::kappa_max)).c_str());
}

std::unique_ptr<DistanceBackend> make_backend(const po::variables_map& vm) {
  BackendOptions options;
  options.kappa_max = number_flag(vm, "kappa-max", limits::kappa_max);
  return make_registry().create(vm["backend"].as<std::string>(), options);
}

}  // namespace

int cmd_backends(const std::vector<std::string>& args, Io io) {
  return guarded("backends", io, [&] {
    po::options_description desc("options");
    po::variables_map vm;
    if (!parse_options(args, desc,
                       "usage: capwatch backends\n\nOne line per compiled backend: name, library, "
                       "version, description (tab-separated).",
                       vm, io)) {
      return kExitOk;
    }
    for (const BackendInfo& b : make_registry().list()) {
      io.out << b.name << '\t' << b.library << '\t' << b.version << '\t' << b.description << '\n';
    }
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
                       "[--kappa-max K]\n\nPrints one JSON object: backend, distance (signed "
                       "surface distance), axis_distance (segment distance), status, case (paper "
                       "case id 1..9, 0 where it does not apply), condition (kappa_inf), point_a, "
                       "point_b. Undefined numbers are null.",
                       vm, io)) {
      return kExitOk;
    }
    const Capsule a = parse_capsule_flag(vm["a"].as<std::string>(), "--a");
    const Capsule b = parse_capsule_flag(vm["b"].as<std::string>(), "--b");
    auto backend = make_backend(vm);
    const DistanceResult r = backend->distance(a, b);
    io.out << "{\"backend\":" << json_string(std::string(backend->name()))
           << ",\"distance\":" << json_number(r.distance_m)
           << ",\"axis_distance\":" << json_number(r.axis_distance_m)
           << ",\"status\":" << json_string(std::string(to_string(r.status)))
           << ",\"case\":" << r.case_id << ",\"condition\":" << json_number(r.condition)
           << ",\"point_a\":" << json_vec3(r.point_a_W) << ",\"point_b\":" << json_vec3(r.point_b_W)
           << "}\n";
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
                       "[--kappa-max K]\n\nOutput header: " +
                           std::string(kPairsOutputHeader) +
                           "\nid = input data row from 0; undefined values are nan; case is 0 where "
                           "it does not apply; numbers in full precision (%.17g).\nThe whole input "
                           "is checked before anything is written.",
                       vm, io)) {
      return kExitOk;
    }
    auto backend = make_backend(vm);
    const std::vector<CapsulePair> pairs = read_pairs_csv(vm["input"].as<std::string>());
    std::ostringstream body;
    body << kPairsOutputHeader << '\n';
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      body << format_pair_row(i, backend->distance(pairs[i].a, pairs[i].b)) << '\n';
    }
    if (vm.count("output")) {
      write_file_atomic(vm["output"].as<std::string>(), body.str(), "--output");
    } else {
      io.out << body.str();
    }
    return kExitOk;
  });
}

}  // namespace capwatch::cli
