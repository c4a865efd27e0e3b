find_package(Boost 1.74 REQUIRED COMPONENTS program_options)

# capwatch::experiments: formats, file readers and the CLI commands (linked by the tests too).
add_library(capwatch_experiments
  src/format.cpp
  src/pairs_io.cpp
  src/pair_sets.cpp
  src/trajectory.cpp
  src/replay.cpp
  src/stats.cpp
  src/build_info.cpp
  src/experiment_config.cpp
  src/progress.cpp
  src/experiment.cpp
  src/report.cpp
  src/cli/cli.cpp
  src/cli/cli_support.cpp
  src/cli/commands.cpp
  src/cli/cmd_distance.cpp
  src/cli/cmd_replay.cpp
  src/cli/cmd_kinematics.cpp
  src/cli/cmd_accuracy.cpp
  src/cli/cmd_experiment.cpp
  src/service/service.cpp
  src/service/server.cpp
  src/service/stream_client.cpp
  src/service/cell_evaluator.cpp
  src/cli/cmd_service.cpp
)
add_library(capwatch::experiments ALIAS capwatch_experiments)
target_include_directories(capwatch_experiments PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(capwatch_experiments PUBLIC capwatch::core capwatch::backends
  capwatch::kinematics
  Boost::program_options)
capwatch_target_defaults(capwatch_experiments)
# The watchdog service: Boost.Asio is header-only; its scheduler needs threads.
find_package(Threads REQUIRED)
target_link_libraries(capwatch_experiments PUBLIC Boost::headers Threads::Threads)

# Provenance of every experiment output (build_info.cpp only, so a reconfigure rebuilds one file):
# the revision at configure time is the fallback when the binary runs outside a checkout.
execute_process(COMMAND git -C ${PROJECT_SOURCE_DIR} rev-parse HEAD
  OUTPUT_VARIABLE CAPWATCH_CONFIGURE_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE
  ERROR_QUIET RESULT_VARIABLE capwatch_git_result)
if(NOT capwatch_git_result EQUAL 0)
  set(CAPWATCH_CONFIGURE_GIT_REVISION "")
endif()
string(TOUPPER "${CMAKE_BUILD_TYPE}" capwatch_build_type_upper)
string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${capwatch_build_type_upper}}" capwatch_build_flags)
set_source_files_properties(src/build_info.cpp PROPERTIES COMPILE_DEFINITIONS
  "CAPWATCH_BUILD_GIT_REVISION=\"${CAPWATCH_CONFIGURE_GIT_REVISION}\";CAPWATCH_BUILD_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\";CAPWATCH_BUILD_COMPILER=\"${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}\";CAPWATCH_BUILD_FLAGS=\"${capwatch_build_flags}\";CAPWATCH_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\"")

if(CAPWATCH_BUILD_CLI)
  add_executable(capwatch src/cli/main.cpp)
  target_link_libraries(capwatch PRIVATE capwatch::experiments)
  capwatch_target_defaults(capwatch)
  install(TARGETS capwatch RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

if(CAPWATCH_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
