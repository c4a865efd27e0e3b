cmake_minimum_required(VERSION 3.22)
project(capwatch VERSION 0.1.0 LANGUAGES CXX)

# Release unless told otherwise: every figure capwatch reports is a measurement.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(CAPWATCH_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CAPWATCH_BUILD_BENCHMARKS "Build the Google Benchmark suites" ON)
option(CAPWATCH_BUILD_CLI "Build the capwatch command-line tool" ON)
option(CAPWATCH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CAPWATCH_COVERAGE "Instrument for gcov line and branch coverage" OFF)
# libFuzzer harnesses of every parser (tests/fuzz, docs/fuzzing.md): clang only; the whole build is
# instrumented for coverage, AddressSanitizer and UndefinedBehaviorSanitizer.
option(CAPWATCH_FUZZ "Build the libFuzzer harnesses (clang)" OFF)
# One option per optional backend; each folder under backends/ alone links its library.
option(CAPWATCH_WITH_FCL "Build the fcl and fcl-gjk backends (Debian: libfcl-dev)" ON)
option(CAPWATCH_WITH_BULLET "Build the bullet and bullet-gjk backends (Debian: libbullet-dev)" ON)
option(CAPWATCH_WITH_LIBCCD "Build the libccd backend (Debian: libccd-dev)" ON)
# The Python module `capwatch` (python/, docs/python.md): ON when pybind11 is found (Debian:
# pybind11-dev, python3-dev, python3-numpy); built for Debian's /usr/bin/python3 unless
# Python3_EXECUTABLE says otherwise.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
if(Python3_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
include(CMakeDependentOption)
cmake_dependent_option(CAPWATCH_BUILD_PYTHON "Build the Python module capwatch (pybind11)" ON
  "pybind11_FOUND;CAPWATCH_BUILD_CLI;NOT CAPWATCH_SANITIZE;NOT CAPWATCH_FUZZ;NOT CAPWATCH_COVERAGE"
  OFF)
option(CAPWATCH_WITH_SIMD
  "Build the exact backend's SIMD batch kernel with Google Highway (Debian: libhwy-dev)" ON)

include(GNUInstallDirs)
include(cmake/CapwatchWarnings.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
if(CAPWATCH_WITH_SIMD)
  find_package(hwy REQUIRED)
  include(cmake/CapwatchHighway.cmake)
endif()

add_subdirectory(core)
add_subdirectory(backends)
add_subdirectory(kinematics)
add_subdirectory(watchdog)
add_subdirectory(experiments)
add_subdirectory(viewer)
if(CAPWATCH_BUILD_CLI)
  add_subdirectory(cli)
endif()

if(CAPWATCH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CAPWATCH_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(CAPWATCH_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# Package config so that another project can find_package(capwatch) and link capwatch::core.
include(CMakePackageConfigHelpers)
install(EXPORT capwatchTargets NAMESPACE capwatch:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/capwatch)
configure_package_config_file(cmake/capwatchConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/capwatchConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/capwatch)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/capwatchConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/capwatchConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/capwatchConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/capwatch)
