// The experiment runner from Python: `capwatch experiment` (and its --shard i/N) and `capwatch
// merge`, through the same argument parser and runner.
#include "capwatch/core/io/files.hpp"
#include "capwatch/experiments/experiment.hpp"
#include "common.hpp"

#include <pybind11/stl.h>

#include <iostream>
#include <sstream>

namespace capwatch::python {

void bind_experiment(py::module_& m) {
  m.def(
      "_run_experiment",
      [](const std::vector<std::string>& args, bool progress) {
        const InputRecord inputs;  // as cli::run: no output may replace an input of this run
        std::ostringstream help;
        const ParsedExperimentArgs parsed = parse_experiment_args(args, registry().names(), help);
        if (parsed.help) return std::string();
        std::ostringstream quiet;
        {
          py::gil_scoped_release release;
          run_experiment(parsed.config, parsed.run, registry(),
                         {progress ? static_cast<std::ostream&>(std::cerr) : quiet, false});
        }
        return parsed.config.out_dir;
      },
      py::arg("args"), py::arg("progress") = false,
      "Runs `capwatch experiment ARGS...` in this process (GIL released) and returns the output "
      "folder; capwatch.run_experiment wraps this.");
  m.def(
      "_check_experiment_args",
      [](const std::vector<std::string>& args) {
        std::ostringstream help;
        parse_experiment_args(args, registry().names(), help);
      },
      py::arg("args"),
      "Parses `capwatch experiment ARGS...` without running it (InputError for bad input), so that "
      "a sweep fails before it dispatches any shard.");
  m.def(
      "merge",
      [](const std::vector<std::string>& dirs, const std::string& out) {
        py::gil_scoped_release release;
        const InputRecord inputs;  // merging onto one of the shards is refused, as by the CLI
        merge_results(dirs, out, registry());
      },
      py::arg("dirs"), py::arg("out"),
      "`capwatch merge DIRS... --out OUT`: combines the shard folders 0/N .. N-1/N of one "
      "experiment into OUT (verified against their manifests; InputError otherwise).");
}

}  // namespace capwatch::python
