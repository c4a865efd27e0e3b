#pragma once
// What every harness shares: one scratch folder per fuzzing process (with copies of the shipped
// robot files, so that inputs may name them by relative path), writing an input there, and the
// check that stops the run on a broken invariant.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace capwatch::fuzz {

/// The process's scratch folder (created on first use under $TMPDIR or /tmp, removed at exit).
/// It holds robots/irb120.urdf, robots/irb120.capsules.ini, robots/irb120_dh.ini and
/// cells/two_irb120.ini and pairs/demo.csv, the shipped files the seed corpora refer to.
const std::string& scratch_dir();

/// Writes the bytes to `name` inside scratch_dir() and returns the full path.
std::string write_scratch(const std::string& name, std::string_view bytes);

/// The input as text.
inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// A broken invariant: prints what and aborts, so that libFuzzer records the input as a crash.
[[noreturn]] void fail(const std::string& what);
inline void check(bool ok, const char* what) {
  if (!ok) fail(what);
}

}  // namespace capwatch::fuzz
