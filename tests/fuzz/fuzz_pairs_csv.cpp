// Pair files (read_pairs_csv): any bytes give pairs or one InputError; every pair it returns is a
// valid capsule pair (finite coordinates, radius >= 0), which is what every backend may assume.
#include "fuzz_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/io/pairs_csv.hpp"

#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  std::istringstream in{std::string(fuzz::as_text(data, size))};
  try {
    for (const CapsulePair& p : read_pairs_csv(in, "fuzz.csv")) {
      fuzz::check(is_valid(p.a) && is_valid(p.b), "read_pairs_csv returned an invalid capsule");
    }
  } catch (const InputError&) {
  }
  return 0;
}
