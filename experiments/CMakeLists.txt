find_package(Boost 1.74 REQUIRED COMPONENTS program_options)

# capwatch::experiments: formats, file readers and the CLI commands (linked by the tests too).
add_library(capwatch_experiments
  src/format.cpp
  src/pairs_io.cpp
  src/pair_sets.cpp
  src/trajectory.cpp
  src/cli/cli.cpp
  src/cli/cli_support.cpp
  src/cli/commands.cpp
  src/cli/cmd_distance.cpp
  src/cli/cmd_kinematics.cpp
)
add_library(capwatch::experiments ALIAS capwatch_experiments)
target_include_directories(capwatch_experiments PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(capwatch_experiments PUBLIC capwatch::core capwatch::backends
  capwatch::kinematics
  Boost::program_options)
capwatch_target_defaults(capwatch_experiments)

if(CAPWATCH_BUILD_CLI)
  add_executable(capwatch src/cli/main.cpp)
  target_link_libraries(capwatch PRIVATE capwatch::experiments)
  capwatch_target_defaults(capwatch)
  install(TARGETS capwatch RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

if(CAPWATCH_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
