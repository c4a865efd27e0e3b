// The experiment runner from Python: `capwatch experiment` (and its --shard i/N) and `capwatch
// merge`, through the same argument parser and runner.
#include "capwatch/core/io/files.hpp"
#include "capwatch/experiments/experiment.hpp"
#include "common.hpp"

#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <iostream>
#include <sstream>

namespace capwatch::python {

void bind_experiment(py::module_& m) {
  m.def(
      "_run_experiment",
      [](const std::vector<std::string>& args, bool progress) {
        // The run goes on a thread of its own, so that this one can hand Ctrl-C (SIGINT) to Python
        // while it waits: Python runs its signal handlers only in the main thread, between
        // bytecodes, never while a C++ call holds it. On KeyboardInterrupt the run is cancelled at
        // its next unit of work and its output folder is not committed (an earlier results folder
        // stays as it was).
        std::atomic<bool> cancel{false};
        std::mutex mutex;
        std::condition_variable finished;
        bool done = false;
        std::exception_ptr error;
        std::string out;
        std::ostringstream quiet;
        std::ostream& err = progress ? static_cast<std::ostream&>(std::cerr) : quiet;
        bool interrupted = false;
        {
          py::gil_scoped_release release;
          std::thread run([&] {
            try {
              const InputRecord inputs;  // as cli::run: no output may replace an input of this run
              std::ostringstream help;
              const ParsedExperimentArgs parsed =
                  parse_experiment_args(args, registry().names(), help);
              if (!parsed.help) {
                run_experiment(parsed.config, parsed.run, registry(), {err, false, &cancel});
                out = parsed.config.out_dir;
              }
            } catch (...) {
              error = std::current_exception();
            }
            const std::lock_guard lock(mutex);
            done = true;
            finished.notify_all();
          });
          std::unique_lock lock(mutex);
          while (!finished.wait_for(lock, std::chrono::milliseconds(100), [&] { return done; })) {
            lock.unlock();
            {
              py::gil_scoped_acquire acquire;
              if (!interrupted && PyErr_CheckSignals() != 0) {  // KeyboardInterrupt is now set
                interrupted = true;
                cancel = true;
              }
            }
            lock.lock();
          }
          lock.unlock();
          run.join();
        }
        if (interrupted) throw py::error_already_set();
        if (error) std::rethrow_exception(error);
        return out;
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
      [](const std::string& out, const std::vector<std::string>& inputs, const std::string& field,
         const std::string& input_field) {
        const InputRecord record;
        for (const std::string& path : inputs) read_text_file(path, input_field);  // recorded
        // The results folder's own checks, as a command does them before any work (an empty
        // name, a file, someone else's folder, a folder that holds an input); nothing is written.
        const OutputFolder folder(out, field, experiment_file_names());
      },
      py::arg("out"), py::arg("inputs"), py::arg("field"), py::arg("input_field"),
      "Checks OUT as a results folder of a run that reads `inputs` (InputError otherwise), "
      "before the run: capwatch.dask.run_experiment calls it before it dispatches any shard.");
}

}  // namespace capwatch::python
