find_package(ccd CONFIG QUIET)
if(NOT ccd_FOUND)
  message(FATAL_ERROR "CAPWATCH_WITH_LIBCCD is ON but libccd was not found: install the Debian "
    "package libccd-dev, or configure with -DCAPWATCH_WITH_LIBCCD=OFF")
endif()
capwatch_add_backend(libccd SOURCES src/libccd.cpp LIBS ccd)
