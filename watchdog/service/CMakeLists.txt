# The online watchdog service, three targets so that each test links only what it tests:
#  capwatch::service         the line protocol and its state machine (no sockets, injected time) and
#                            the CellEvaluator that puts a CellWatchdog behind it;
#  capwatch::service_server  the Boost.Asio TCP server;
#  capwatch::stream_client   the robot-side client that streams a trajectory.
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)

add_library(capwatch_service src/protocol.cpp src/cell_evaluator.cpp)
add_library(capwatch::service ALIAS capwatch_service)
target_include_directories(capwatch_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(capwatch_service PUBLIC capwatch::watchdog)
capwatch_target_defaults(capwatch_service)

add_library(capwatch_service_server src/server.cpp)
add_library(capwatch::service_server ALIAS capwatch_service_server)
target_link_libraries(capwatch_service_server PUBLIC capwatch::service Boost::headers Threads::Threads)
capwatch_target_defaults(capwatch_service_server)

add_library(capwatch_stream_client src/stream_client.cpp)
add_library(capwatch::stream_client ALIAS capwatch_stream_client)
target_link_libraries(capwatch_stream_client PUBLIC capwatch::service capwatch::watchdog
  Boost::headers Threads::Threads)
capwatch_target_defaults(capwatch_stream_client)
