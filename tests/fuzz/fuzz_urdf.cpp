// URDF models (load_urdf_chain, i.e. urdfdom and capwatch's chain extraction): any bytes give a
// chain or one InputError, and a chain runs forward kinematics on its mid-range joint vector
// (fuzz_chain.hpp).
#include "fuzz_chain.hpp"
#include "fuzz_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/model_loading.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  const std::string path = fuzz::write_scratch("fuzz.urdf", fuzz::as_text(data, size));
  try {
    fuzz::check_chain_runs(kinematics::load_urdf_chain(path));
  } catch (const InputError&) {
  }
  return 0;
}
