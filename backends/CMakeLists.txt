# capwatch_add_backend(<name> SOURCES ... [LIBS ...]): one target per backend, capwatch::backend_<name>.
function(capwatch_add_backend name)
  # EXPORT: install and export the target (only backends without third-party dependencies are
  # exported, so that find_package(capwatch) needs nothing but Eigen).
  cmake_parse_arguments(ARG "EXPORT" "" "SOURCES;LIBS" ${ARGN})
  set(target capwatch_backend_${name})
  add_library(${target} ${ARG_SOURCES})
  add_library(capwatch::backend_${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME backend_${name})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC capwatch::core PRIVATE ${ARG_LIBS})
  capwatch_target_defaults(${target})
  if(ARG_EXPORT)
    install(TARGETS ${target} EXPORT capwatchTargets
      ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
    install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  endif()
endfunction()

add_subdirectory(paper)
add_subdirectory(exact)
add_subdirectory(reference)
add_subdirectory(guarded)

set(CAPWATCH_BACKEND_TARGETS capwatch::backend_paper capwatch::backend_exact
  capwatch::backend_reference capwatch::backend_guarded)
set(CAPWATCH_BACKEND_DEFINES "")
if(CAPWATCH_WITH_FCL)
  add_subdirectory(fcl)
  list(APPEND CAPWATCH_BACKEND_TARGETS capwatch::backend_fcl)
  list(APPEND CAPWATCH_BACKEND_DEFINES CAPWATCH_HAS_FCL)
endif()
if(CAPWATCH_WITH_BULLET)
  add_subdirectory(bullet)
  list(APPEND CAPWATCH_BACKEND_TARGETS capwatch::backend_bullet)
  list(APPEND CAPWATCH_BACKEND_DEFINES CAPWATCH_HAS_BULLET)
endif()
if(CAPWATCH_WITH_LIBCCD)
  add_subdirectory(libccd)
  list(APPEND CAPWATCH_BACKEND_TARGETS capwatch::backend_libccd)
  list(APPEND CAPWATCH_BACKEND_DEFINES CAPWATCH_HAS_LIBCCD)
endif()

# capwatch::backends: every compiled backend and register_compiled_backends().
add_library(capwatch_backends all/src/all.cpp)
add_library(capwatch::backends ALIAS capwatch_backends)
set_target_properties(capwatch_backends PROPERTIES EXPORT_NAME backends)
target_include_directories(capwatch_backends PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/all/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(capwatch_backends PUBLIC ${CAPWATCH_BACKEND_TARGETS})
target_compile_definitions(capwatch_backends PRIVATE ${CAPWATCH_BACKEND_DEFINES})
capwatch_target_defaults(capwatch_backends)
