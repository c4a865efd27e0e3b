# capwatch::watchdog: the runtime. CellWatchdog (joint samples of every robot -> verdict: the one
# place of the cell cycle, the joint-speed rule and the bad-sample rule), trajectories and their CSV
# files, replay, ground truth and the one outcome classification.
add_library(capwatch_watchdog
  src/cell_watchdog.cpp
  src/ground_truth.cpp
  src/outcome.cpp
  src/replay.cpp
  src/trajectory.cpp
)
add_library(capwatch::watchdog ALIAS capwatch_watchdog)
set_target_properties(capwatch_watchdog PROPERTIES EXPORT_NAME watchdog)
target_include_directories(capwatch_watchdog PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(capwatch_watchdog PUBLIC capwatch::core capwatch::kinematics
  capwatch::backend_exact capwatch::backend_reference)
capwatch_target_defaults(capwatch_watchdog)

add_subdirectory(service)
