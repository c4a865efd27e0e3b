#pragma once
// Which instruction set the exact backend's batch kernel runs on.
//
// The kernel is compiled for several x86 targets (AVX-512, AVX2, SSE4 and a portable scalar
// fallback) with Google Highway and picks the best one this CPU supports at run time, so one
// binary runs on any x86-64. For tests and comparisons the choice can be forced down:
//  - the environment variable CAPWATCH_SIMD=<target> (read once, at the first use of the kernel or
//    of the functions below, and by every ExactBackend constructor), or
//  - exact_simd_force(<target>).
// Target names are Highway's, case-insensitive: "AVX3" (AVX-512), "AVX2", "SSE4", and "SCALAR" or
// "EMU128" for the portable fallback, which "scalar" also names. A name that is not a target of
// this build on this CPU is an InputError, never ignored. The choice is process-wide (it is
// Highway's dispatch state); change it only while no batch query is running.

#include <string>
#include <string_view>
#include <vector>

namespace capwatch {

/// The target the batch kernel dispatches to now, as Highway prints it ("AVX3", "AVX2", "SSE4",
/// "SCALAR", "EMU128"), or "none" in a build without SIMD (CAPWATCH_WITH_SIMD=OFF), whose batch
/// kernel is a plain loop.
std::string exact_simd_target();

/// The targets compiled into the kernel that this CPU supports, best first; the last one is the
/// portable fallback. Empty in a build without SIMD.
std::vector<std::string> exact_simd_targets();

/// Forces the kernel onto `target` (one of exact_simd_targets(), case-insensitive, or "scalar"),
/// or back to the best target for "". Throws InputError for any other name.
void exact_simd_force(std::string_view target);

}  // namespace capwatch
