// Dynamic dispatch of the exact batch kernel (exact_batch-inl.h) and the choice of its target.
//
// hwy/foreach_target.h compiles this file once per target in HWY_TARGETS, each time into its own
// namespace (N_AVX3, N_AVX2, N_SSE4, N_SCALAR); HWY_EXPORT builds a table of the per-target entry
// points and HWY_DYNAMIC_DISPATCH calls the best one that hwy::SupportedTargets() allows. Forcing a
// lower target masks the better ones with hwy::DisableTargets, which also makes the next dispatch
// choose again.

// SSSE3 adds nothing over the scalar fallback for double-precision arithmetic that SSE4 does not:
// not compiling it saves a copy of the kernel. (An SSSE3-only CPU runs the scalar fallback.)
#ifndef HWY_DISABLED_TARGETS
#define HWY_DISABLED_TARGETS HWY_SSSE3
#endif

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "exact_batch.cpp"  // this file, found through the private include path
#include <hwy/foreach_target.h>               // must come before highway.h

#include <hwy/highway.h>

#include "exact_batch-inl.h"

#if HWY_ONCE

#include "capwatch/backends/exact_simd.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"

#include <cctype>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

namespace capwatch {
namespace exact_batch {

HWY_EXPORT(Run);
HWY_EXPORT(RunFused);
HWY_EXPORT(ActiveTargetName);

namespace {

constexpr const char* kVariable = "CAPWATCH_SIMD";

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// The dispatch state: the targets available before any forcing, and the CAPWATCH_SIMD choice
// applied once. A bad CAPWATCH_SIMD throws from the constructor, so the static below stays
// uninitialised and every later use throws the same error again.
class Targets {
 public:
  Targets() {
    // Compiled into this file (HWY_TARGETS) and supported by the CPU, best (lowest bit) first.
    available_ = hwy::SupportedAndGeneratedTargets();
    const char* env = std::getenv(kVariable);
    if (env != nullptr && *env != '\0') force(env, kVariable);
  }

  const std::vector<std::int64_t>& available() const { return available_; }

  void force(std::string_view name, const char* field) const {
    if (name.empty()) {
      hwy::DisableTargets(0);
      return;
    }
    const std::int64_t target = resolve(name, field);
    // A lower bit is a better target: disabling every bit below `target` leaves it the best.
    hwy::DisableTargets(target - 1);
  }

 private:
  std::int64_t resolve(std::string_view name, const char* field) const {
    const std::string wanted = lower(name);
    if (wanted == "scalar") return available_.back();  // SCALAR or EMU128: the fallback
    for (const std::int64_t t : available_) {
      if (lower(hwy::TargetName(t)) == wanted) return t;
    }
    std::string choices;
    for (const std::int64_t t : available_) {
      choices += (choices.empty() ? "" : ", ") + std::string(hwy::TargetName(t));
    }
    throw InputError(field, quoted_excerpt(name) +
                                " is not a SIMD target of this build on this CPU (one of " +
                                choices + "; 'scalar' names the last)");
  }

  std::vector<std::int64_t> available_;
};

const Targets& targets() {
  static const Targets t;
  return t;
}

}  // namespace

void run(const Arrays& arrays, const PairIndex* pairs, std::size_t count, const Outputs& out) {
  targets();  // applies CAPWATCH_SIMD before the first dispatch
  HWY_DYNAMIC_DISPATCH(Run)(arrays, pairs, count, out);
}

bool run_fused(const Arrays& arrays, const PairIndex* pairs, std::size_t count, double* distance_m,
               const FusedCheck& check) {
  targets();
  HWY_DYNAMIC_DISPATCH(RunFused)(arrays, pairs, count, distance_m, check);
  return true;
}

const char* active_target_name() {
  targets();
  return HWY_DYNAMIC_DISPATCH(ActiveTargetName)();
}

}  // namespace exact_batch

std::string exact_simd_target() { return exact_batch::active_target_name(); }

std::vector<std::string> exact_simd_targets() {
  std::vector<std::string> names;
  for (const std::int64_t t : exact_batch::targets().available()) {
    names.emplace_back(hwy::TargetName(t));
  }
  return names;
}

void exact_simd_force(std::string_view target) {
  exact_batch::targets().force(target, "exact_simd_force");
}

}  // namespace capwatch

#endif  // HWY_ONCE
