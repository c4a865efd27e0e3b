#include "capwatch/experiments/build_info.hpp"

#include <array>
#include <cstdio>
#include <memory>
#include <string>

// Set by experiments/CMakeLists.txt on this file only, so that a reconfigure rebuilds one object.
#ifndef CAPWATCH_BUILD_GIT_REVISION
#error "CAPWATCH_BUILD_GIT_REVISION must be defined by the build"
#endif

namespace capwatch {
namespace {

// Runs a shell command and returns its standard output without the trailing newline ("" on failure).
std::string command_output(const std::string& command) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) return {};
  std::string out;
  std::array<char, 256> buf{};
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), pipe.get())) out += buf.data();
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

std::string run_time_revision() {
  const std::string dir = CAPWATCH_BUILD_SOURCE_DIR;
  const std::string git = "git -C '" + dir + "' ";
  const std::string head = command_output(git + "rev-parse HEAD 2>/dev/null");
  if (head.size() != 40) return {};
  // Only tracked files count: build folders and results inside the tree are not the source.
  const std::string changes = command_output(git + "status --porcelain --untracked-files=no 2>/dev/null");
  return changes.empty() ? head : head + "-dirty";
}

}  // namespace

const BuildInfo& build_info() {
  static const BuildInfo info = [] {
    BuildInfo b;
    b.git_revision = run_time_revision();
    if (b.git_revision.empty()) b.git_revision = CAPWATCH_BUILD_GIT_REVISION;
    if (b.git_revision.empty()) b.git_revision = "unknown";
    b.compiler = CAPWATCH_BUILD_COMPILER;
    b.compiler_flags = CAPWATCH_BUILD_FLAGS;
    b.build_type = CAPWATCH_BUILD_TYPE;
    return b;
  }();
  return info;
}

}  // namespace capwatch
