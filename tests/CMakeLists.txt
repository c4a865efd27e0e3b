find_package(GTest REQUIRED)
include(GoogleTest)

# Shared scaffolding: scratch folders and data paths; the allocation counter is its own library
# because it replaces operator new for the whole binary that links it.
add_library(capwatch_test_support STATIC support/src/temp_dir.cpp)
target_include_directories(capwatch_test_support PUBLIC support/include)
target_link_libraries(capwatch_test_support PUBLIC GTest::gtest)
target_compile_definitions(capwatch_test_support PRIVATE
  CAPWATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CAPWATCH_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
capwatch_target_defaults(capwatch_test_support)
add_library(capwatch_test_allocation_counter OBJECT support/src/allocation_counter.cpp)
target_include_directories(capwatch_test_allocation_counter PUBLIC support/include)
capwatch_target_defaults(capwatch_test_allocation_counter)

# capwatch_add_test(<name> LINK <targets...> SOURCES <sources...>): one GoogleTest binary linking
# only the modules it tests, its tests registered with CTest.
function(capwatch_add_test name)
  cmake_parse_arguments(ARG "" "" "LINK;SOURCES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LINK} capwatch_test_support GTest::gtest
    GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    CAPWATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CAPWATCH_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  capwatch_target_defaults(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

capwatch_add_test(test_core LINK capwatch::core SOURCES core/test_core.cpp)
capwatch_add_test(test_io LINK capwatch::core SOURCES core/test_io.cpp)
capwatch_add_test(test_watchdog LINK capwatch::backends capwatch_test_allocation_counter
  SOURCES core/test_watchdog.cpp)
capwatch_add_test(test_paper LINK capwatch::backend_paper capwatch::backend_exact
  capwatch::backend_reference SOURCES backends/paper/test_paper.cpp)
capwatch_add_test(test_exact LINK capwatch::backends SOURCES backends/exact/test_exact.cpp)
capwatch_add_test(test_exact_batch LINK capwatch::backends
  SOURCES backends/exact/test_exact_batch.cpp)
# It mirrors the fast test (core/src/result_check_fast.hpp) rounding as written: no contraction.
set_source_files_properties(backends/exact/test_exact_batch.cpp PROPERTIES COMPILE_OPTIONS
  -ffp-contract=off)
# The fused-check test calls the kernel (backends/exact/src) and compares with the fast test of
# core's private result_check_fast.hpp.
target_include_directories(test_exact_batch PRIVATE ${PROJECT_SOURCE_DIR}/core/src
                                                    ${PROJECT_SOURCE_DIR}/backends/exact/src)
# Instrumented builds run the 10^6-pair comparison on 10^5 pairs (ten times faster, same code).
if(CAPWATCH_SANITIZE OR CAPWATCH_COVERAGE)
  target_compile_definitions(test_exact_batch PRIVATE CAPWATCH_INSTRUMENTED_BUILD=1)
endif()
capwatch_add_test(test_reference LINK capwatch::backends SOURCES backends/test_reference.cpp)
capwatch_add_test(test_invariants LINK capwatch::backends SOURCES backends/test_invariants.cpp)
capwatch_add_test(test_kinematics_fk LINK capwatch::kinematics SOURCES kinematics/test_fk.cpp)
capwatch_add_test(test_kinematics_sin_cos LINK capwatch::kinematics SOURCES kinematics/test_sin_cos.cpp)
capwatch_add_test(test_kinematics_config_batch LINK capwatch::kinematics capwatch::backends
  SOURCES kinematics/test_config_batch.cpp)
capwatch_add_test(test_kinematics_cell_generator LINK capwatch::cli
  SOURCES kinematics/test_cell_generator.cpp)
capwatch_add_test(test_kinematics_candidates LINK capwatch::kinematics capwatch::backends
  SOURCES kinematics/test_candidates.cpp)
capwatch_add_test(test_kinematics_radius_fit LINK capwatch::kinematics
  SOURCES kinematics/test_radius_fit.cpp)
capwatch_add_test(test_kinematics_cli LINK capwatch::cli SOURCES kinematics/test_kinematics_cli.cpp)
capwatch_add_test(test_kinematics_hostile LINK capwatch::cli
  SOURCES kinematics/test_hostile_models.cpp)
capwatch_add_test(test_cli LINK capwatch::cli SOURCES cli/test_cli.cpp)
capwatch_add_test(test_trajectory LINK capwatch::experiments SOURCES experiments/test_trajectory.cpp)
capwatch_add_test(test_replay_cli LINK capwatch::cli SOURCES cli/test_replay_cli.cpp)
capwatch_add_test(test_experiment LINK capwatch::cli SOURCES experiments/test_experiment.cpp)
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
  add_test(NAME Plots.SensitivityTablesAndFigures
    COMMAND ${CAPWATCH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/plots/test_sensitivity.py
      $<TARGET_FILE:capwatch> ${PROJECT_SOURCE_DIR})
  set_tests_properties(Plots.SensitivityTablesAndFigures PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
  add_test(NAME Experiment.AnInterruptedRunLeavesNothingBehind
    COMMAND ${CAPWATCH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_interrupt.py
      $<TARGET_FILE:capwatch> ${PROJECT_SOURCE_DIR})
  set_tests_properties(Experiment.AnInterruptedRunLeavesNothingBehind PROPERTIES TIMEOUT 300)
endif()
# Every number quoted in README.md and docs/ equals the results-file cell its `from:` marker names,
# and every docs/results file has a producer, a command and a revision (scripts/check_doc_numbers.py;
# reads files only, no suite runs); the second test proves that the checker catches a mismatch.
if(CAPWATCH_PYTHON3)
  add_test(NAME Docs.QuotedNumbersMatchTheirSources
    COMMAND ${CAPWATCH_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/check_doc_numbers.py
      --root ${PROJECT_SOURCE_DIR})
  add_test(NAME Docs.NumberCheckerCatchesAMismatch
    COMMAND ${CAPWATCH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/docs/test_doc_numbers.py ${PROJECT_SOURCE_DIR})
  # Every generated results page has the head of the one page writer (scripts/lib/results_page.py),
  # which keeps a page's notes and writes atomically.
  add_test(NAME Docs.EveryResultsPageHasTheOneWritersHead
    COMMAND ${CAPWATCH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/docs/test_results_pages.py
      ${PROJECT_SOURCE_DIR})
endif()
# scripts/bench_ab.sh (comparing builds of a benchmark): its refusals and its output's form.
if(TARGET capwatch_bench_kinematics)
  add_test(NAME Scripts.BenchAbRefusesBadArgumentsAndPrintsEachCopy
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_bench_ab.sh
      ${PROJECT_SOURCE_DIR}/scripts/bench_ab.sh $<TARGET_FILE:capwatch_bench_kinematics>)
endif()
capwatch_add_test(test_replay LINK capwatch::watchdog capwatch::backends
  capwatch_test_allocation_counter capwatch_test_support SOURCES watchdog/test_replay.cpp)
capwatch_add_test(test_outcome LINK capwatch::watchdog SOURCES watchdog/test_outcome.cpp)
target_compile_definitions(test_cli PRIVATE CAPWATCH_CLI="$<TARGET_FILE:capwatch>")
add_dependencies(test_cli capwatch)
# The watchdog service: the protocol state machine, the server over loopback, the cell end to end.
capwatch_add_test(test_service_protocol LINK capwatch::service
  SOURCES watchdog/service/test_service_protocol.cpp)
capwatch_add_test(test_service_server LINK capwatch::service_server
  SOURCES watchdog/service/test_service_server.cpp)
capwatch_add_test(test_service_cell LINK capwatch::cli SOURCES watchdog/service/test_service_cell.cpp)
target_compile_definitions(test_service_cell PRIVATE CAPWATCH_CLI="$<TARGET_FILE:capwatch>")
add_dependencies(test_service_cell capwatch)

# The guarded mode on a fake misbehaving backend, the library backends and the CLI.
capwatch_add_test(test_guarded LINK capwatch::cli SOURCES backends/guarded/test_guarded.cpp)

# The one conformance suite, instantiated on every compiled backend.
capwatch_add_test(test_conformance LINK capwatch::backends SOURCES backends/test_conformance.cpp)
# Capsule conversions of the library backends: each test needs only its own backend.
if(CAPWATCH_WITH_FCL)
  capwatch_add_test(test_fcl_conversion LINK capwatch::backend_fcl
    SOURCES backends/fcl/test_fcl_conversion.cpp)
endif()
if(CAPWATCH_WITH_BULLET)
  capwatch_add_test(test_bullet_conversion LINK capwatch::backend_bullet
    SOURCES backends/bullet/test_bullet_conversion.cpp)
  target_link_libraries(test_bullet_conversion PRIVATE capwatch_bullet_float64)
endif()
if(CAPWATCH_WITH_LIBCCD)
  capwatch_add_test(test_libccd_conversion LINK capwatch::backend_libccd
    SOURCES backends/libccd/test_libccd_conversion.cpp)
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

# The viewer: its data against the replay, its pages from the CLI, and the page in headless
# Chromium (skipped, exit 77, where chromium or python3-pil is missing).
capwatch_add_test(test_viewer LINK capwatch::cli SOURCES viewer/test_viewer.cpp)
if(CAPWATCH_PYTHON3 AND TARGET capwatch)
  add_test(NAME Viewer.PageRendersAtTheFirstStopInHeadlessChromium
    COMMAND ${CAPWATCH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/test_view_browser.py
      $<TARGET_FILE:capwatch> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/viewer_browser)
  set_tests_properties(Viewer.PageRendersAtTheFirstStopInHeadlessChromium PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()
