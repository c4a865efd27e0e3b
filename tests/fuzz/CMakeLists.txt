# libFuzzer harnesses (docs/fuzzing.md), one executable per parser or contract, built only with
# -DCAPWATCH_FUZZ=ON (clang; the whole build is then instrumented, cmake/CapwatchWarnings.cmake).
# scripts/fuzz.sh builds and runs them; the seed corpora are corpus/<harness>/.
add_library(capwatch_fuzz_support STATIC fuzz_support.cpp)
target_include_directories(capwatch_fuzz_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(capwatch_fuzz_support PRIVATE CAPWATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
capwatch_target_defaults(capwatch_fuzz_support)

# capwatch_add_fuzzer(<name> LINK <targets...>): fuzz_<name>.cpp linked with libFuzzer's main.
function(capwatch_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LINK" ${ARGN})
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_LINK} capwatch_fuzz_support)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  capwatch_target_defaults(fuzz_${name})
  list(APPEND CAPWATCH_FUZZERS fuzz_${name})
  set(CAPWATCH_FUZZERS ${CAPWATCH_FUZZERS} PARENT_SCOPE)
endfunction()

capwatch_add_fuzzer(pairs_csv LINK capwatch::core)
capwatch_add_fuzzer(trajectory_csv LINK capwatch::watchdog)
capwatch_add_fuzzer(ini LINK capwatch::core)
capwatch_add_fuzzer(dh LINK capwatch::kinematics)
capwatch_add_fuzzer(capsules LINK capwatch::kinematics)
capwatch_add_fuzzer(cell LINK capwatch::kinematics)
capwatch_add_fuzzer(urdf LINK capwatch::kinematics)
capwatch_add_fuzzer(candidates_csv LINK capwatch::kinematics)
capwatch_add_fuzzer(experiment_config LINK capwatch::experiments)
capwatch_add_fuzzer(service LINK capwatch::service capwatch::backends)
capwatch_add_fuzzer(cli LINK capwatch::cli)
capwatch_add_fuzzer(geometry LINK capwatch::backend_exact capwatch::backend_reference)
capwatch_add_fuzzer(view_json LINK capwatch::viewer)

# Every harness at once: cmake --build build-fuzz --target capwatch_fuzzers
add_custom_target(capwatch_fuzzers DEPENDS ${CAPWATCH_FUZZERS})
