#include "arrays.hpp"

#include <sstream>

namespace capwatch::python {

void value_error(const char* arg, const std::string& message) {
  throw py::value_error(std::string(arg) + ": " + message);
}

void type_error(const char* arg, const std::string& message) {
  throw py::type_error(std::string(arg) + ": " + message);
}

namespace {

std::string shape_text(const std::vector<long>& shape) {
  std::ostringstream s;
  s << '(';
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i) s << ", ";
    if (shape[i] < 0) {
      s << (i == 0 ? "N" : "*");
    } else {
      s << shape[i];
    }
  }
  s << (shape.size() == 1 ? ",)" : ")");
  return s.str();
}

}  // namespace

std::string actual_shape(const py::array& a) {
  std::vector<long> shape;
  for (py::ssize_t i = 0; i < a.ndim(); ++i) shape.push_back(static_cast<long>(a.shape(i)));
  return shape_text(shape);
}

void refuse_masked(const py::handle& obj, const char* arg) {
  if (!py::hasattr(obj, "mask")) return;  // a plain ndarray has no mask: no import on this path
  if (py::isinstance(obj, py::module_::import("numpy.ma").attr("MaskedArray"))) {
    type_error(arg, "a masked array is not accepted: its masked entries would be read as numbers "
                    "(fill them, e.g. numpy.ma.filled(a, numpy.nan), or drop them)");
  }
}

py::array_t<double> float64_array(const py::handle& obj, const char* arg, std::vector<long> shape) {
  if (!py::isinstance<py::array>(obj)) {
    type_error(arg, "expected a numpy array of float64 with shape " + shape_text(shape) + ", got " +
                        std::string(py::str(py::type::of(obj).attr("__name__"))));
  }
  refuse_masked(obj, arg);
  const auto a = py::reinterpret_borrow<py::array>(obj);
  // Equal, not identical: an unpickled array (one that came back from a Dask worker or a
  // multiprocessing pool) holds its own float64 descriptor; a byte-swapped one is not equal.
  if (!a.dtype().equal(py::dtype::of<double>())) {
    type_error(arg, "expected dtype float64, got " + std::string(py::str(a.dtype())));
  }
  bool shape_ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (std::size_t i = 0; shape_ok && i < shape.size(); ++i) {
    shape_ok = shape[i] < 0 || a.shape(static_cast<py::ssize_t>(i)) == shape[i];
  }
  if (!shape_ok) {
    value_error(arg, "expected shape " + shape_text(shape) + ", got " + actual_shape(a));
  }
  if (!(a.flags() & py::array::c_style)) {
    value_error(arg,
                "the array is not C-contiguous (numpy.ascontiguousarray makes a copy that is)");
  }
  return py::reinterpret_borrow<py::array_t<double>>(obj);
}

std::vector<PairIndex> pair_index_array(const py::handle& obj, const char* arg, std::size_t limit) {
  if (!py::isinstance<py::array>(obj)) {
    type_error(arg, "expected a numpy integer array with shape (K, 2), got " +
                        std::string(py::str(py::type::of(obj).attr("__name__"))));
  }
  refuse_masked(obj, arg);
  const auto a = py::reinterpret_borrow<py::array>(obj);
  const char kind = a.dtype().kind();
  if (kind != 'i' && kind != 'u') {
    type_error(arg, "expected an integer dtype, got " + std::string(py::str(a.dtype())));
  }
  if (a.ndim() != 2 || a.shape(1) != 2) {
    value_error(arg, "expected shape (K, 2), got " + actual_shape(a));
  }
  if (!(a.flags() & py::array::c_style)) {
    value_error(arg,
                "the array is not C-contiguous (numpy.ascontiguousarray makes a copy that is)");
  }
  // One conversion to int64, or to uint64 for an unsigned dtype (exact for every integer dtype; an
  // index of 2^63 was named as -9223372036854775808).
  const auto k = static_cast<std::size_t>(a.shape(0));
  std::vector<PairIndex> out(k);
  const auto read = [&](const auto* p) {
    for (std::size_t i = 0; i < k; ++i) {
      for (int j = 0; j < 2; ++j) {
        const auto v = p[2 * i + static_cast<std::size_t>(j)];
        if (v < 0 || static_cast<std::uint64_t>(v) >= limit) {
          value_error(arg, "index " + std::to_string(v) + " in row " + std::to_string(i) +
                               " is outside [0, " + std::to_string(limit) + ")");
        }
      }
      out[i] = {static_cast<std::uint32_t>(p[2 * i]), static_cast<std::uint32_t>(p[2 * i + 1])};
    }
  };
  if (kind == 'u') {
    read(py::array_t<std::uint64_t, py::array::c_style | py::array::forcecast>::ensure(a).data());
  } else {
    read(py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(a).data());
  }
  return out;
}

void capsules_from_rows(const double* rows, std::size_t n, Capsule* out) {
  for (std::size_t i = 0; i < n; ++i) {
    const double* r = rows + 7 * i;
    out[i].p0_W = {r[0], r[1], r[2]};
    out[i].p1_W = {r[3], r[4], r[5]};
    out[i].radius_m = r[6];
  }
}

void capsules_to_rows(const Capsule* capsules, std::size_t n, double* out) {
  for (std::size_t i = 0; i < n; ++i) {
    double* r = out + 7 * i;
    const Capsule& c = capsules[i];
    r[0] = c.p0_W.x();
    r[1] = c.p0_W.y();
    r[2] = c.p0_W.z();
    r[3] = c.p1_W.x();
    r[4] = c.p1_W.y();
    r[5] = c.p1_W.z();
    r[6] = c.radius_m;
  }
}

py::array_t<std::uint32_t> pair_array(const std::vector<PairIndex>& pairs) {
  py::array_t<std::uint32_t> out({static_cast<py::ssize_t>(pairs.size()), py::ssize_t{2}});
  std::uint32_t* p = out.mutable_data();
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    p[2 * i] = pairs[i].a;
    p[2 * i + 1] = pairs[i].b;
  }
  return out;
}

}  // namespace capwatch::python
