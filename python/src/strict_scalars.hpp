#pragma once
// Scalars from Python without silent conversion: pybind11's own casters take True for 1.0 and 1,
// None for False, and 1.7 for the integer 1. These accept what a number or a flag is and refuse the
// rest with pybind11's TypeError (the function's signature with the expected types).
//   Real:    int, float, or a numpy number (not bool, numpy.bool_, None or an array)
//   Integer: int or a numpy integer (not bool, a float or an array)
//   Flag:    bool or numpy.bool_ (not None or a number)

#include <pybind11/pybind11.h>

#include <limits>
#include <string>

namespace capwatch::python {

struct Real {
  double value = 0.0;
};
struct Integer {
  long long value = 0;  ///< saturated at the ends of long long for a larger Python int
  std::string text;     ///< the int in decimal, as given: what a flag passes on and a limit names
};
struct Flag {
  bool value = false;
};

/// True for Python's bool and numpy.bool_ (which numbers must not be).
bool is_boolean(pybind11::handle h);
/// True for a numpy scalar (numpy.float32, numpy.int64, ...), not an array.
bool is_numpy_scalar(pybind11::handle h);
/// True for a numpy array of any shape (a one-element array is no number: ndarray has __index__
/// and __float__).
bool is_array(pybind11::handle h);

}  // namespace capwatch::python

namespace pybind11::detail {

template <>
struct type_caster<capwatch::python::Real> {
  PYBIND11_TYPE_CASTER(capwatch::python::Real, const_name("float"));
  bool load(handle src, bool) {
    if (!src || src.is_none() || capwatch::python::is_boolean(src) ||
        capwatch::python::is_array(src)) {
      return false;
    }
    if (!PyFloat_Check(src.ptr()) && !PyIndex_Check(src.ptr()) &&
        !capwatch::python::is_numpy_scalar(src)) {  // numpy.float32 and kin; never an array
      return false;
    }
    const double v = PyFloat_AsDouble(src.ptr());
    if (v == -1.0 && PyErr_Occurred()) {
      PyErr_Clear();
      return false;
    }
    value.value = v;
    return true;
  }
  static handle cast(const capwatch::python::Real& r, return_value_policy, handle) {
    return PyFloat_FromDouble(r.value);
  }
};

template <>
struct type_caster<capwatch::python::Integer> {
  PYBIND11_TYPE_CASTER(capwatch::python::Integer, const_name("int"));
  bool load(handle src, bool) {
    if (!src || capwatch::python::is_boolean(src) || capwatch::python::is_array(src) ||
        !PyIndex_Check(src.ptr())) {
      return false;
    }
    const object index = reinterpret_steal<object>(PyNumber_Index(src.ptr()));
    if (!index) {
      PyErr_Clear();
      return false;
    }
    // Any int is taken: one beyond long long (2**70) keeps its text for the limit check that
    // names it, where refusing it here made pybind11 raise a TypeError listing the signature.
    int overflow = 0;
    const long long v = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
    if (v == -1 && PyErr_Occurred()) {
      PyErr_Clear();
      return false;
    }
    value.value = overflow > 0   ? std::numeric_limits<long long>::max()
                  : overflow < 0 ? std::numeric_limits<long long>::min()
                                 : v;
    const object text = reinterpret_steal<object>(PyObject_Str(index.ptr()));
    if (text) {
      value.text = text.cast<std::string>();
    } else {
      // More digits than Python converts to text (sys.get_int_max_str_digits()): named by its
      // side, which every limit refuses as it refuses any text that is not an integer in range.
      PyErr_Clear();
      value.text = overflow > 0 ? "an integer above 2**63" : "an integer below -2**63";
    }
    return true;
  }
  static handle cast(const capwatch::python::Integer& i, return_value_policy, handle) {
    return PyLong_FromLongLong(i.value);
  }
};

template <>
struct type_caster<capwatch::python::Flag> {
  PYBIND11_TYPE_CASTER(capwatch::python::Flag, const_name("bool"));
  bool load(handle src, bool) {
    if (!src || !capwatch::python::is_boolean(src)) return false;
    value.value = PyObject_IsTrue(src.ptr()) == 1;
    return true;
  }
  static handle cast(const capwatch::python::Flag& f, return_value_policy, handle) {
    return handle(f.value ? Py_True : Py_False).inc_ref();
  }
};

}  // namespace pybind11::detail
