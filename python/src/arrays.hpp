#pragma once
// Checks of the numpy arrays the Python API takes, and the conversions at its edge. A wrong type or
// dtype raises TypeError, a wrong shape or a non-contiguous array ValueError, each naming the
// argument; nothing is converted silently.

#include "capwatch/core/capsule.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstddef>
#include <string>
#include <vector>

namespace capwatch::python {

namespace py = pybind11;

/// `obj` as a C-contiguous float64 array of `ndim` dimensions whose dimension i equals shape[i]
/// (-1: any size). Raises TypeError (not an array, another dtype) or ValueError (dimensions,
/// shape, not C-contiguous) naming `arg`.
py::array_t<double> float64_array(const py::handle& obj, const char* arg, std::vector<long> shape);

/// The same for an integer index array of shape (K, 2) (any integer dtype; converted to uint32
/// after a check that every index is in [0, limit)), raising ValueError naming `arg` otherwise.
std::vector<PairIndex> pair_index_array(const py::handle& obj, const char* arg, std::size_t limit);

/// Rows x0, y0, z0, x1, y1, z1, r of a (N, 7) float64 array as capsules (the pairs CSV's columns).
void capsules_from_rows(const double* rows, std::size_t n, Capsule* out);
/// Capsules as (N, 7) rows.
void capsules_to_rows(const Capsule* capsules, std::size_t n, double* out);

/// (K, 2) uint32 array of pair indices.
py::array_t<std::uint32_t> pair_array(const std::vector<PairIndex>& pairs);

/// The shape of an array as the messages write it: "(7, 1)".
std::string actual_shape(const py::array& a);

/// Raises ValueError naming `arg` with `message`.
[[noreturn]] void value_error(const char* arg, const std::string& message);
[[noreturn]] void type_error(const char* arg, const std::string& message);
/// TypeError naming `arg` when obj is a numpy masked array: its masked entries would be read as the
/// numbers underneath (missing input turned into values). Every array argument is checked.
void refuse_masked(const py::handle& obj, const char* arg);

}  // namespace capwatch::python
