// Backends from Python: the registry, one pair, and batches of pairs on numpy arrays.
#include "arrays.hpp"
#include "backend_flags.hpp"
#include "capwatch/backends/exact_simd.hpp"
#include "capwatch/backends/guarded.hpp"
#include "capwatch/core/backend.hpp"
#include "capwatch/core/format.hpp"
#include "common.hpp"
#include "watchdog_flags.hpp"

#include <pybind11/stl.h>

#include <limits>
#include <memory>
#include <mutex>
#include <span>

namespace capwatch::python {
namespace {

/// The one call of a batch from Python: `capwatch pairs`'s rule, a chunk that the guard failed
/// redone pair by pair (only the pairs the library cannot answer fail, as in the CLI).
void batch_distances(DistanceBackend& backend, std::span<const Capsule> capsules,
                     std::span<const PairIndex> pairs, std::span<DistanceResult> out) {
  distance_batch_isolating_failures(backend, capsules, pairs, out);
}

/// The numpy columns of a batch, allocated with the GIL held and filled without it.
struct BatchResult {
  py::array_t<double> distance, axis_distance, point_a, point_b, condition, mu_a, mu_b;
  py::array_t<std::int8_t> status;
  py::array_t<std::int32_t> case_id;
  std::size_t size = 0;

  explicit BatchResult(std::size_t n)
      : distance(static_cast<py::ssize_t>(n)),
        axis_distance(static_cast<py::ssize_t>(n)),
        point_a({static_cast<py::ssize_t>(n), py::ssize_t{3}}),
        point_b({static_cast<py::ssize_t>(n), py::ssize_t{3}}),
        condition(static_cast<py::ssize_t>(n)),
        mu_a(static_cast<py::ssize_t>(n)),
        mu_b(static_cast<py::ssize_t>(n)),
        status(static_cast<py::ssize_t>(n)),
        case_id(static_cast<py::ssize_t>(n)),
        size(n) {}
};

/// Raw pointers of a BatchResult, for the part that runs without the GIL.
struct BatchColumns {
  double *distance, *axis, *pa, *pb, *condition, *mu_a, *mu_b;
  std::int8_t* status;
  std::int32_t* case_id;

  explicit BatchColumns(BatchResult& r)
      : distance(r.distance.mutable_data()),
        axis(r.axis_distance.mutable_data()),
        pa(r.point_a.mutable_data()),
        pb(r.point_b.mutable_data()),
        condition(r.condition.mutable_data()),
        mu_a(r.mu_a.mutable_data()),
        mu_b(r.mu_b.mutable_data()),
        status(r.status.mutable_data()),
        case_id(r.case_id.mutable_data()) {}

  void store(std::size_t i, const DistanceResult& d) const {
    distance[i] = d.distance_m;
    axis[i] = d.axis_distance_m;
    for (int k = 0; k < 3; ++k) {
      pa[3 * i + static_cast<std::size_t>(k)] = d.point_a_W[k];
      pb[3 * i + static_cast<std::size_t>(k)] = d.point_b_W[k];
    }
    condition[i] = d.condition;
    mu_a[i] = d.mu_a;
    mu_b[i] = d.mu_b;
    status[i] = static_cast<std::int8_t>(d.status);
    case_id[i] = d.case_id;
  }
};

/// One backend instance; calls are serialised (a DistanceBackend is not thread safe), the GIL is
/// released around every batch.
class Backend {
 public:
  Backend(const std::string& name, std::optional<Real> kappa_max,
          std::optional<std::string> guard, std::optional<Real> guard_timeout) {
    cli::po::options_description desc;
    cli::add_backend_options(desc);
    Flags flags;
    flags.add("--backend", name)
        .add("--kappa-max", kappa_max)
        .add("--guard", guard)
        .add("--guard-timeout", guard_timeout);
    const auto vm = parse_flags(desc, flags);
    backend_ = cli::make_backend(vm);
    warn_unused(cli::unused_flag_note(vm, {name}, nullptr));
    guard_ = vm["guard"].as<std::string>();
    kappa_max_ = vm["kappa-max"].as<double>();
  }

  std::string name() const { return std::string(backend_->name()); }
  const std::string& guard() const { return guard_; }
  double kappa_max() const { return kappa_max_; }
  bool guarded() const { return runs_guarded(registry().info(name()), guard_mode()); }

  DistanceResult distance(const py::handle& a, const py::handle& b) {
    const Capsule ca = one_capsule(a, "a");
    const Capsule cb = one_capsule(b, "b");
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    return backend_->distance(ca, cb);
  }

  BatchResult distance_batch(const py::handle& first_arg, const py::handle& second,
                             std::optional<BatchResult> reuse) {
    // An integer array, or any (K, 2) array (which pair_index_array refuses unless its dtype is
    // an integer one: a float (K, 2) array is a mistyped index array, not a capsule array).
    bool index_mode = false;
    if (py::isinstance<py::array>(second)) {
      const auto s = py::reinterpret_borrow<py::array>(second);
      const char kind = s.dtype().kind();
      index_mode = kind == 'i' || kind == 'u' || (s.ndim() == 2 && s.shape(1) == 2);
      // An integer array of capsule rows beside capsule rows: the pairwise form with b of the
      // wrong dtype, not a mis-shaped index array (which "pairs: expected shape (K, 2)" said).
      if ((kind == 'i' || kind == 'u') && s.ndim() == 2 && s.shape(1) == 7 &&
          py::isinstance<py::array>(first_arg) &&
          py::reinterpret_borrow<py::array>(first_arg).ndim() == 2 &&
          py::reinterpret_borrow<py::array>(first_arg).shape(1) == 7) {
        type_error("b", "an integer (N, 7) array: capsule rows are float64 (an index array of "
                        "pairs is (K, 2))");
      }
    }
    if (index_mode) {
      const auto caps = float64_array(first_arg, "capsules", {-1, 7});
      const auto m = static_cast<std::size_t>(caps.shape(0));
      check_count(m, "capsules");
      const std::vector<PairIndex> pairs = pair_index_array(second, "pairs", m);
      BatchResult result = output(std::move(reuse), pairs.size());
      BatchColumns columns(result);
      const double* rows = caps.data();
      py::gil_scoped_release release;
      std::vector<Capsule> capsules(m);
      capsules_from_rows(rows, m, capsules.data());
      std::vector<DistanceResult> out(std::min(pairs.size(), kChunk));
      std::lock_guard<std::mutex> lock(mutex_);
      for (std::size_t first = 0; first < pairs.size(); first += kChunk) {
        const std::size_t n = std::min(kChunk, pairs.size() - first);
        batch_distances(*backend_, capsules, std::span(pairs).subspan(first, n),
                        std::span(out).first(n));
        for (std::size_t i = 0; i < n; ++i) columns.store(first + i, out[i]);
      }
      return result;
    }
    const auto a = float64_array(first_arg, "a", {-1, 7});
    const auto b = float64_array(second, "b", {-1, 7});
    const auto n = static_cast<std::size_t>(a.shape(0));
    if (b.shape(0) != a.shape(0)) {
      value_error("b", "has " + std::to_string(b.shape(0)) + " rows, a has " + std::to_string(n));
    }
    BatchResult result = output(std::move(reuse), n);
    BatchColumns columns(result);
    const double* rows_a = a.data();
    const double* rows_b = b.data();
    py::gil_scoped_release release;
    // In chunks that stay in cache: capsule i of a chunk's a is capsule i, of its b capsule
    // chunk + i, and the pairs are (i, chunk + i).
    const std::size_t chunk = std::min(n, kChunk);
    std::vector<Capsule> capsules(2 * chunk);
    std::vector<PairIndex> pairs(chunk);
    std::vector<DistanceResult> out(chunk);
    std::lock_guard<std::mutex> lock(mutex_);
    for (std::size_t first = 0; first < n; first += kChunk) {
      const std::size_t k = std::min(kChunk, n - first);
      capsules_from_rows(rows_a + 7 * first, k, capsules.data());
      capsules_from_rows(rows_b + 7 * first, k, capsules.data() + k);
      for (std::size_t i = 0; i < k; ++i) {
        pairs[i] = {static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(k + i)};
      }
      batch_distances(*backend_, std::span(capsules).first(2 * k), std::span(pairs).first(k),
                      std::span(out).first(k));
      for (std::size_t i = 0; i < k; ++i) columns.store(first + i, out[i]);
    }
    return result;
  }

  /// What the guard said about the last query ("" when it ran, or when not guarded).
  std::string guard_failure() {
    std::lock_guard<std::mutex> lock(mutex_);
    return capwatch::guard_failure(*backend_);
  }

 private:
  GuardMode guard_mode() const { return *guard_mode_from_string(guard_); }

  /// Pairs per call of batch_distances: the buffers of a chunk stay in cache, and a batch of any
  /// size allocates no more than one chunk besides its numpy results.
  static constexpr std::size_t kChunk = 1024;

  /// The result arrays: `reuse` (the `out` argument) when given, else fresh ones.
  static BatchResult output(std::optional<BatchResult> reuse, std::size_t n) {
    if (!reuse) return BatchResult(n);
    if (reuse->size != n) {
      value_error("out", "has " + std::to_string(reuse->size) + " entries, the batch has " +
                             std::to_string(n));
    }
    return std::move(*reuse);
  }

  static void check_count(std::size_t capsules, const char* arg) {
    if (capsules > std::numeric_limits<std::uint32_t>::max()) {
      value_error(arg, "more than 2^32 capsules in one batch");
    }
  }

  /// 7 real numbers (a sequence or an array of integers or floats); None, strings, booleans and
  /// complex numbers are refused, not converted.
  static Capsule one_capsule(const py::handle& obj, const char* arg) {
    refuse_masked(obj, arg);
    // A list or tuple that mixes a bool with numbers becomes an integer array (True as 1): a bool
    // is refused as in every other numeric argument.
    if (!py::isinstance<py::array>(obj) && py::isinstance<py::sequence>(obj) &&
        !py::isinstance<py::str>(obj)) {
      const auto seq = py::reinterpret_borrow<py::sequence>(obj);
      for (std::size_t k = 0; k < seq.size(); ++k) {
        const auto item = py::array::ensure(seq[k]);
        if (item && item.dtype().kind() == 'b') {
          type_error(arg, "value " + std::to_string(k) + " is a bool, not a number");
        }
      }
    }
    const auto raw = py::array::ensure(obj);
    if (!raw) type_error(arg, "expected 7 numbers x0, y0, z0, x1, y1, z1, r");
    const char kind = raw.dtype().kind();
    if (kind != 'f' && kind != 'i' && kind != 'u') {
      type_error(arg, "expected 7 real numbers x0, y0, z0, x1, y1, z1, r, got dtype " +
                          std::string(py::str(raw.dtype())));
    }
    const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(raw);
    if (!a) type_error(arg, "expected 7 numbers x0, y0, z0, x1, y1, z1, r");
    if (a.ndim() != 1 || a.shape(0) != 7) {
      value_error(arg, "expected 7 numbers x0, y0, z0, x1, y1, z1, r, got shape " +
                           actual_shape(a));
    }
    Capsule c;
    capsules_from_rows(a.data(), 1, &c);
    return c;
  }

  std::unique_ptr<DistanceBackend> backend_;
  std::string guard_;
  double kappa_max_ = 0.0;
  std::mutex mutex_;
};

py::array_t<double> vec3(const Eigen::Vector3d& v) {
  py::array_t<double> a(3);
  for (int k = 0; k < 3; ++k) a.mutable_data()[k] = v[k];
  return a;
}

}  // namespace

void bind_distance(py::module_& m) {
  py::enum_<Status>(m, "Status", "What a backend could say about a pair (the CSV's status column).")
      .value("ok", Status::ok, "distance and points are valid")
      .value("ill_conditioned", Status::ill_conditioned,
             "paper solver: kappa_inf(A) above kappa_max; no number is reported")
      .value("parallel", Status::parallel, "paper solver: the segments are exactly parallel")
      .value("degenerate", Status::degenerate, "paper solver: a segment has zero length")
      .value("unsupported", Status::unsupported, "the backend cannot answer this query")
      .value("failed", Status::failed,
             "the library failed, the input is outside the domain, or the answer failed the check");

  py::class_<DistanceResult>(m, "DistanceResult",
                             "One distance query's answer (every field of the C++ DistanceResult); "
                             "numbers are NaN unless status is ok.")
      .def_readonly("distance", &DistanceResult::distance_m,
                    "signed surface distance, m (negative: overlap depth)")
      .def_readonly("axis_distance", &DistanceResult::axis_distance_m,
                    "distance between the two segments, m")
      .def_property_readonly(
          "point_a", [](const DistanceResult& r) { return vec3(r.point_a_W); },
          "closest point on segment a (world frame, m), shape (3,)")
      .def_property_readonly(
          "point_b", [](const DistanceResult& r) { return vec3(r.point_b_W); },
          "closest point on segment b (world frame, m), shape (3,)")
      .def_readonly("status", &DistanceResult::status, "a Status")
      .def_readonly("case_id", &DistanceResult::case_id,
                    "paper case 1..9; 0 where it does not apply")
      .def_readonly("condition", &DistanceResult::condition, "paper solver: kappa_inf(A), SI units")
      .def_readonly("mu_a", &DistanceResult::mu_a, "paper solver: infinite-line parameter of a")
      .def_readonly("mu_b", &DistanceResult::mu_b, "paper solver: infinite-line parameter of b")
      .def_property_readonly("ok", &DistanceResult::ok, "status is Status.ok")
      .def("__repr__", [](const DistanceResult& r) {
        return "DistanceResult(status=" + std::string(to_string(r.status)) +
               ", distance=" + format_double(r.distance_m) +
               ", axis_distance=" + format_double(r.axis_distance_m) +
               ", case_id=" + std::to_string(r.case_id) + ")";
      });

  py::class_<BatchResult>(m, "BatchResult",
                          "The answers of a batch as numpy arrays, one entry per pair: status "
                          "holds Status codes (int8), numbers are NaN unless the status is ok.")
      .def_readonly("distance", &BatchResult::distance, "(N,) signed surface distances, m")
      .def_readonly("axis_distance", &BatchResult::axis_distance, "(N,) segment distances, m")
      .def_readonly("status", &BatchResult::status, "(N,) int8 codes of Status")
      .def_readonly("point_a", &BatchResult::point_a, "(N, 3) closest points on a, m")
      .def_readonly("point_b", &BatchResult::point_b, "(N, 3) closest points on b, m")
      .def_readonly("case_id", &BatchResult::case_id, "(N,) int32 paper case ids (0: none)")
      .def_readonly("condition", &BatchResult::condition, "(N,) paper kappa_inf(A)")
      .def_readonly("mu_a", &BatchResult::mu_a, "(N,) paper line parameter of a")
      .def_readonly("mu_b", &BatchResult::mu_b, "(N,) paper line parameter of b")
      .def("__len__", [](const BatchResult& r) { return r.size; });

  m.def(
      "backends",
      [] {
        py::list out;
        for (const BackendInfo& b : registry().list()) {
          py::dict d;
          d["name"] = b.name;
          d["library"] = b.library;
          d["version"] = b.version;
          d["description"] = b.description;
          d["crash_safe"] = b.crash_safe;
          out.append(d);
        }
        return out;
      },
      "Every compiled backend, in the order `capwatch backends` prints them: dicts with name, "
      "library, version, description, crash_safe.");
  m.def(
      "simd_target", [] { return exact_simd_target(); },
      "The SIMD target exact's batch kernel runs on (as `capwatch backends` prints it: AVX3, AVX2, "
      "SSE4, SCALAR, or none in a build without SIMD); the environment variable CAPWATCH_SIMD, "
      "read at the first use, forces a lower one.");
  m.def(
      "simd_targets", [] { return exact_simd_targets(); },
      "The SIMD targets compiled in that this CPU supports, best first (empty without SIMD).");

  py::class_<Backend>(m, "Backend",
                      "A distance backend by name (capwatch.backends() lists them), created with "
                      "the options of `capwatch pairs`: kappa_max (paper), guard ('auto', 'on', "
                      "'off'; default 'auto': crash-prone libraries run in a worker process) and "
                      "guard_timeout (s). Bad options raise InputError with the CLI's message.")
      .def(py::init<const std::string&, std::optional<Real>, std::optional<std::string>,
                    std::optional<Real>>(),
           py::arg("name"), py::kw_only(), py::arg("kappa_max") = py::none(),
           py::arg("guard") = py::none(), py::arg("guard_timeout") = py::none())
      .def_property_readonly("name", &Backend::name, "registry name")
      .def_property_readonly("guard", &Backend::guard, "the guard mode: auto, on or off")
      .def_property_readonly("guarded", &Backend::guarded,
                             "whether queries run in a worker process")
      .def_property_readonly("kappa_max", &Backend::kappa_max, "paper backend's condition limit")
      .def("distance", &Backend::distance, py::arg("a"), py::arg("b"),
           "Distance between two capsules, each 7 numbers x0, y0, z0, x1, y1, z1, r (m). A capsule "
           "outside the domain gives status failed, as in the library.")
      .def("distance_batch", &Backend::distance_batch, py::arg("a"), py::arg("b"), py::kw_only(),
           py::arg("out") = py::none(),
           "distance_batch(a, b): rows of two float64 (N, 7) arrays, pair i = (a[i], b[i]); or "
           "distance_batch(capsules, pairs): a float64 (M, 7) array and an integer (K, 2) index "
           "array. Returns a BatchResult; the GIL is released while the batch runs. out: a "
           "BatchResult "
           "of the same size whose arrays are overwritten and returned (no new arrays).")
      .def("guard_failure", &Backend::guard_failure,
           "Guarded backends: why the last query failed (the worker crashed or timed out); '' "
           "when it ran.");
}

}  // namespace capwatch::python
