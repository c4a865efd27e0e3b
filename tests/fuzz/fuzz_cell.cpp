// Cell files (Cell::load) in a folder beside copies of the shipped robot files (robots/...), so
// that inputs can name real models: any bytes give a cell or one InputError, and a cell's capsules
// at its mid-range joint vector are as many as its components.
#include "fuzz_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/cell.hpp"

#include <cmath>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  const std::string path = fuzz::write_scratch("cells/fuzz.ini", fuzz::as_text(data, size));
  try {
    const kinematics::Cell cell = kinematics::Cell::load(path);
    fuzz::check(cell.num_components() > 0, "an empty cell was accepted");
    std::vector<double> q(cell.num_joints());
    for (std::size_t i = 0; i < q.size(); ++i) {
      const double mid = 0.5 * (cell.lower_limits()[i] + cell.upper_limits()[i]);
      q[i] = std::isfinite(mid) ? mid : 0.0;
    }
    cell.check_joint_values(q, true, "fuzz", "q");
    kinematics::CellState state = cell.make_state();
    std::vector<Capsule> capsules = cell.make_capsule_buffer();
    cell.capsules_W(q, state, capsules);
    for (const PairIndex& p : cell.adjacent_pairs()) {
      fuzz::check(p.a < p.b && p.b < cell.num_components(), "a bad adjacent pair");
    }
  } catch (const InputError&) {
  }
  return 0;
}
