# The capwatch executable: the only code that parses argv. One file per command group; the flags
# shared by replay, evaluate and the service are declared once (watchdog_flags.cpp).
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)

add_library(capwatch_cli STATIC
  src/cli.cpp
  src/cli_support.cpp
  src/commands.cpp
  src/cmd_accuracy.cpp
  src/cmd_distance.cpp
  src/cmd_experiment.cpp
  src/cmd_kinematics.cpp
  src/cmd_replay.cpp
  src/cmd_service.cpp
  src/watchdog_flags.cpp
)
add_library(capwatch::cli ALIAS capwatch_cli)
target_include_directories(capwatch_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(capwatch_cli PUBLIC capwatch::experiments capwatch::viewer capwatch::service_server
  capwatch::stream_client Boost::program_options)
capwatch_target_defaults(capwatch_cli)

add_executable(capwatch src/main.cpp)
target_link_libraries(capwatch PRIVATE capwatch::cli)
capwatch_target_defaults(capwatch)
install(TARGETS capwatch RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
