// capwatch._capwatch: the compiled part of the Python package (python/capwatch/__init__.py
// re-exports it). Every function calls the library or the CLI's own option handling; nothing is
// computed here that the CLI computes elsewhere.
#include "capwatch/backends/all.hpp"
#include "capwatch/core/build_info.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/files.hpp"
#include "common.hpp"
#include "strict_scalars.hpp"

#include <pybind11/numpy.h>

#include <sstream>

namespace capwatch::python {

const Registry& registry() {
  static const Registry r = make_registry();
  return r;
}

Flags& Flags::add(const char* flag, const std::optional<std::string>& value) {
  if (value) {
    args_.emplace_back(flag);
    args_.push_back(*value);
  }
  return *this;
}

Flags& Flags::add(const char* flag, const std::optional<double>& value) {
  return add(flag, value ? std::optional<std::string>(format_double(*value)) : std::nullopt);
}

Flags& Flags::add(const char* flag, const std::optional<Real>& value) {
  return add(flag, value ? std::optional<double>(value->value) : std::nullopt);
}

Flags& Flags::add(const char* flag, const std::optional<Integer>& value) {
  return add(flag, value ? std::optional<std::string>(value->text) : std::nullopt);
}

Flags& Flags::add(const char* flag, const std::optional<long long>& value) {
  return add(flag, value ? std::optional<std::string>(std::to_string(*value)) : std::nullopt);
}

bool is_boolean(py::handle h) {
  if (PyBool_Check(h.ptr())) return true;
  const std::string_view type = Py_TYPE(h.ptr())->tp_name;
  return type == "numpy.bool_" || type == "numpy.bool";
}

bool is_array(py::handle h) { return py::isinstance<py::array>(h); }

bool is_numpy_scalar(py::handle h) {
  const std::string_view type = Py_TYPE(h.ptr())->tp_name;
  return type.substr(0, 6) == "numpy." && type != "numpy.ndarray" && !py::hasattr(h, "mask") &&
         py::hasattr(h, "dtype") && py::len(h.attr("shape")) == 0;
}

bool is_path_argument(const py::handle& obj) {
  return py::isinstance<py::str>(obj) || py::hasattr(obj, "__fspath__");
}

std::string path_argument(const py::handle& obj, const char* arg) {
  const py::object text =
      py::isinstance<py::str>(obj) ? py::reinterpret_borrow<py::object>(obj)
      : py::hasattr(obj, "__fspath__") ? obj.attr("__fspath__")()
                                       : py::object();
  if (!text || !py::isinstance<py::str>(text)) {
    throw py::type_error(std::string(arg) + ": expected a path (str or os.PathLike of str), got " +
                         std::string(py::str(py::type::of(obj).attr("__name__"))));
  }
  return text.cast<std::string>();
}

cli::po::variables_map parse_flags(cli::po::options_description& desc, const Flags& flags) {
  cli::po::variables_map vm;
  std::ostringstream out, err;
  cli::parse_options(flags.args(), desc, "", vm, {out, err});
  return vm;
}

void warn_unused(const std::string& note) {
  if (note.empty()) return;
  // "--kappa-max" is the keyword kappa_max here.
  std::string text = note;
  for (const auto& [flag, keyword] : {std::pair<const char*, const char*>{"--kappa-max", "kappa_max"},
                                      {"--bound-speeds", "bound_speeds"}}) {
    for (std::size_t at; (at = text.find(flag)) != std::string::npos;) {
      text.replace(at, std::string(flag).size(), keyword);
    }
  }
  if (PyErr_WarnEx(PyExc_UserWarning, text.c_str(), 1) != 0) throw py::error_already_set();
}

}  // namespace capwatch::python

PYBIND11_MODULE(_capwatch, m) {
  namespace py = pybind11;
  using namespace capwatch;
  m.doc() =
      "capwatch's compiled core: distance backends, cells, the watchdog and the experiment "
      "runner (see the capwatch package and docs/python.md).";
  // Bad input (a malformed file, an unknown backend, a value outside its limit): the library's
  // one-line message, unchanged.
  static py::exception<InputError> input_error(m, "InputError", PyExc_Exception);
  static py::exception<OutputError> output_error(m, "OutputError", PyExc_OSError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(input_error.ptr(), e.what());
    } catch (const OutputError& e) {
      PyErr_SetString(output_error.ptr(), e.what());
    }
  });
  input_error.doc() =
      "Bad input, as the capwatch CLI reports it (exit 2): one line naming the file, line and "
      "field (or the flag the keyword argument stands for).";
  output_error.doc() = "An output that could not be written (the CLI's exit 1).";
  m.attr("__version__") = CAPWATCH_VERSION;
  m.def(
      "build_info",
      [] {
        const BuildInfo& b = build_info();
        py::dict d;
        d["git_revision"] = b.git_revision;
        d["compiler"] = b.compiler;
        d["compiler_flags"] = b.compiler_flags;
        d["build_type"] = b.build_type;
        return d;
      },
      "What built this module: git revision, compiler, flags and build type (as recorded in "
      "run.txt).");
  python::bind_distance(m);
  python::bind_cell(m);
  python::bind_watchdog(m);
  python::bind_experiment(m);
}
