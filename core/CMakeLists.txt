# capwatch::core: value types, the backend interface and registry, the eq. (3)-(5) watchdog cycle,
# the project's one INI reader, CSV reader, atomic file writer and thread pool; Eigen only.
find_package(Threads REQUIRED)

set(capwatch_revision_cpp ${CMAKE_CURRENT_BINARY_DIR}/build_revision.cpp)
add_custom_target(capwatch_build_revision
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DOUT=${capwatch_revision_cpp}
          -P ${PROJECT_SOURCE_DIR}/cmake/write_build_revision.cmake
  BYPRODUCTS ${capwatch_revision_cpp}
  COMMENT "capwatch: recording the source revision"
  VERBATIM)

add_library(capwatch_core
  src/backend.cpp
  src/build_info.cpp
  ${capwatch_revision_cpp}
  src/capsule.cpp
  src/capsule_buffer.cpp
  src/distance_result.cpp
  src/error.cpp
  src/format.cpp
  src/frames.cpp
  src/limits.cpp
  src/io/csv.cpp
  src/io/files.cpp
  src/io/ini.cpp
  src/io/pairs_csv.cpp
  src/pair_sets.cpp
  src/parse.cpp
  src/registry.cpp
  src/stats.cpp
  src/watchdog.cpp
)
add_dependencies(capwatch_core capwatch_build_revision)
# The lean batches' result check: vectorised with Highway (one copy per x86 target, dispatched at
# run time, as the exact kernel) or a plain loop.
if(CAPWATCH_WITH_SIMD)
  target_sources(capwatch_core PRIVATE src/check_batch.cpp src/capsule_fill.cpp)
  # foreach_target.h re-includes check_batch.cpp and capsule_fill.cpp by name
  # (HWY_TARGET_INCLUDE).
  target_include_directories(capwatch_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  capwatch_link_highway(capwatch_core)
else()
  target_sources(capwatch_core PRIVATE src/check_batch_portable.cpp src/capsule_fill_portable.cpp)
endif()
# The arithmetic of the checks is the written one: no compiler-fused a*b+c, so that every target
# and the scalar check round alike.
set_source_files_properties(src/backend.cpp src/check_batch.cpp src/check_batch_portable.cpp
  src/capsule_fill.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The watchdog cycle's square roots vectorise only where they need not set errno (a negative
# argument, which a norm never is; the values are the same), its quotients only where the compiler
# may compute one whose result a select then discards (a sphere's r / 0; -fno-trapping-math: no
# program here unmasks floating-point traps, and the values are the same), and no a*b + c of eq. (3)
# is fused, so that a build for a CPU with FMA decides on the same margins as any other.
# capsule_buffer.cpp: the buffer's per-capsule quotients, for the same reasons.
set_source_files_properties(src/watchdog.cpp src/capsule_buffer.cpp PROPERTIES COMPILE_OPTIONS
  "-fno-math-errno;-fno-trapping-math;-ffp-contract=off")
add_library(capwatch::core ALIAS capwatch_core)
set_target_properties(capwatch_core PROPERTIES EXPORT_NAME core OUTPUT_NAME capwatch_core)
target_include_directories(capwatch_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(capwatch_core PUBLIC Eigen3::Eigen Threads::Threads)
target_compile_features(capwatch_core PUBLIC cxx_std_20)
capwatch_target_defaults(capwatch_core)

# Provenance of every experiment output: compiler and flags known at configure time.
string(TOUPPER "${CMAKE_BUILD_TYPE}" capwatch_build_type_upper)
string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${capwatch_build_type_upper}}" capwatch_build_flags)
set_source_files_properties(src/build_info.cpp PROPERTIES COMPILE_DEFINITIONS
  "CAPWATCH_BUILD_COMPILER=\"${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}\";CAPWATCH_BUILD_FLAGS=\"${capwatch_build_flags}\";CAPWATCH_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\"")

install(TARGETS capwatch_core EXPORT capwatchTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
