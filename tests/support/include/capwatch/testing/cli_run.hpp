#pragma once
// Runs the capwatch command line in-process (the same cli::run that main() calls).

#include "cli.hpp"

#include <sstream>
#include <string>
#include <vector>

namespace capwatch::testing {

struct CliRun {
  int rc = -1;
  std::string out, err;
};

inline CliRun cli_run(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  const int rc = cli::run(args, {out, err});
  return {rc, out.str(), err.str()};
}

}  // namespace capwatch::testing
