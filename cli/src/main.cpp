#include "cli.hpp"

#include <cerrno>
#include <cstring>
#include <iostream>

int main(int argc, char** argv) {
  std::ios::sync_with_stdio(false);
  const std::vector<std::string> args(argv + 1, argv + argc);
  int rc = capwatch::cli::run(args, {std::cout, std::cerr});
  // Whatever printed (usage, --version, a command): unwritten output is a failure, reported once
  // (a command's own check already reported it when rc is not 0).
  errno = 0;
  if (!std::cout.flush() && rc == capwatch::cli::kExitOk) {
    const int err = errno;
    std::cerr << "capwatch: standard output: write failed"
              << (err != 0 ? std::string(": ") + std::strerror(err) : std::string()) << "\n";
    rc = capwatch::cli::kExitFailure;
  }
  return rc;
}
