find_package(GTest REQUIRED)
include(GoogleTest)

# capwatch_add_test(<name> <sources...>): one GoogleTest binary, its tests registered with CTest.
function(capwatch_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE capwatch::experiments GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    CAPWATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CAPWATCH_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  capwatch_target_defaults(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

capwatch_add_test(test_core core/test_core.cpp)
capwatch_add_test(test_watchdog core/test_watchdog.cpp)
capwatch_add_test(test_paper backends/paper/test_paper.cpp)
capwatch_add_test(test_exact backends/exact/test_exact.cpp)
capwatch_add_test(test_exact_batch backends/exact/test_exact_batch.cpp)
capwatch_add_test(test_reference backends/test_reference.cpp)
capwatch_add_test(test_invariants backends/test_invariants.cpp)
capwatch_add_test(test_kinematics_fk kinematics/test_fk.cpp)
capwatch_add_test(test_kinematics_candidates kinematics/test_candidates.cpp)
capwatch_add_test(test_kinematics_radius_fit kinematics/test_radius_fit.cpp)
capwatch_add_test(test_kinematics_cli kinematics/test_kinematics_cli.cpp)
capwatch_add_test(test_cli experiments/test_cli.cpp)
capwatch_add_test(test_trajectory experiments/test_trajectory.cpp)
capwatch_add_test(test_experiment experiments/test_experiment.cpp)
# The plot command on a tiny results folder; skipped (exit 77) where matplotlib is not installed.
# Debian's interpreter first: python3-matplotlib installs for it, and a python3 earlier on PATH
# (pyenv, a virtualenv) may not see it.
find_program(CAPWATCH_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT CAPWATCH_PYTHON3)
  find_program(CAPWATCH_PYTHON3 python3)
endif()
if(CAPWATCH_PYTHON3 AND TARGET capwatch)
  add_test(NAME Plots.MakeFiguresWritesNonEmptyPngs
    COMMAND ${CAPWATCH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/plots/test_make_figures.py
      $<TARGET_FILE:capwatch> ${PROJECT_SOURCE_DIR})
  set_tests_properties(Plots.MakeFiguresWritesNonEmptyPngs PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()
capwatch_add_test(test_replay experiments/test_replay.cpp)
target_compile_definitions(test_cli PRIVATE CAPWATCH_CLI="$<TARGET_FILE:capwatch>")
add_dependencies(test_cli capwatch)
# The watchdog service: the protocol state machine, the server over loopback, the cell end to end.
capwatch_add_test(test_service_protocol experiments/service/test_service_protocol.cpp)
capwatch_add_test(test_service_server experiments/service/test_service_server.cpp)
capwatch_add_test(test_service_cell experiments/service/test_service_cell.cpp)
target_compile_definitions(test_service_cell PRIVATE CAPWATCH_CLI="$<TARGET_FILE:capwatch>")
add_dependencies(test_service_cell capwatch)

# The one conformance suite, instantiated on every compiled backend.
capwatch_add_test(test_conformance backends/test_conformance.cpp)
# Capsule conversions of the library backends: each test needs only its own backend.
if(CAPWATCH_WITH_FCL)
  capwatch_add_test(test_fcl_conversion backends/fcl/test_fcl_conversion.cpp)
endif()
if(CAPWATCH_WITH_BULLET)
  capwatch_add_test(test_bullet_conversion backends/bullet/test_bullet_conversion.cpp)
  target_link_libraries(test_bullet_conversion PRIVATE capwatch_bullet_float64)
endif()
if(CAPWATCH_WITH_LIBCCD)
  capwatch_add_test(test_libccd_conversion backends/libccd/test_libccd_conversion.cpp)
endif()

# find_package(capwatch) from a separate project against an installed copy of this build. Not in
# sanitized or coverage builds, whose libraries need instrumented consumers.
if(NOT CAPWATCH_SANITIZE AND NOT CAPWATCH_COVERAGE)
  add_test(NAME Package.FindPackageAndLinkCore
    COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/package
            -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/package "-DGENERATOR=${CMAKE_GENERATOR}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run_consumer.cmake)
  set_tests_properties(Package.FindPackageAndLinkCore PROPERTIES TIMEOUT 300)
endif()
