add_library(capwatch_core
  src/backend.cpp
  src/capsule.cpp
  src/distance_result.cpp
  src/error.cpp
  src/frames.cpp
  src/parse.cpp
  src/registry.cpp
  src/watchdog.cpp
)
add_library(capwatch::core ALIAS capwatch_core)
set_target_properties(capwatch_core PROPERTIES EXPORT_NAME core OUTPUT_NAME capwatch_core)
target_include_directories(capwatch_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(capwatch_core PUBLIC Eigen3::Eigen)
target_compile_features(capwatch_core PUBLIC cxx_std_20)
capwatch_target_defaults(capwatch_core)

install(TARGETS capwatch_core EXPORT capwatchTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
