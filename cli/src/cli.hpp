#pragma once
// The capwatch command line, callable in-process (tests) and from main().

#include <iosfwd>
#include <string>
#include <vector>

namespace capwatch::cli {

/// Exit codes of every command.
constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;   ///< an output not written (OutputError), an internal error
constexpr int kExitBadInput = 2;  ///< bad input: one line on stderr naming file, line and field

struct Io {
  std::ostream& out;
  std::ostream& err;
};

/// Runs `capwatch <args...>` (args excludes the program name).
int run(const std::vector<std::string>& args, Io io);

/// One subcommand. `args` excludes the program and command names.
struct Command {
  const char* name;
  const char* summary;
  int (*run)(const std::vector<std::string>& args, Io io);
};

/// Every subcommand, in the order `capwatch --help` lists them.
const std::vector<Command>& commands();

}  // namespace capwatch::cli
