if(CAPWATCH_WITH_SIMD)
  # The batch kernel through Google Highway: exact_batch.cpp compiles exact_batch-inl.h once per
  # x86 target and dispatches at run time.
  capwatch_add_backend(exact EXPORT SOURCES src/exact.cpp src/exact_batch.cpp)
  # foreach_target.h re-includes exact_batch.cpp by name (HWY_TARGET_INCLUDE): its folder must be on
  # the include path.
  target_include_directories(capwatch_backend_exact PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  # Highway in the build tree; an installed capwatch links libhwy by its path, so that
  # find_package(capwatch) needs no find_package(hwy).
  get_target_property(_capwatch_hwy_library hwy::hwy LOCATION)
  target_link_libraries(capwatch_backend_exact PRIVATE $<BUILD_INTERFACE:hwy::hwy>
    INTERFACE $<INSTALL_INTERFACE:${_capwatch_hwy_library}>)
else()
  capwatch_add_backend(exact EXPORT SOURCES src/exact.cpp src/exact_batch_portable.cpp)
endif()
# The arithmetic is the written one on every target: no compiler-fused a*b+c (FMA) beyond the
# explicit MulAdd of the kernel, so that the targets and the scalar path round as documented.
target_compile_options(capwatch_backend_exact PRIVATE -ffp-contract=off)
