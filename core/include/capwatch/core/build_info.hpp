#pragma once
// What built this binary, recorded in every experiment output so that a number can be traced back.

#include <string>

namespace capwatch {

struct BuildInfo {
  /// `git rev-parse HEAD` of the sources when this binary was built (with "-dirty" when tracked
  /// files had uncommitted changes), or "unknown" outside a checkout. It is the binary's revision,
  /// not that of the folder it happens to run in.
  std::string git_revision;
  std::string compiler;        ///< CMAKE_CXX_COMPILER_ID and version, e.g. "GNU 12.2.0"
  std::string compiler_flags;  ///< CMAKE_CXX_FLAGS plus the flags of the build type
  std::string build_type;
};

const BuildInfo& build_info();

}  // namespace capwatch
