# FCL through its CMake package: its pkg-config --cflags would force -std=c++11 onto our C++20 code.
find_package(fcl CONFIG QUIET)
if(NOT fcl_FOUND)
  message(FATAL_ERROR "CAPWATCH_WITH_FCL is ON but FCL was not found: install the Debian package "
    "libfcl-dev, or configure with -DCAPWATCH_WITH_FCL=OFF")
endif()
capwatch_add_backend(fcl SOURCES src/fcl.cpp LIBS fcl)
