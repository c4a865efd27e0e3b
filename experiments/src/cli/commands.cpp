// The table of subcommands. Each command lives in its own cmd_<name>.cpp.
#include "capwatch/experiments/cli.hpp"

namespace capwatch::cli {

int cmd_backends(const std::vector<std::string>& args, Io io);
int cmd_pair(const std::vector<std::string>& args, Io io);
int cmd_pairs(const std::vector<std::string>& args, Io io);

const std::vector<Command>& commands() {
  static const std::vector<Command> table{
      {"backends", "list the compiled distance backends with their library versions", cmd_backends},
      {"pair", "distance between two capsules given on the command line (JSON)", cmd_pair},
      {"pairs", "distances for every row of a pair CSV file (CSV)", cmd_pairs},
  };
  return table;
}

}  // namespace capwatch::cli
