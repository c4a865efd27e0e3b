// Experiment configs (parse_experiment_args, parse only: nothing runs): the input is the config
// file, optionally followed by a line "%%" and one extra argument per line (--section.key=value
// overrides, --threads, --shard ...). Any input gives a config or one InputError; never a crash or
// another exception. The config is written to the scratch folder, next to cells/two_irb120.ini.
#include "fuzz_support.hpp"

#include "capwatch/backends/all.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/experiments/experiment_config.hpp"

#include <sstream>
#include <string>
#include <string_view>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  static const std::vector<std::string> backends = make_registry().names();
  const std::string_view text = fuzz::as_text(data, size);
  const std::size_t split = text.find("\n%%\n");
  const std::string path =
      fuzz::write_scratch("experiment.ini", text.substr(0, split));
  std::vector<std::string> args{"--config", path};
  if (split != std::string_view::npos) {
    std::string_view rest = text.substr(split + 4);
    while (!rest.empty() && args.size() < 24) {
      const std::size_t end = rest.find('\n');
      args.emplace_back(rest.substr(0, end));
      rest = end == std::string_view::npos ? std::string_view{} : rest.substr(end + 1);
    }
  }
  std::ostringstream help;
  try {
    const ParsedExperimentArgs parsed = parse_experiment_args(args, backends, help);
    if (!parsed.help) {
      fuzz::check(parsed.run.shard_index < parsed.run.shard_count, "a shard index past the count");
      fuzz::check(parsed.run.threads >= 1, "zero threads accepted");
    }
  } catch (const InputError&) {
  }
  return 0;
}
