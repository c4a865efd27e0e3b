# Bullet in double precision only. Debian ships a float and a double build side by side; the two
# cannot be mixed in one process, so we read BulletConfig-float64.cmake (not BulletConfig.cmake,
# not pkg-config's "bullet") and link the *-float64 libraries by their full paths.
find_package(Bullet CONFIG QUIET CONFIGS BulletConfig-float64.cmake)
if(NOT Bullet_FOUND)
  message(FATAL_ERROR "CAPWATCH_WITH_BULLET is ON but Bullet's double-precision build "
    "(BulletConfig-float64.cmake) was not found: install the Debian package libbullet-dev, or "
    "configure with -DCAPWATCH_WITH_BULLET=OFF")
endif()
if(NOT BULLET_DEFINITIONS MATCHES "BT_USE_DOUBLE_PRECISION")
  message(FATAL_ERROR "${Bullet_CONFIG} does not define BT_USE_DOUBLE_PRECISION")
endif()
# The config file gives paths relative to BULLET_ROOT_DIR.
set(_bullet_libs "")
foreach(_lib LinearMath-float64 BulletCollision-float64)
  find_library(CAPWATCH_BULLET_${_lib} ${_lib}
    PATHS ${BULLET_ROOT_DIR}/${BULLET_LIBRARY_DIRS} NO_DEFAULT_PATH)
  if(NOT CAPWATCH_BULLET_${_lib})
    message(FATAL_ERROR "CAPWATCH_WITH_BULLET is ON but lib${_lib} was not found: install the "
      "Debian package libbullet-dev, or configure with -DCAPWATCH_WITH_BULLET=OFF")
  endif()
  # BulletCollision needs LinearMath: link order matters for static builds.
  list(PREPEND _bullet_libs ${CAPWATCH_BULLET_${_lib}})
endforeach()

# Bullet's headers, definition and libraries as one target; SYSTEM keeps its headers' warnings out of
# our -Wall -Wconversion output. Linked by the backend and by the backend's own conversion test.
add_library(capwatch_bullet_float64 INTERFACE)
target_include_directories(capwatch_bullet_float64 SYSTEM INTERFACE
  ${BULLET_ROOT_DIR}/${BULLET_INCLUDE_DIR})
target_compile_definitions(capwatch_bullet_float64 INTERFACE BT_USE_DOUBLE_PRECISION)
target_link_libraries(capwatch_bullet_float64 INTERFACE ${_bullet_libs})

capwatch_add_backend(bullet SOURCES src/bullet.cpp LIBS capwatch_bullet_float64)
