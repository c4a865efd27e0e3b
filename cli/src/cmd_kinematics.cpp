// capwatch fk | candidates | cell | fit-radii: the kinematics side of the CLI (README "Kinematics").
#include "capwatch/backends/all.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/core/io/ini.hpp"
#include "capwatch/core/limits.hpp"
#include "capwatch/core/parse.hpp"
#include "cli_support.hpp"
#include "watchdog_flags.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/rng.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/kinematics/cell_generator.hpp"
#include "capwatch/kinematics/model_loading.hpp"
#include "capwatch/kinematics/radius_fit.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <ostream>
#include <sstream>

namespace capwatch::cli {

namespace kin = capwatch::kinematics;

namespace {

std::string optional_text(const po::variables_map& vm, const char* key) {
  return vm.count(key) ? vm[key].as<std::string>() : std::string{};
}

void add_link_options(po::options_description& desc) {
  desc.add_options()("base-link", po::value<std::string>(),
                     "URDF only: the chain's base link (default: the root link)")(
      "tip-link", po::value<std::string>(),
      "URDF only: the chain's tip link, whose frame is the flange (default: the single leaf)");
}

std::string json_capsule(const std::string& name, const Capsule& c) {
  return "{\"name\":" + json_string(name) + ",\"p0\":" + json_vec3(c.p0_W) +
         ",\"p1\":" + json_vec3(c.p1_W) + ",\"radius\":" + json_number(c.radius_m) + "}";
}

template <class Range, class F>
std::string json_list(const Range& items, F&& each) {
  std::string out = "[";
  bool first = true;
  for (const auto& item : items) {
    out.append(first ? "" : ",").append(each(item));
    first = false;
  }
  return out + "]";
}

std::string factorial_text(std::size_t n) {
  double f = 1.0;
  for (std::size_t i = 2; i <= n; ++i) f *= static_cast<double>(i);
  return format_double(f);
}

}  // namespace

int cmd_fk(const std::vector<std::string>& args, Io io) {
  return guarded("fk", io, [&] {
    po::options_description desc("options");
    desc.add_options()("robot,r", po::value<std::string>()->required(),
                       "robot model: a URDF (first character '<') or a DH INI file")(
        "capsules,c", po::value<std::string>(),
        "capsule file (link radii, tool, base); without it the capsules have radius 0")(
        "q", po::value<std::string>()->required(),
        "joint values q1,...,qN (rad; m for prismatic joints), checked against the limits");
    add_link_options(desc);
    po::variables_map vm;
    if (!parse_options(args, desc,
                       "usage: capwatch fk --robot FILE [--capsules FILE] --q q1,...,qN "
                       "[--base-link L] [--tip-link L]\n\nPrints one JSON object in the robot's "
                       "base frame (metres): joints (names), joint_origins, joint_axes (unit), "
                       "flange (origin), flange_rotation (3x3, rows), capsules (name, p0, p1, "
                       "radius). A joint value outside its limits, NaN or a wrong count exits 2.",
                       vm, io)) {
      return kExitOk;
    }
    check_not_empty(vm, "robot", "empty file name");
    const std::string robot_path = vm["robot"].as<std::string>();
    kin::SerialChain chain =
        kin::load_chain(robot_path, optional_text(vm, "base-link"), optional_text(vm, "tip-link"));
    kin::CapsuleSpec spec;
    if (vm.count("capsules")) {
      spec = kin::load_capsule_spec(vm["capsules"].as<std::string>(), chain.num_joints());
    } else {
      spec.source = "(no capsule file)";
      spec.link_radius_m.assign(chain.num_joints(), 0.0);
    }
    const std::vector<double> q = parse_double_list(vm["q"].as<std::string>(),
                                                    {"", 0, "--q"}, chain.num_joints());
    chain.check_joint_values(q, true, "", "--q");
    const kin::RobotModel model(std::move(chain), std::move(spec));
    kin::FkResult fk = model.chain().make_result();
    model.chain().forward(q, fk);
    std::vector<Capsule> capsules(model.num_capsules());
    model.capsules(fk, capsules);
    // Numbers outside the capsule domain are no answer any backend or watchdog would take: the
    // configuration is refused, as `pair` refuses such a capsule.
    for (std::size_t c = 0; c < capsules.size(); ++c) {
      if (!is_valid(capsules[c])) {
        throw InputError("--q", "places capsule " + model.capsule_names()[c] +
                                    " outside the capsule domain (|coordinate| <= " +
                                    format_double(kMaxCoordinate_m) + " m)");
      }
    }

    const Eigen::Matrix3d R = fk.X_RF.linear();
    std::size_t i = 0;
    io.out << "{\"robot\":" << json_string(robot_path) << ",\"joints\":"
           << json_list(model.chain().joints(),
                        [](const kin::Joint& j) { return json_string(j.name); })
           << ",\"joint_origins\":" << json_list(fk.p_RJ, json_vec3)
           << ",\"joint_axes\":" << json_list(fk.axis_R, json_vec3)
           << ",\"flange\":" << json_vec3(fk.X_RF.translation()) << ",\"flange_rotation\":["
           << json_vec3(R.row(0).transpose()) << "," << json_vec3(R.row(1).transpose()) << ","
           << json_vec3(R.row(2).transpose()) << "],\"capsules\":"
           << json_list(capsules,
                        [&](const Capsule& c) { return json_capsule(model.capsule_names()[i++], c); })
           << "}\n";
    return kExitOk;
  });
}

namespace {

po::options_description candidates_options() {
  po::options_description desc("options");
  desc.add_options()("cell", po::value<std::string>()->required(), "cell file")(
      "samples", po::value<std::string>()->default_value("0"),
      ("random configurations for the sampled stage (0: skip it)" + limit_help(limits::samples))
          .c_str())("seed", po::value<std::string>()->default_value("1"),
                    ("seed of the sampled stage" + limit_help(limits::seed)).c_str())(
      "margin", po::value<std::string>()->default_value("0"),
      ("metres: a pair is kept when it can come (or came, sampled) within this distance" +
       limit_help(limits::distance)).c_str())(
      "backend", po::value<std::string>()->default_value("exact"),
      "distance backend of the sampled stage")(
      "out,o", po::value<std::string>(), "write the surviving pairs here (a,b CSV)");
  return desc;
}

// Every line is printed and also kept for the header of the --out file.
struct CandidateReport {
  std::ostream& out;
  std::vector<std::string> lines;
  void say(const std::string& line) {
    out << line << '\n';
    lines.push_back(line);
  }
};

std::vector<PairIndex> prune_never_close(const kin::Cell& cell,
                                         const std::vector<PairIndex>& pairs,
                                         const std::string& backend_name, long samples, long seed,
                                         double margin_m, CandidateReport& report) {
  auto backend = make_registry().create(backend_name, BackendOptions{});
  Rng rng(static_cast<std::uint64_t>(seed));
  const std::vector<double>& lo = cell.lower_limits();
  const std::vector<double>& hi = cell.upper_limits();
  const kin::JointSampler sampler = [&](std::span<double> q) {
    for (std::size_t j = 0; j < q.size(); ++j) {
      q[j] = rng.uniform(kin::sampling_lower(lo[j]), kin::sampling_upper(hi[j]));
    }
  };
  std::vector<PairIndex> kept = kin::without_never_close(
      cell, pairs, *backend, static_cast<std::size_t>(samples), margin_m, sampler);
  report.say("without pairs never within the margin in " + std::to_string(samples) +
             " sampled configurations (seed " + std::to_string(seed) + ", backend " +
             std::string(backend->name()) + "; an estimate, not a proof): " +
             std::to_string(kept.size()));
  return kept;
}

// Not a pruning stage: pairs already touching at the zero pose (clamped into the limits) would
// make a watchdog stop there, which is worth knowing before running one.
std::string touching_at_zero(const kin::Cell& cell, const std::vector<PairIndex>& pairs,
                             double margin_m) {
  std::vector<double> home(cell.num_joints(), 0.0);
  for (std::size_t j = 0; j < home.size(); ++j) {
    home[j] = std::clamp(0.0, cell.lower_limits()[j], cell.upper_limits()[j]);
  }
  std::vector<Capsule> capsules = cell.make_capsule_buffer();
  {
    kinematics::CellState fk_state = cell.make_state();
    cell.capsules_W(home, fk_state, capsules);
  }
  auto exact = make_registry().create("exact", BackendOptions{});
  std::string touching;
  std::size_t num_touching = 0;
  for (const PairIndex& p : pairs) {
    if (exact->distance(capsules[p.a], capsules[p.b]).distance_m <= margin_m) {
      touching.append(num_touching++ ? " " : "")
          .append(cell.component_names()[p.a] + "/" + cell.component_names()[p.b]);
    }
  }
  return "of these, within the margin at q = 0: " + std::to_string(num_touching) +
         (num_touching ? " (" + touching + ")" : "");
}

// The candidate stages of `candidates` (and `cell`): every count printed; the pairs written to
// out_path (a,b CSV with the report as its header) unless it is empty.
std::vector<PairIndex> candidate_stages(const kin::Cell& cell, const std::string& cell_path,
                                        double margin_m, long samples, long seed,
                                        const std::string& backend, const std::string& out_path,
                                        Io io, const std::string& out_field = "--out") {
  const std::size_t n = cell.num_components();
  CandidateReport report{io.out, {}};
  report.say("cell: " + cell_path + " (" + std::to_string(n) + " components)");
  report.say("paper's claim (n-1)! for n = " + std::to_string(n) + ": " + factorial_text(n - 1) +
             " combinations; the number of pairs is n(n-1)/2");
  std::vector<PairIndex> pairs = kin::all_pairs(n);
  report.say("all pairs: " + std::to_string(pairs.size()));
  pairs = kin::without_adjacent(cell, pairs);
  report.say("without adjacent pairs: " + std::to_string(pairs.size()));
  pairs = kin::without_always_overlapping(cell, pairs);
  report.say("without pairs of one robot that overlap in every configuration: " +
             std::to_string(pairs.size()));
  pairs = kin::without_unreachable(cell, pairs, margin_m);
  report.say("without pairs out of each other's reach (margin " + limit_number_text(margin_m) +
             " m): " + std::to_string(pairs.size()));
  if (samples > 0) pairs = prune_never_close(cell, pairs, backend, samples, seed, margin_m, report);
  report.say(touching_at_zero(cell, pairs, margin_m));
  // The sampled stage is an estimate: it can drop every pair of two robots that can meet, and a
  // watchdog refuses such candidates (unwatchable_pairs). Said now, not when the file is used.
  if (const auto rp = kin::unwatched_robot_pair(cell, pairs)) {
    note(io, "candidates",
         "no pair is left between robots " + quoted_excerpt(cell.robots()[rp->first].name) +
             " and " + quoted_excerpt(cell.robots()[rp->second].name) +
             ", whose reach bounds meet: a watchdog refuses these candidates (--samples 0 keeps "
             "every pair the reach bounds allow)");
  }
  if (!out_path.empty()) {
    std::ostringstream body;
    kin::write_candidate_pairs(body, cell, pairs, report.lines);
    write_file_atomic(out_path, body.str(), out_field);
    io.out << "wrote " << pairs.size() << " pairs to " << out_path << '\n';
  }
  return pairs;
}

}  // namespace

int cmd_candidates(const std::vector<std::string>& args, Io io) {
  return guarded("candidates", io, [&] {
    po::options_description desc = candidates_options();
    po::variables_map vm;
    if (!parse_options(args, desc,
                       "usage: capwatch candidates --cell FILE [--samples N] [--seed S] "
                       "[--margin M] [--backend B] [--out FILE]\n\nPrints the number of "
                       "component pairs after each stage: all pairs, without adjacent pairs, "
                       "without pairs of one robot that overlap in every configuration (links "
                       "k and k+2 around a\nlink shorter than their radii: structure, not "
                       "collisions), without pairs that cannot reach\neach other (conservative), "
                       "and with "
                       "--samples N without pairs never within the margin in N seeded random "
                       "configurations within the joint limits (an estimate, not a proof).",
                       vm, io)) {
      return kExitOk;
    }
    // Every flag is checked before anything is printed.
    check_output_files(vm, {"out"});
    const auto samples = static_cast<long>(integer_flag(vm, "samples", limits::samples));
    const auto seed = static_cast<long>(integer_flag(vm, "seed", limits::seed));
    const double margin_m =
        parse_limited_double(vm["margin"].as<std::string>(), limits::distance, {"--margin", 0, ""});
    check_backend(make_registry(), vm["backend"].as<std::string>(), "--backend");
    const std::string cell_path = vm["cell"].as<std::string>();
    kin::Cell cell = kin::Cell::load(cell_path);
    // Again now that the cell's files are known inputs: an --out that is one of them is refused
    // before the stages print (it was found at the write, after the whole report).
    check_output_files(vm, {"out"});

    const std::vector<PairIndex> pairs =
        candidate_stages(cell, cell_path, margin_m, samples, seed,
                         vm["backend"].as<std::string>(), optional_text(vm, "out"), io);
    (void)pairs;
    return kExitOk;
  });
}

int cmd_cell(const std::vector<std::string>& args, Io io) {
  return guarded("cell", io, [&] {
    po::options_description desc("options");
    desc.add_options()("robots", po::value<std::string>()->required(),
                       ("number of robots" + limit_help(limits::cell_robots)).c_str())(
        "layout", po::value<std::string>()->default_value("ring"),
        "ring (every robot facing the centre) or line (side by side along x, facing +y)")(
        "spacing", po::value<std::string>()->default_value("1"),
        ("metres between neighbouring bases" + limit_help(limits::reach)).c_str())(
        "model", po::value<std::string>()->required(), "robot model file (URDF or DH INI)")(
        "capsules", po::value<std::string>()->required(), "capsule file of the model")(
        "out,o", po::value<std::string>()->required(),
        "the cell file to write (NAME.ini); the candidates go to NAME.candidates.csv");
    po::variables_map vm;
    if (!parse_options(args, desc,
                       "usage: capwatch cell --robots N [--layout ring|line] [--spacing M] "
                       "--model FILE --capsules FILE --out NAME.ini\n\nWrites a cell of N "
                       "identical robots r1..rN (model and capsule paths relative to the cell "
                       "file) and its candidate pairs, the output of `capwatch candidates --cell "
                       "NAME.ini --out NAME.candidates.csv` (every stage but the sampled one).",
                       vm, io)) {
      return kExitOk;
    }
    const auto robots = static_cast<std::size_t>(integer_flag(vm, "robots", limits::cell_robots));
    const double spacing_m =
        parse_limited_double(vm["spacing"].as<std::string>(), limits::reach, {"--spacing", 0, ""});
    const std::string layout_name = vm["layout"].as<std::string>();
    if (layout_name != "ring" && layout_name != "line") {
      throw InputError("", 0, "--layout",
                       quoted_excerpt(layout_name) + " is not a layout (ring, line)");
    }
    const kin::CellLayout layout =
        layout_name == "ring" ? kin::CellLayout::ring : kin::CellLayout::line;
    const std::string out = vm["out"].as<std::string>();
    const std::string suffix = ".ini";
    if (out.size() <= suffix.size() || out.compare(out.size() - suffix.size(), suffix.size(),
                                                   suffix) != 0) {
      throw InputError("", 0, "--out", quoted_excerpt(out) + " must end in .ini");
    }
    const std::string candidates = out.substr(0, out.size() - suffix.size()) + ".candidates.csv";
    const std::string model = vm["model"].as<std::string>();
    const std::string capsules = vm["capsules"].as<std::string>();
    kin::RobotModel::load(model, capsules);  // the files must make a robot before one is written
    // Both outputs are checked, against the inputs just read too, before either is written.
    check_output_path(out, "--out");
    check_output_path(candidates, "--out (its candidates file)");
    namespace fs = std::filesystem;
    const fs::path dir = fs::absolute(fs::path(out)).parent_path();
    auto relative = [&](const std::string& p) {
      return fs::absolute(fs::path(p)).lexically_normal().lexically_relative(dir).string();
    };
    const std::string text = kin::generated_cell_ini(
        robots, layout, spacing_m, ini_value(relative(model), "--model"),
        ini_value(relative(capsules), "--capsules"),
        std::to_string(robots) + " IRB 120 style robots in a " + layout_name + ", " +
            format_double(spacing_m) +
            " m between neighbouring bases.\nWritten by: capwatch cell --robots " +
            std::to_string(robots) + " --layout " + layout_name + " --spacing " +
            format_double(spacing_m) + " --model M --capsules C --out " +
            fs::path(out).filename().string());
    write_file_atomic(out, text, "--out");
    io.out << "wrote " << out << '\n';
    const kin::Cell cell = kin::Cell::load(out);
    candidate_stages(cell, out, 0.0, 0, 1, "exact", candidates, io, "--out (its candidates file)");
    return kExitOk;
  });
}

int cmd_fit_radii(const std::vector<std::string>& args, Io io) {
  return guarded("fit-radii", io, [&] {
    po::options_description desc("options");
    desc.add_options()("urdf", po::value<std::string>()->required(), "URDF with collision meshes")(
        "mesh-dir", po::value<std::string>(),
        "folder that package:// mesh names are resolved against (default: the URDF's folder)")(
        "capsules", po::value<std::string>(),
        "capsule file to compare with (its [base] segment is the one the base is fitted about)")(
        "enclose", "add the radius the capsule file should hold so that every vertex is inside "
                   "(at least the fitted and the given radius, rounded up to 0.1 mm) and its change");
    add_link_options(desc);
    po::variables_map vm;
    if (!parse_options(args, desc,
                       "usage: capwatch fit-radii --urdf FILE [--mesh-dir DIR] [--capsules FILE] "
                       "[--base-link L] [--tip-link L] [--enclose]\n\nFor each body of the "
                       "chain, the smallest "
                       "capsule radius about its segment (joint origin k -> k+1, body frame) that "
                       "encloses its collision geometry. CSV: component,urdf_links,points,p0_x,"
                       "p0_y,p0_z,p1_x,p1_y,p1_z,radius_m,capsules_radius_m,difference_m "
                       "(the last two nan without --capsules); --enclose adds enclosing_radius_m "
                       "(the smallest multiple of 0.1 mm at least radius_m and capsules_radius_m: "
                       "every vertex lies inside a capsule of that radius) and change_m "
                       "(enclosing_radius_m - capsules_radius_m).",
                       vm, io)) {
      return kExitOk;
    }
    const std::string urdf = vm["urdf"].as<std::string>();
    const std::string base_link = optional_text(vm, "base-link");
    const std::string tip_link = optional_text(vm, "tip-link");
    std::optional<kin::CapsuleSpec> spec;
    if (vm.count("capsules")) {
      const std::size_t n = kin::load_urdf_chain(urdf, base_link, tip_link).num_joints();
      spec = kin::load_capsule_spec(vm["capsules"].as<std::string>(), n);
    }
    const std::vector<kin::FittedRadius> fits = kin::fit_radii(
        urdf, optional_text(vm, "mesh-dir"), base_link, tip_link,
        spec ? spec->base : std::nullopt);
    const bool enclose = vm.count("enclose") > 0;
    io.out << "component,urdf_links,points,p0_x,p0_y,p0_z,p1_x,p1_y,p1_z,radius_m,"
              "capsules_radius_m,difference_m"
           << (enclose ? ",enclosing_radius_m,change_m" : "") << "\n";
    for (std::size_t k = 0; k < fits.size(); ++k) {
      const kin::FittedRadius& f = fits[k];
      double given = std::numeric_limits<double>::quiet_NaN();
      if (spec && k == 0 && spec->base) given = spec->base->radius_m;
      if (spec && k > 0) given = spec->link_radius_m[k - 1];
      std::string links;
      for (const std::string& l : f.urdf_links) links.append(links.empty() ? "" : ";").append(l);
      io.out << f.component << ',' << links << ',' << f.num_points;
      for (const Eigen::Vector3d* p : {&f.p0_m, &f.p1_m}) {
        for (int c = 0; c < 3; ++c) io.out << ',' << format_double((*p)[c]);
      }
      io.out << ',' << format_double(f.radius_m) << ',' << format_double(given) << ','
             << format_double(f.radius_m - given);
      if (enclose) {
        const double r = kin::enclosing_radius_on_grid(f.radius_m, given);
        io.out << ',' << format_double(r) << ',' << format_double(r - given);
      }
      io.out << '\n';
    }
    return kExitOk;
  });
}

}  // namespace capwatch::cli
