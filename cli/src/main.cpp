#include "cli.hpp"

#include <iostream>

int main(int argc, char** argv) {
  std::ios::sync_with_stdio(false);
  const std::vector<std::string> args(argv + 1, argv + argc);
  const int rc = capwatch::cli::run(args, {std::cout, std::cerr});
  std::cout.flush();
  return rc;
}
