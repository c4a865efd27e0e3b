#pragma once
// What built this binary, recorded in every experiment output so that a number can be traced back.

#include <string>

namespace capwatch {

struct BuildInfo {
  /// `git rev-parse HEAD` of the source tree at run time (with "-dirty" when it has uncommitted
  /// changes), else the revision captured when CMake configured the build, else "unknown".
  std::string git_revision;
  std::string compiler;        ///< CMAKE_CXX_COMPILER_ID and version, e.g. "GNU 12.2.0"
  std::string compiler_flags;  ///< CMAKE_CXX_FLAGS plus the flags of the build type
  std::string build_type;
};

/// Computed once per process (the revision query runs git), then cached.
const BuildInfo& build_info();

}  // namespace capwatch
