// view.json documents (viewer::check_view_json, what `capwatch view` reads): any bytes are accepted
// or give one InputError, never a crash, a hang or another exception (the JSON reader checks the
// grammar as it builds the tree, with a depth limit); accepted documents are accepted again (the
// check has no state).
#include "fuzz_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/viewer/view.hpp"

#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  const std::string text(fuzz::as_text(data, size));
  try {
    viewer::check_view_json(text, "fuzz/view.json");
  } catch (const InputError&) {
    return 0;
  }
  try {
    viewer::check_view_json(text, "fuzz/view.json");
  } catch (const InputError&) {
    fuzz::fail("a view.json accepted once was refused the second time");
  }
  return 0;
}
