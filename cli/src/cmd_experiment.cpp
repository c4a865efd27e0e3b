// capwatch experiment | merge: the experiment runner and the merge of its shards.
#include "capwatch/backends/all.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/parse.hpp"
#include "cli_support.hpp"
#include "capwatch/experiments/experiment.hpp"
#include "capwatch/experiments/progress.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <iostream>

namespace capwatch::cli {

namespace {

// The run's cancel flag, set by the first SIGINT or SIGTERM (a lock-free atomic: safe to store from
// a signal handler), and which signal it was.
std::atomic<bool> g_cancel{false};
volatile std::sig_atomic_t g_signal = 0;
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler stores to it");

extern "C" void on_stop_signal(int sig) {
  g_signal = sig;
  g_cancel.store(true, std::memory_order_relaxed);
}

// While a run is in progress, SIGINT and SIGTERM stop it at its next finished item (Progress::add
// throws Interrupted): the stack unwinds, the temporary folder and the lock are removed, and <out>
// stays as it was. SA_RESETHAND restores the default action, so a second signal ends the process
// at once. The previous handlers come back when the run ends.
class StopSignals {
 public:
  StopSignals() {
    g_cancel.store(false);
    g_signal = 0;
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESETHAND | SA_RESTART;  // a write the signal interrupts carries on
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ {}, old_term_ {};
};

}  // namespace

int cmd_experiment(const std::vector<std::string>& args, Io io) {
  return guarded("experiment", io, [&] {
    const Registry registry = make_registry();
    const ParsedExperimentArgs parsed = parse_experiment_args(args, registry.names(), io.out);
    if (parsed.help) return kExitOk;
    // \r-updated progress only on a terminal; the in-process callers (tests) pass other streams.
    const bool terminal = &io.err == &std::cerr && isatty(STDERR_FILENO) == 1;
    // After the line, the process ends by the signal itself (its handler restored), so that the
    // shell that sent it sees a death by SIGINT and stops a loop over shards; where the signal was
    // ignored before the run (nohup), it returns the shell's code for it instead.
    const auto end_by = [&](int sig) {
      io.out.flush();
      io.err.flush();
      std::raise(sig);
      return 128 + sig;
    };
    const auto interrupted_by = [](int sig) {
      return std::string("capwatch experiment: interrupted by ") +
             (sig == SIGTERM ? "SIGTERM" : "SIGINT");
    };
    try {
      const StopSignals signals;
      run_experiment(parsed.config, parsed.run, registry, {io.err, terminal, &g_cancel});
    } catch (const Interrupted&) {
      const int sig = g_signal == SIGTERM ? SIGTERM : SIGINT;
      io.err << (terminal ? "\n" : "") << interrupted_by(sig) << "; nothing written, "
             << parsed.config.out_dir << " is as it was\n";
      return end_by(sig);
    }
    io.out << "wrote " << parsed.config.out_dir << "/{tables.md,summary.json,timing.md,*.csv}\n";
    if (const int sig = g_signal; sig != 0) {  // it came after the last item: the results stand
      io.err << interrupted_by(sig) << " after the results were written\n";
      return end_by(sig);
    }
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
    // As experiment's --out (it was an internal error: "cannot make absolute path").
    check_not_empty(vm, "out", "empty folder name");
    merge_results(vm["dirs"].as<std::vector<std::string>>(), vm["out"].as<std::string>(),
                  make_registry());
    io.out << "wrote " << vm["out"].as<std::string>() << "\n";
    return kExitOk;
  });
}

}  // namespace capwatch::cli
