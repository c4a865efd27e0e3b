// capwatch experiment | merge: the experiment runner and the merge of its shards.
#include "capwatch/backends/all.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/parse.hpp"
#include "cli_support.hpp"
#include "capwatch/experiments/experiment.hpp"

#include <unistd.h>

#include <iostream>

namespace capwatch::cli {

int cmd_experiment(const std::vector<std::string>& args, Io io) {
  return guarded("experiment", io, [&] {
    const Registry registry = make_registry();
    const ParsedExperimentArgs parsed = parse_experiment_args(args, registry.names(), io.out);
    if (parsed.help) return kExitOk;
    // \r-updated progress only on a terminal; the in-process callers (tests) pass other streams.
    const bool terminal = &io.err == &std::cerr && isatty(STDERR_FILENO) == 1;
    run_experiment(parsed.config, parsed.run, registry, {io.err, terminal});
    io.out << "wrote " << parsed.config.out_dir << "/{tables.md,summary.json,timing.md,*.csv}\n";
    return kExitOk;
  });
}

int cmd_merge(const std::vector<std::string>& args, Io io) {
  return guarded("merge", io, [&] {
    po::options_description desc("options");
    desc.add_options()("out,o", po::value<std::string>()->required(), "merged results folder")(
        "dirs", po::value<std::vector<std::string>>()->multitoken()->required(),
        "the shard folders (also as plain arguments)");
    const std::string usage =
        "usage: capwatch merge DIR... --out DIR\n\n"
        "Combines the results folders of the shards 0/N .. N-1/N of one `capwatch experiment` run\n"
        "into one folder: raw rows are merged by row id, then tables.md, summary.json and the\n"
        "timings are recomputed. The result equals a single run byte for byte, except the\n"
        "run-specific files (latency.csv, timing.*, run.txt) and fcl-gjk's answers (its GJK/EPA\n"
        "differs in the last digits between runs). Every shard is first checked\n"
        "against its manifest.csv (bytes, lines and FNV-1a checksum of each file). Exits 2 when a\n"
        "shard is damaged (a row deleted, a file truncated or altered, no manifest), the folders\n"
        "hold different configs or builds, a shard is missing or repeated, a row appears twice,\n"
        "or another capwatch is writing --out; the output is then left untouched\n"
        "(docs/experiments.md).";
    desc.add_options()("help,h", "print this help and exit");
    po::positional_options_description positional;
    positional.add("dirs", -1);
    po::variables_map vm;
    check_command_line(args);
    try {
      po::store(po::command_line_parser(args)
                    .options(desc)
                    .positional(positional)
                    .style(command_line_style())
                    .run(),
                vm);
      if (vm.count("help")) {
        io.out << usage << "\n\n" << desc << "\n";
        return kExitOk;
      }
      po::notify(vm);
    } catch (const po::error& e) {
      throw_options_error(e.what());
    }
    merge_results(vm["dirs"].as<std::vector<std::string>>(), vm["out"].as<std::string>(),
                  make_registry());
    io.out << "wrote " << vm["out"].as<std::string>() << "\n";
    return kExitOk;
  });
}

}  // namespace capwatch::cli
