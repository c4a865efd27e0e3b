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
      [](const py::iterable& dir_objs, const py::handle& out_obj, const py::iterable& input_objs) {
        // Paths as str or os.PathLike, as every other function takes them.
        if (py::isinstance<py::str>(dir_objs)) {
          throw py::type_error("dirs: expected a list of shard folders, got one str");
        }
        std::vector<std::string> dirs, inputs;
        for (const py::handle d : dir_objs) dirs.push_back(path_argument(d, "dirs"));
        for (const py::handle i : input_objs) inputs.push_back(path_argument(i, "inputs"));
        const std::string out = path_argument(out_obj, "out");
        py::gil_scoped_release release;
        const InputRecord record;  // merging onto one of the shards is refused, as by the CLI
        for (const std::string& path : inputs) read_text_file(path, "inputs");  // recorded
        merge_results(dirs, out, registry());
      },
      py::arg("dirs"), py::arg("out"), py::kw_only(), py::arg("inputs") = py::tuple(),
      "`capwatch merge DIRS... --out OUT`: combines the shard folders 0/N .. N-1/N of one "
      "experiment into OUT (verified against their manifests; InputError otherwise). `inputs`: "
      "more files of the caller's run that OUT must not replace (a sweep's config).");
  m.def(
      "_check_output_folder",
      [](const std::string& out, const std::vector<std::string>& inputs, const std::string& field) {
        const InputRecord record;
        for (const std::string& path : inputs) read_text_file(path, field);  // recorded
        // The results folder's own checks, as a command does them before any work (an empty
        // name, a file, someone else's folder, a folder that holds an input); nothing is written.
        const OutputFolder folder(out, field);
      },
      py::arg("out"), py::arg("inputs"), py::arg("field"),
      "Checks OUT as a results folder of a run that reads `inputs` (InputError otherwise), "
      "before the run: capwatch.dask.run_experiment calls it before it dispatches any shard.");
}

}  // namespace capwatch::python
