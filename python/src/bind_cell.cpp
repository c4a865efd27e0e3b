// Cells from Python: loading (the CLI's --cell/--candidates/--pairs), names, limits, and forward
// kinematics of one or many configurations into capsule arrays.
#include "arrays.hpp"
#include "capwatch/kinematics/cell.hpp"
#include "cell.hpp"
#include "common.hpp"

#include <pybind11/stl.h>

namespace capwatch::python {
namespace {

PyCell load_cell(const py::handle& path_obj, const py::handle& candidates_obj,
                 const std::optional<std::string>& pairs) {
  const std::string path = path_argument(path_obj, "path");
  const std::optional<std::string> candidates =
      candidates_obj.is_none() ? std::nullopt
                               : std::optional<std::string>(path_argument(candidates_obj,
                                                                          "candidates"));
  cli::po::options_description desc;
  cli::add_cell_flags(desc, true);
  Flags flags;
  flags.add("--cell", path).add("--candidates", candidates).add("--pairs", pairs);
  const auto vm = parse_flags(desc, flags);
  PyCell cell{cli::load_watched_cell(vm), path};
  warn_unused(cell.watched.note);  // a candidate file that leaves pairs that can touch unwatched
  return cell;
}

py::array_t<double> limits_array(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}


py::array_t<double> fk(const PyCell& pc, const py::handle& q_obj, Flag enforce_limits_flag) {
  const bool enforce_limits = enforce_limits_flag.value;  // True or False, never None
  const kinematics::Cell& cell = *pc.watched.cell;
  const auto robots = static_cast<long>(cell.robots().size());
  const auto joints = static_cast<long>(cell.num_joints());
  const long per_robot = joints / robots;
  // (robots, joints) is one configuration only where it cannot be read as (T, num_joints): in a
  // cell of one robot a 2-D q is always a batch, (1, J) a batch of one.
  const bool rj = robots > 1 && uniform_joints(cell, per_robot);
  if (!py::isinstance<py::array>(q_obj)) {
    type_error("q", "expected a numpy float64 array of joint values");
  }
  const auto nd = py::reinterpret_borrow<py::array>(q_obj).ndim();
  py::array_t<double> q;
  bool many = false;
  const std::string one_shape = rj ? "(" + std::to_string(joints) + ",) or (" +
                                         std::to_string(robots) + ", " + std::to_string(per_robot) +
                                         ")"
                                   : "(" + std::to_string(joints) + ",)";
  if (nd == 1) {
    q = float64_array(q_obj, "q", {joints});
  } else if (nd == 2 && rj && py::reinterpret_borrow<py::array>(q_obj).shape(0) == robots &&
             py::reinterpret_borrow<py::array>(q_obj).shape(1) == per_robot) {
    q = float64_array(q_obj, "q", {robots, per_robot});
  } else if (nd == 2) {
    q = float64_array(q_obj, "q", {-1, joints});
    many = true;
  } else if (nd == 3 && rj) {
    q = float64_array(q_obj, "q", {-1, robots, per_robot});
    many = true;
  } else {
    value_error(
        "q", "expected one configuration " + one_shape + " or many (T, " + std::to_string(joints) +
                 ")" +
                 (rj ? " or (T, " + std::to_string(robots) + ", " + std::to_string(per_robot) + ")"
                     : std::string()) +
                 ", got " + std::to_string(nd) + " dimensions");
  }
  const auto t = many ? static_cast<std::size_t>(q.shape(0)) : std::size_t{1};
  const std::size_t c = cell.num_components();
  py::array_t<double> out =
      many ? py::array_t<double>(
                 {static_cast<py::ssize_t>(t), static_cast<py::ssize_t>(c), py::ssize_t{7}})
           : py::array_t<double>({static_cast<py::ssize_t>(c), py::ssize_t{7}});
  const double* qd = q.data();
  double* od = out.mutable_data();
  {
    py::gil_scoped_release release;
    kinematics::CellState state = cell.make_state();
    std::vector<Capsule> capsules = cell.make_capsule_buffer();
    const auto n = static_cast<std::size_t>(joints);
    for (std::size_t k = 0; k < t; ++k) {
      const std::span<const double> qk(qd + k * n, n);
      cell.check_joint_values(qk, enforce_limits, "",
                              many ? "q[" + std::to_string(k) + "]" : std::string("q"));
      cell.capsules_W(qk, state, capsules);
      capsules_to_rows(capsules.data(), c, od + k * c * 7);
    }
  }
  return out;
}

}  // namespace

void bind_cell(py::module_& m) {
  py::class_<PyCell>(m, "Cell",
                     "A cell of robots (a cell file: models, capsules, base poses) with its "
                     "candidate pairs and the pairs a watchdog watches. Immutable.")
      .def_static("load", &load_cell, py::arg("path"), py::kw_only(),
                  py::arg("candidates") = py::none(), py::arg("pairs") = py::none(),
                  "Loads a cell file as `capwatch replay --cell PATH` does: candidates is a "
                  "candidate-pair file (default: the cell's conservative candidates), pairs is "
                  "'inter' (default: pairs of different robots) or 'all'. Raises InputError.")
      .def_property_readonly(
          "path", [](const PyCell& c) { return c.path; }, "the cell file")
      .def_property_readonly(
          "robot_names", [](const PyCell& c) { return c.watched.cell->robot_names(); },
          "robot names in cell order")
      .def_property_readonly(
          "joints_per_robot", [](const PyCell& c) { return c.watched.cell->joints_per_robot(); },
          "joint count of each robot")
      .def_property_readonly(
          "num_joints", [](const PyCell& c) { return c.watched.cell->num_joints(); },
          "length of a cell joint vector")
      .def_property_readonly(
          "component_names", [](const PyCell& c) { return c.watched.cell->component_names(); },
          "capsule names '<robot>.<capsule>', the rows of fk()")
      .def_property_readonly(
          "candidates", [](const PyCell& c) { return pair_array(c.watched.candidates); },
          "(K, 2) uint32 candidate pairs (indices into component_names)")
      .def_property_readonly(
          "pairs", [](const PyCell& c) { return pair_array(c.watched.pairs); },
          "(K, 2) uint32 pairs the watchdog watches (candidates under `pairs`)")
      .def_property_readonly(
          "scope", [](const PyCell& c) { return c.watched.scope; }, "'inter' or 'all'")
      .def(
          "pair_name",
          [](const PyCell& c, Integer a, Integer b) {
            // Two different components of the cell, each argument named by its own message.
            const long long n = static_cast<long long>(c.watched.cell->num_components());
            const auto check = [n](const char* arg, const Integer& i) {
              if (i.value < 0 || i.value >= n) {
                value_error(arg, i.text + " is not a component index of the cell (0 to " +
                                     std::to_string(n - 1) + ")");
              }
            };
            check("a", a);
            check("b", b);
            if (a.value == b.value) value_error("b", "the same component as a: a pair is two");
            return c.watched.cell->pair_name(
                {static_cast<std::uint32_t>(a.value), static_cast<std::uint32_t>(b.value)});
          },
          py::arg("a"), py::arg("b"), "'r1.link3-r2.link4' for two different component indices")
      .def_property_readonly(
          "lower_limits",
          [](const PyCell& c) { return limits_array(c.watched.cell->lower_limits()); },
          "joint lower limits (rad or m)")
      .def_property_readonly(
          "upper_limits",
          [](const PyCell& c) { return limits_array(c.watched.cell->upper_limits()); },
          "joint upper limits (rad or m)")
      .def_property_readonly(
          "velocity_limits",
          [](const PyCell& c) { return limits_array(c.watched.cell->velocity_limits()); },
          "joint velocity limits (rad/s or m/s)")
      .def(
          "fk", &fk, py::arg("q"), py::kw_only(), py::arg("enforce_limits") = true,
          "Forward kinematics: every capsule in the world frame as rows x0, y0, z0, x1, y1, z1, r. "
          "q is one configuration, (num_joints,) or (robots, joints), giving (C, 7), or many, "
          "(T, num_joints) or (T, robots, joints), giving (T, C, 7); in a cell of one robot a 2-D q "
          "is always many. A non-finite value (or one "
          "outside the joint limits, unless enforce_limits=False) raises InputError.");
}

bool uniform_joints(const kinematics::Cell& cell, long joints) {
  for (std::size_t j : cell.joints_per_robot()) {
    if (static_cast<long>(j) != joints) return false;
  }
  return true;
}

}  // namespace capwatch::python
