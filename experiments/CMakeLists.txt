# capwatch::experiments: the offline pipeline only: experiment configs (INI + flags), sweeps, the
# trajectory generator, metrics, the report (one function per table), shards and merge, evaluate.
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)

add_library(capwatch_experiments
  src/evaluate.cpp
  src/experiment.cpp
  src/experiment_config.cpp
  src/progress.cpp
  src/report.cpp
  src/trajectory_generator.cpp
)
add_library(capwatch::experiments ALIAS capwatch_experiments)
target_include_directories(capwatch_experiments PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(capwatch_experiments PUBLIC capwatch::watchdog capwatch::backends
  PRIVATE Boost::program_options)
capwatch_target_defaults(capwatch_experiments)

if(CAPWATCH_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
