// Candidate-pair files of the two-robot cell (read_candidate_pairs): any bytes give pairs or one
// InputError; every pair names two different components of the cell, a < b, none twice.
#include "fuzz_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/kinematics/cell.hpp"

#include <set>
#include <sstream>
#include <string>
#include <utility>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  static const kinematics::Cell cell =
      kinematics::Cell::load(fuzz::scratch_dir() + "/cells/two_irb120.ini");
  std::istringstream in{std::string(fuzz::as_text(data, size))};
  try {
    std::set<std::pair<std::uint32_t, std::uint32_t>> seen;
    for (const PairIndex& p :
         kinematics::read_candidate_pairs(in, "fuzz.csv", cell.component_names())) {
      fuzz::check(p.a < p.b && p.b < cell.num_components(), "a bad pair was accepted");
      fuzz::check(seen.insert({p.a, p.b}).second, "a duplicate pair was accepted");
    }
  } catch (const InputError&) {
  }
  return 0;
}
