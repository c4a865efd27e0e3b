# capwatch::viewer: a replay as one self-contained HTML page (three.js inlined). Links the watchdog;
# nothing below it links the viewer. The page template and viewer script (assets/) are compiled in;
# three.js and its license are read at run time from the paths found here (Debian: libjs-three).
set(CAPWATCH_THREE_JS /usr/share/javascript/three/build/three.min.js CACHE FILEPATH
  "three.js (minified) that view pages inline (Debian: libjs-three)")
set(CAPWATCH_THREE_LICENSE /usr/share/doc/libjs-three/copyright CACHE FILEPATH
  "the license text of CAPWATCH_THREE_JS, inlined as a comment")
if(NOT EXISTS "${CAPWATCH_THREE_JS}")
  message(STATUS "capwatch viewer: ${CAPWATCH_THREE_JS} not found; --html will exit 2 until "
    "libjs-three is installed (scripts/deps.sh)")
endif()

set(assets "kViewerHtml=${CMAKE_CURRENT_SOURCE_DIR}/assets/viewer.html|kViewerJs=${CMAKE_CURRENT_SOURCE_DIR}/assets/viewer.js")
set(asset_files ${CMAKE_CURRENT_SOURCE_DIR}/assets/viewer.html
  ${CMAKE_CURRENT_SOURCE_DIR}/assets/viewer.js)
set(asset_cpp ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cpp)
add_custom_command(OUTPUT ${asset_cpp}
  COMMAND ${CMAKE_COMMAND} -DOUT=${asset_cpp} -DNAMESPACE=capwatch::viewer "-DASSETS=${assets}"
    -P ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  DEPENDS ${asset_files} ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  COMMENT "Embedding the viewer's page template and script" VERBATIM)

add_library(capwatch_viewer src/view.cpp ${asset_cpp})
add_library(capwatch::viewer ALIAS capwatch_viewer)
target_include_directories(capwatch_viewer PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(capwatch_viewer PUBLIC capwatch::watchdog)
target_compile_definitions(capwatch_viewer PRIVATE
  CAPWATCH_THREE_JS="${CAPWATCH_THREE_JS}" CAPWATCH_THREE_LICENSE="${CAPWATCH_THREE_LICENSE}")
capwatch_target_defaults(capwatch_viewer)
