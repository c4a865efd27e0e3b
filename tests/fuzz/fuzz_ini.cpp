// The one INI reader (IniFile::parse) and its typed access (IniSectionView): any bytes give a file
// or one InputError, and every typed read of every key either gives a value or one InputError;
// numbers it returns are finite.
#include "fuzz_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/io/ini.hpp"

#include <cmath>
#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  std::istringstream in{std::string(fuzz::as_text(data, size))};
  IniFile file;
  try {
    file = IniFile::parse(in, "fuzz.ini");
  } catch (const InputError&) {
    return 0;
  }
  try {
    file.require_sections_in({"robot", "links", "joint"});
  } catch (const InputError&) {
  }
  for (const IniSection& section : file.sections()) {
    const IniSectionView view(file, section);
    for (const IniEntry& e : section.entries) {
      fuzz::check(view.has(e.key), "a parsed key is not found");
      (void)view.where(e.key);
      try {
        (void)view.text(e.key);
      } catch (const InputError&) {
      }
      try {
        fuzz::check(std::isfinite(view.number(e.key)), "number() returned a non-finite value");
      } catch (const InputError&) {
      }
      try {
        fuzz::check(view.vec3(e.key).allFinite(), "vec3() returned a non-finite value");
      } catch (const InputError&) {
      }
    }
    try {
      view.require_keys_in({"name", "model", "capsules"});
    } catch (const InputError&) {
    }
  }
  return 0;
}
