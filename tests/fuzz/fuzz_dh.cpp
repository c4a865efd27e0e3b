// DH model files (load_dh_chain): any bytes give a chain or one InputError, and a chain it returns
// runs forward kinematics on its mid-range joint vector (fuzz_chain.hpp).
#include "fuzz_chain.hpp"
#include "fuzz_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/model_loading.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  const std::string path = fuzz::write_scratch("fuzz_dh.ini", fuzz::as_text(data, size));
  try {
    fuzz::check_chain_runs(kinematics::load_dh_chain(path));
  } catch (const InputError&) {
  }
  return 0;
}
