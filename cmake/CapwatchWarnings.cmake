# Sanitizers and coverage apply to a whole build folder: a sanitized library linked into an
# unsanitized test would hide reports, so the flags are global to the build, not per target.
if(CAPWATCH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
# The fuzz build: every library gets libFuzzer's coverage counters and both sanitizers; only the
# harness executables link the fuzzer's main (tests/fuzz/CMakeLists.txt).
if(CAPWATCH_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "CAPWATCH_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++), not "
                        "${CMAKE_CXX_COMPILER_ID}")
  endif()
  if(CAPWATCH_SANITIZE OR CAPWATCH_COVERAGE)
    message(FATAL_ERROR "CAPWATCH_FUZZ brings its own sanitizers; use a separate build folder")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
    -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(CAPWATCH_COVERAGE)
  add_compile_options(--coverage -O0)
  add_link_options(--coverage)
endif()

# capwatch_target_defaults(<target>): warnings for capwatch's own code only; third-party headers come
# in as SYSTEM includes and stay quiet.
function(capwatch_target_defaults target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
    -Wno-sign-conversion -Wnon-virtual-dtor -Woverloaded-virtual
    # GCC 12 reports a false -Wrestrict inside libstdc++ for `"literal" + std::string` at -O2/-O3
    # (GCC bug 105329); it says nothing about our code.
    $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-restrict>)
endfunction()
