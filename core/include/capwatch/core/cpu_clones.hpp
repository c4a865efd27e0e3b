#pragma once
// CAPWATCH_CPU_CLONES: compile a function three times, for x86-64-v4 (AVX-512), x86-64-v3 (AVX2)
// and the baseline, and let the loader pick the one the CPU runs (GCC's target_clones). The core
// libraries are built for the baseline, so without it a loop vectorises at most two doubles wide.
//
// Only for code whose every clone computes the same bits: IEEE operations only (+, -, *, /, sqrt,
// and selects), the file compiled with -ffp-contract=off (no fused a*b + c in the clones that have
// FMA) and without fast-math (nothing reordered). CAPWATCH_SIMD forces the Highway kernels only,
// not this choice.
//
// GCC on x86-64 only: clang 14 emits no callable symbol for a cloned member function (callers in
// other files do not link), so a clang build (the fuzzing one) compiles the baseline alone.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define CAPWATCH_CPU_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define CAPWATCH_CPU_CLONES
#endif
