#include "capwatch/core/build_info.hpp"

// Compiler and flags are set by core/CMakeLists.txt on this file at configure time; the revision is
// written into build_revision.cpp when the binary is built (cmake/write_build_revision.cmake).
#ifndef CAPWATCH_BUILD_COMPILER
#error "CAPWATCH_BUILD_COMPILER must be defined by the build"
#endif

namespace capwatch {
namespace detail {
extern const char* const kBuildRevision;
}  // namespace detail

const BuildInfo& build_info() {
  static const BuildInfo info{detail::kBuildRevision, CAPWATCH_BUILD_COMPILER, CAPWATCH_BUILD_FLAGS,
                              CAPWATCH_BUILD_TYPE};
  return info;
}

}  // namespace capwatch
