#include "cli.hpp"

#include "capwatch/backends/exact_simd.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/io/files.hpp"

#include <cstdlib>
#include <ostream>

namespace capwatch::cli {

int run(const std::vector<std::string>& args, Io io) {
  auto usage = [&](std::ostream& os) {
    os << "capwatch — capsule distance backends and the collision watchdog of two robots\n\n"
          "usage: capwatch <command> [options]   (capwatch <command> --help for its options)\n\n"
          "commands:\n";
    for (const Command& c : commands()) {
      os << "  " << c.name << std::string(14 - std::string(c.name).size(), ' ') << c.summary << "\n";
    }
    os << "\nexit codes: 0 success; 1 an output could not be written (disk full, closed standard\n"
          "output) or an internal error; 2 bad input, including a results folder that another\n"
          "capwatch is writing (one line on stderr naming the file, line and field)\n";
  };
  if (args.empty()) {
    usage(io.err);
    return kExitBadInput;
  }
  if (args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    usage(io.out);
    return kExitOk;
  }
  if (args[0] == "--version") {
    io.out << "capwatch 0.1.0\n";
    return kExitOk;
  }
  // A CAPWATCH_SIMD that names no available target is refused by every command, not only by those
  // that reach the exact kernel (exact_simd.hpp).
  if (const char* simd = std::getenv("CAPWATCH_SIMD"); simd != nullptr && *simd != '\0') {
    try {
      (void)exact_simd_target();
    } catch (const InputError& e) {
      io.err << "capwatch: " << e.what() << "\n";
      return kExitBadInput;
    }
  }
  for (const Command& c : commands()) {
    if (args[0] != c.name) continue;
    const InputRecord inputs;  // no output of this command may replace one of its inputs
    return c.run({args.begin() + 1, args.end()}, io);
  }
  io.err << "capwatch: unknown command '" << args[0] << "' (capwatch --help lists the commands)\n";
  return kExitBadInput;
}

}  // namespace capwatch::cli
