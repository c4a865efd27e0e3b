#pragma once
// What every part of the binding shares: the registry, the CLI's own option parsing for keyword
// arguments, and the bind_* functions module.cpp calls.

#include "strict_scalars.hpp"
#include "capwatch/core/registry.hpp"
#include "cli_support.hpp"

#include <pybind11/pybind11.h>

#include <optional>
#include <string>
#include <vector>

namespace capwatch::python {

namespace py = pybind11;

/// The registry of every compiled backend (make_registry, built once per process; immutable).
const Registry& registry();

/// The flags a Python call stands for ("--backend", "exact", ...): keyword arguments that are None
/// are left out, so that the CLI's defaults apply.
class Flags {
 public:
  Flags& add(const char* flag, const std::optional<std::string>& value);
  Flags& add(const char* flag, const std::optional<double>& value);
  Flags& add(const char* flag, const std::optional<long long>& value);
  Flags& add(const char* flag, const std::optional<Real>& value);
  Flags& add(const char* flag, const std::optional<Integer>& value);
  const std::vector<std::string>& args() const { return args_; }

 private:
  std::vector<std::string> args_;
};

/// Parses `flags` against `desc` with the CLI's parse_options, so a bad value is the same
/// InputError (naming the flag) as on the command line.
cli::po::variables_map parse_flags(cli::po::options_description& desc, const Flags& flags);

/// Issues `note` (cli::unused_flag_note, with the keyword names of the flags) as a UserWarning,
/// when not empty.
void warn_unused(const std::string& note);

/// A file path argument: a str or an os.PathLike whose __fspath__ gives a str (a bytes path
/// would not be the file it names after a conversion), else TypeError naming `arg`.
std::string path_argument(const py::handle& obj, const char* arg);
/// Whether `obj` is meant as a path (a str or an os.PathLike).
bool is_path_argument(const py::handle& obj);

void bind_distance(py::module_& m);
void bind_cell(py::module_& m);
void bind_watchdog(py::module_& m);
void bind_experiment(py::module_& m);

}  // namespace capwatch::python
