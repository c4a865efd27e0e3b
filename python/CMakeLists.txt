# The Python module `capwatch` (docs/python.md): a pybind11 extension `capwatch._capwatch` over the
# library and the CLI's own option handling, and the pure-Python package python/capwatch/ around it.
# The build folder's python/ holds an importable copy of the package (PYTHONPATH=build/python);
# `pip install .` (setup.py at the checkout root) installs the same files. NO_EXTRAS: no LTO
# (a serial link of minutes on two cores for no measurable gain: the work is in the libraries).
file(GLOB CAPWATCH_PYTHON_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/capwatch/*.py
  ${CMAKE_CURRENT_SOURCE_DIR}/capwatch/*.pyi ${CMAKE_CURRENT_SOURCE_DIR}/capwatch/py.typed)

pybind11_add_module(capwatch_python MODULE NO_EXTRAS
  src/module.cpp
  src/arrays.cpp
  src/bind_distance.cpp
  src/bind_cell.cpp
  src/bind_watchdog.cpp
  src/bind_experiment.cpp
)
set_target_properties(capwatch_python PROPERTIES OUTPUT_NAME _capwatch
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/capwatch)
target_link_libraries(capwatch_python PRIVATE capwatch::cli)
target_compile_definitions(capwatch_python PRIVATE CAPWATCH_VERSION="${PROJECT_VERSION}")
capwatch_target_defaults(capwatch_python)
add_custom_command(TARGET capwatch_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CAPWATCH_PYTHON_FILES}
    ${CMAKE_CURRENT_BINARY_DIR}/capwatch
  COMMENT "Copying the capwatch Python package next to the module")

# The pytest suite (python/tests) against this build; scripts/test.sh runs it directly, so the
# entry carries the label `python` (ctest -LE python leaves it out).
if(CAPWATCH_BUILD_TESTS)
  add_test(NAME Python.pytest
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(Python.pytest PROPERTIES LABELS python TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};CAPWATCH_CLI=$<TARGET_FILE:capwatch>")
endif()

# The C++ half of python/benchmarks/bench_python.py (the same batch without Python).
add_executable(capwatch_python_batch_bench benchmarks/batch_cpp.cpp)
target_link_libraries(capwatch_python_batch_bench PRIVATE capwatch::backends)
capwatch_target_defaults(capwatch_python_batch_bench)
