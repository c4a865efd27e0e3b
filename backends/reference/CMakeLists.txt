capwatch_add_backend(reference EXPORT SOURCES src/reference.cpp LIBS quadmath)
# clang has __float128 and links GCC's libquadmath, but quadmath.h lives in GCC's private include
# folder; searched last (-idirafter), so that no other header of GCC's shadows clang's own.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  execute_process(COMMAND gcc -print-file-name=include OUTPUT_VARIABLE capwatch_gcc_include
    OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(EXISTS "${capwatch_gcc_include}/quadmath.h")
    target_compile_options(capwatch_backend_reference PRIVATE -idirafter ${capwatch_gcc_include})
  endif()
endif()
