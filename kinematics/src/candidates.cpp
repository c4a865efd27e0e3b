#include "capwatch/kinematics/candidates.hpp"

#include "capwatch/kinematics/config_batch.hpp"

#include "capwatch/core/io/csv.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/limits.hpp"
#include "capwatch/core/parse.hpp"

#include <algorithm>
#include <cmath>
#include <istream>
#include <iterator>
#include <limits>
#include <ostream>

namespace capwatch::kinematics {

namespace {

// A point within this distance of a joint axis is on it (exact zeros in the shipped models; the
// slack below covers what this tolerance could hide).
constexpr double kOnAxis_m = 1e-12;
// Added to every reach radius and subtracted from every bound distance, so that rounding can only
// keep a pair, never drop one.
constexpr double kSlack_m = 1e-9;

/// Distance between segments p0-p1 and q0-q1 (closest points by clamped line parameters, each
/// re-projected onto the other segment after clamping), robust to zero length.
double segment_distance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                        const Eigen::Vector3d& q0, const Eigen::Vector3d& q1) {
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0.0, t = 0.0;
  if (a <= 0.0 && e <= 0.0) return r.norm();
  if (a <= 0.0) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 0.0) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > 0.0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

double line_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& origin,
                     const Eigen::Vector3d& unit_axis) {
  const Eigen::Vector3d v = p - origin;
  return (v - v.dot(unit_axis) * unit_axis).norm();
}

/// Reach bounds of one robot in its base frame, in capsule order.
std::vector<Capsule> robot_reach_bounds_B(const RobotModel& model) {
  const SerialChain& chain = model.chain();
  const std::size_t n = chain.num_joints();
  const auto joints = chain.joints();
  FkResult fk = chain.make_result();
  const std::vector<double> zeros(n, 0.0);
  chain.forward(zeros, fk);

  // Points: joint origins 0..n-1, the flange n, the tool tip n+1 (of a [tool] or of the last
  // link's extension; a spec has at most one). Point m moves with joints < min(m, n).
  std::vector<Eigen::Vector3d> P(fk.p_RJ.begin(), fk.p_RJ.end());
  P.push_back(fk.X_RF.translation());
  const ToolSegment tool = model.capsule_spec().tool.value_or(ToolSegment{});
  const double extension_m = model.capsule_spec().last_link_extension_m;
  P.push_back(fk.X_RF.translation() + (tool.length_m + extension_m) * fk.axis_R[n - 1]);
  const std::size_t num_points = P.size();
  auto moved_by = [&](std::size_t m) { return std::min(m, n); };

  // Joint j leaves point m in place when it turns about an axis through m.
  auto leaves_in_place = [&](std::size_t j, std::size_t m) {
    return joints[j].type != JointType::prismatic && line_distance(P[m], fk.p_RJ[j], fk.axis_R[j]) <= kOnAxis_m;
  };
  // Point m is rigidly attached to joint i's moving body as far as joints after i are concerned.
  auto fixed_after = [&](std::size_t i, std::size_t m) {
    for (std::size_t j = i + 1; j < moved_by(m); ++j) {
      if (!leaves_in_place(j, m)) return false;
    }
    return true;
  };
  auto base_fixed = [&](std::size_t m) {
    for (std::size_t j = 0; j < moved_by(m); ++j) {
      if (!leaves_in_place(j, m)) return false;
    }
    return true;
  };
  // reach[i][m]: an upper bound on |P_m - P_i| over all joint values (i a joint, m > i). Joint i turns
  // about an axis through P_i and so keeps the distance; a prismatic joint i adds its stroke; joints
  // after i are bounded through a point P_k fixed to body i by the triangle inequality.
  std::vector<std::vector<double>> reach(n, std::vector<double>(num_points, 0.0));
  for (std::size_t i = n; i-- > 0;) {
    const double stroke = joints[i].type == JointType::prismatic
                              ? std::max(std::abs(joints[i].lower), std::abs(joints[i].upper))
                              : 0.0;
    for (std::size_t m = i + 1; m < num_points; ++m) {
      if (fixed_after(i, m)) {
        reach[i][m] = (P[m] - P[i]).norm() + stroke;
        continue;
      }
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t k = i + 1; k < moved_by(m); ++k) {
        if (fixed_after(i, k)) best = std::min(best, (P[k] - P[i]).norm() + stroke + reach[k][m]);
      }
      reach[i][m] = best;
    }
  }
  std::size_t centre = 0;
  for (std::size_t m = 0; m < n; ++m) {
    if (base_fixed(m)) centre = m;
  }
  auto bound = [&](std::size_t m) {
    if (base_fixed(m)) return (P[m] - P[centre]).norm();
    if (m > centre) return reach[centre][m];
    return (P[centre] - P[0]).norm() + reach[0][m];
  };
  auto bound_of = [&](std::size_t m0, std::size_t m1, double radius_m) {
    if (base_fixed(m0) && base_fixed(m1)) return Capsule{P[m0], P[m1], radius_m};
    const double r = std::max(bound(m0), bound(m1)) + radius_m + kSlack_m;
    return Capsule{P[centre], P[centre], r};
  };

  std::vector<Capsule> out;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t far = k + 1 == n && extension_m > 0.0 ? n + 1 : k + 1;
    out.push_back(bound_of(k, far, model.capsule_spec().link_radius_m[k]));
  }
  if (model.capsule_spec().tool) out.push_back(bound_of(n, n + 1, tool.radius_m));
  if (const auto& base = model.capsule_spec().base) {
    out.push_back(Capsule{base->p0_B, base->p1_B, base->radius_m});
  }
  return out;
}

std::string_view field_name(std::size_t column) { return column == 0 ? "a" : "b"; }

// The distance of point x from capsule c's segment (its axis).
double point_segment_distance_m(const Eigen::Vector3d& x, const Capsule& c) {
  return (x - closest_point_on_segment(x, c)).norm();
}

// For each robot: how far the start of its second moving capsule (link 2 at joint 2's origin, or
// the tool of a one-joint chain) can move as joint 1 turns, twice its distance from joint 1's axis
// (0 for the IRB 120, whose joint 2 is on that axis); +inf when joint 1 is prismatic or there is no
// second moving capsule. `caps` are the cell's capsules at q = 0.
std::vector<double> link2_start_travel_m(const Cell& cell, const std::vector<Capsule>& caps) {
  std::vector<double> out;
  for (const CellRobot& robot : cell.robots()) {
    const SerialChain& chain = robot.model.chain();
    const std::size_t moving = chain.num_joints() + (robot.model.capsule_spec().tool ? 1 : 0);
    if (moving < 2 || chain.joints()[0].type == JointType::prismatic) {
      out.push_back(std::numeric_limits<double>::infinity());
      continue;
    }
    FkResult fk = chain.make_result();
    chain.forward(std::vector<double>(chain.num_joints(), 0.0), robot.X_WB, fk);
    const Eigen::Vector3d off = caps[robot.first_component + 1].p0_W - fk.p_RJ[0];
    out.push_back(2.0 * (off - off.dot(fk.axis_R[0]) * fk.axis_R[0]).norm());
  }
  return out;
}

}  // namespace

std::vector<PairIndex> all_pairs(std::size_t n) {
  std::vector<PairIndex> out;
  out.reserve(n * (n - 1) / 2);
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t b = a + 1; b < n; ++b) {
      out.push_back({static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b)});
    }
  }
  return out;
}

std::vector<PairIndex> without_adjacent(const Cell& cell, std::span<const PairIndex> pairs) {
  std::vector<PairIndex> out;
  for (const PairIndex& p : pairs) {
    if (!cell.adjacent(p.a, p.b)) out.push_back(p);
  }
  return out;
}

std::vector<PairIndex> without_always_overlapping(const Cell& cell_in,
                                                 std::span<const PairIndex> pairs) {
  const Cell& cell = cell_in;
  std::vector<Capsule> caps = cell.make_capsule_buffer();
  CellState state = cell.make_state();
  cell.capsules_W(std::vector<double>(cell.num_joints(), 0.0), state, caps);  // lengths are rigid
  const std::vector<double> link2_travel_m = link2_start_travel_m(cell, caps);
  std::vector<PairIndex> out;
  for (const PairIndex& p : pairs) {
    const std::size_t r = cell.robot_of(p.a);
    bool always = false;
    if (r == cell.robot_of(p.b)) {
      const CellRobot& robot = cell.robots()[r];
      const std::size_t moving =
          robot.model.chain().num_joints() + (robot.model.capsule_spec().tool ? 1 : 0);
      std::size_t i = p.a - robot.first_component, j = p.b - robot.first_component;
      if (i > j) std::swap(i, j);
      const Capsule* c = caps.data() + robot.first_component;
      const auto& joints = robot.model.chain().joints();
      // Capsules [from, to) keep their q = 0 lengths in every configuration: none of them spans a
      // prismatic joint (capsule k starts at joint k; the tool, past the last joint, is rigid).
      const auto rigid = [&](std::size_t from, std::size_t to) {
        for (std::size_t k = from; k < to && k < joints.size(); ++k) {
          if (joints[k].type == JointType::prismatic) return false;
        }
        return true;
      };
      if (i < moving && j < moving) {
        double gap_m = 0.0;  // the end of capsule i is at most this far from the start of capsule j
        for (std::size_t k = i + 1; k < j; ++k) gap_m += length_m(c[k]);
        always = rigid(i + 1, j) && gap_m < c[i].radius_m + c[j].radius_m;
      } else if (robot.model.capsule_spec().base && i < moving && j == moving) {
        // The static base capsule and moving capsule i. Link 1 starts at joint 1's origin, fixed to
        // the base; link 2 starts on a circle about joint 1's axis (a point, for the IRB 120), at
        // most link2_travel_m from where it is at q = 0. So the start of capsule i is at most the
        // base capsule's distance from one of those starts plus the lengths in between: the IRB
        // 120's foot always overlaps links 2 and 3, which start 0 and 0.27 m from its top, within
        // its radius plus theirs.
        const double inf = std::numeric_limits<double>::infinity();
        double gap_m = rigid(0, i) ? point_segment_distance_m(c[0].p0_W, c[j]) : inf;
        for (std::size_t k = 0; k < i && gap_m < inf; ++k) gap_m += length_m(c[k]);
        if (i >= 1 && link2_travel_m[r] < inf && rigid(1, i)) {
          double from_link2_m = point_segment_distance_m(c[1].p0_W, c[j]) + link2_travel_m[r];
          for (std::size_t k = 1; k < i; ++k) from_link2_m += length_m(c[k]);
          gap_m = std::min(gap_m, from_link2_m);
        }
        always = gap_m < c[i].radius_m + c[j].radius_m;
      }
    }
    if (!always) out.push_back(p);
  }
  return out;
}

std::vector<Capsule> reach_bounds(const Cell& cell) {
  std::vector<Capsule> out;
  for (const CellRobot& robot : cell.robots()) {
    for (Capsule c : robot_reach_bounds_B(robot.model)) {
      c.p0_W = robot.X_WB * c.p0_W;
      c.p1_W = robot.X_WB * c.p1_W;
      out.push_back(c);
    }
  }
  return out;
}

std::vector<PairIndex> without_unreachable(const Cell& cell, std::span<const PairIndex> pairs,
                                           double margin_m) {
  const std::vector<Capsule> bounds = reach_bounds(cell);
  std::vector<PairIndex> out;
  for (const PairIndex& p : pairs) {
    const Capsule& a = bounds[p.a];
    const Capsule& b = bounds[p.b];
    const double gap_m =
        segment_distance(a.p0_W, a.p1_W, b.p0_W, b.p1_W) - a.radius_m - b.radius_m - kSlack_m;
    if (cell.robot_of(p.a) == cell.robot_of(p.b) || !(gap_m > margin_m)) out.push_back(p);
  }
  return out;
}

std::vector<PairIndex> without_never_close(const Cell& cell, std::span<const PairIndex> pairs,
                                           DistanceBackend& backend, std::size_t samples,
                                           double margin_m, const JointSampler& sample_q,
                                           std::vector<double>* min_distance_m) {
  std::vector<double> closest(pairs.size(), std::numeric_limits<double>::infinity());
  // The samples in configuration batches, drawn in order: the same configurations as one by one.
  ConfigurationBatch batch(cell, std::vector<PairIndex>(pairs.begin(), pairs.end()));
  const std::size_t n = cell.num_joints();
  std::vector<double> q(batch.max_configurations() * n, 0.0);
  std::vector<double> distance_m(batch.max_configurations() * pairs.size());
  for (std::size_t first = 0; first < samples; first += batch.max_configurations()) {
    const std::size_t count = std::min(batch.max_configurations(), samples - first);
    for (std::size_t c = 0; c < count; ++c) sample_q(std::span<double>(q).subspan(c * n, n));
    batch.set_configurations(std::span<const double>(q).first(count * n));
    const std::span<double> d = std::span<double>(distance_m).first(count * pairs.size());
    batch.signed_distances(backend, d);
    for (std::size_t c = 0; c < count; ++c) {
      for (std::size_t i = 0; i < pairs.size(); ++i) {
        // A distance the backend could not give (NaN) keeps the pair: unknown is never "far".
        const double v = d[c * pairs.size() + i];
        closest[i] = std::min(closest[i], std::isfinite(v) ? v : -std::numeric_limits<double>::infinity());
      }
    }
  }
  std::vector<PairIndex> out;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (!(closest[i] > margin_m)) out.push_back(pairs[i]);
  }
  if (min_distance_m != nullptr) *min_distance_m = std::move(closest);
  return out;
}

void write_candidate_pairs(std::ostream& out, const Cell& cell, std::span<const PairIndex> pairs,
                           const std::vector<std::string>& comment_lines) {
  for (const std::string& c : comment_lines) out << "# " << c << '\n';
  out << "a,b\n";
  for (const PairIndex& p : pairs) {
    out << cell.component_names()[p.a] << ',' << cell.component_names()[p.b] << '\n';
  }
}

namespace {

std::vector<PairIndex> read_candidates(CsvReader& reader,
                                       std::span<const std::string> component_names) {
  const std::string& source = reader.source();
  std::vector<PairIndex> out;
  bool have_header = false;
  while (reader.next()) {
    const long line_no = reader.line();
    const std::string_view line = reader.text();
    const auto& fields = reader.fields();
    if (!have_header) {
      if (fields.size() != 2 || fields[0] != "a" || fields[1] != "b") {
        throw InputError(source, line_no, "header", "expected 'a,b', got " + quoted_excerpt(line));
      }
      have_header = true;
      continue;
    }
    if (fields.size() != 2) {
      throw InputError(source, line_no, "", "expected 2 columns (a,b), got " +
                                                std::to_string(fields.size()));
    }
    std::uint32_t idx[2] = {0, 0};
    for (std::size_t c = 0; c < 2; ++c) {
      const std::string_view name = fields[c];
      const auto it = std::find(component_names.begin(), component_names.end(), name);
      if (it == component_names.end()) {
        std::string names;
        for (const std::string& n : component_names) names.append(names.empty() ? "" : ", ").append(n);
        throw InputError(source, line_no, std::string(field_name(c)),
                         "unknown component " + quoted_excerpt(name) + " (components: " + names + ")");
      }
      idx[c] = static_cast<std::uint32_t>(it - component_names.begin());
    }
    if (idx[0] == idx[1]) {
      throw InputError(source, line_no, "b", "a component cannot pair with itself");
    }
    const PairIndex p{std::min(idx[0], idx[1]), std::max(idx[0], idx[1])};
    if (std::find(out.begin(), out.end(), p) != out.end()) {
      throw InputError(source, line_no, "b", "duplicate pair");
    }
    out.push_back(p);
  }
  if (!have_header) throw InputError(source, reader.line(), "header", "missing header 'a,b'");
  return out;
}

}  // namespace

std::vector<PairIndex> read_candidate_pairs(const std::string& path,
                                            std::span<const std::string> component_names) {
  CsvReader reader(path, true);
  return read_candidates(reader, component_names);
}

std::vector<PairIndex> read_candidate_pairs(std::istream& in, const std::string& source,
                                            std::span<const std::string> component_names) {
  CsvReader reader(in, source, true);
  return read_candidates(reader, component_names);
}

std::vector<PairIndex> conservative_candidates(const Cell& cell, double reach_margin_m) {
  const auto all = all_pairs(cell.num_components());
  const auto apart = without_always_overlapping(cell, without_adjacent(cell, all));
  return without_unreachable(cell, apart, reach_margin_m);
}

std::vector<PairIndex> load_candidates(const Cell& cell, const std::string& path,
                                       double reach_margin_m) {
  if (!path.empty()) return read_candidate_pairs(path, cell.component_names());
  return conservative_candidates(cell, reach_margin_m);
}

namespace {
// Pairs of two robots are never adjacent and never always overlapping (those are one robot's):
// the reach stage alone says which of them can meet.
std::vector<PairIndex> reachable_inter_robot_pairs(const Cell& cell, double margin_m = 0.0) {
  return without_unreachable(cell, inter_robot_pairs(cell, all_pairs(cell.num_components())),
                             margin_m);
}
}  // namespace

std::optional<std::pair<std::size_t, std::size_t>> unwatched_robot_pair(
    const Cell& cell, std::span<const PairIndex> pairs) {
  const std::size_t n = cell.robots().size();
  if (n < 2) return std::nullopt;
  std::vector<char> watched(n * n, 0);
  const auto key = [&](const PairIndex& p) {
    const std::size_t ra = cell.robot_of(p.a), rb = cell.robot_of(p.b);
    return std::min(ra, rb) * n + std::max(ra, rb);
  };
  for (const PairIndex& p : inter_robot_pairs(cell, pairs)) watched[key(p)] = 1;
  std::size_t first = n * n;  // the smallest unwatched key: robot pairs in order
  for (const PairIndex& p : reachable_inter_robot_pairs(cell)) {
    if (!watched[key(p)]) first = std::min(first, key(p));
  }
  if (first == n * n) return std::nullopt;
  return std::make_pair(first / n, first % n);
}

std::vector<PairIndex> unwatched_reachable_pairs(const Cell& cell,
                                                 std::span<const PairIndex> pairs,
                                                 double margin_m) {
  const auto less = [](const PairIndex& x, const PairIndex& y) {
    return x.a != y.a ? x.a < y.a : x.b < y.b;
  };
  std::vector<PairIndex> watched(pairs.begin(), pairs.end());
  for (PairIndex& p : watched) {
    if (p.a > p.b) std::swap(p.a, p.b);
  }
  std::sort(watched.begin(), watched.end(), less);
  // In all_pairs' order (a < b, sorted), which the filters keep.
  const std::vector<PairIndex> reachable = reachable_inter_robot_pairs(cell, margin_m);
  std::vector<PairIndex> out;
  std::set_difference(reachable.begin(), reachable.end(), watched.begin(), watched.end(),
                      std::back_inserter(out), less);
  return out;
}

std::string unwatched_pairs_note(const Cell& cell, std::span<const PairIndex> pairs,
                                 const std::string& source, double safety_m,
                                 const std::string& remedy) {
  const std::vector<PairIndex> left_out = unwatched_reachable_pairs(cell, pairs, safety_m);
  if (left_out.empty()) return {};
  const std::string count = std::to_string(left_out.size()) + " pair" +
                            (left_out.size() == 1 ? "" : "s") + " of two robots whose reach bounds ";
  const std::string first = " (the first: " + cell.pair_name(left_out.front()) + ")";
  const auto closing = [&](const char* by_default) {
    return " (" + (remedy.empty() ? std::string(by_default) : remedy) + ")";
  };
  if (safety_m > 0.0) {
    return source + " leaves out " + count + "come within the safety reserve S = " +
           limit_number_text(safety_m) + " m" + first +
           ": they are not watched, so eq. (3) keeps no S for them" +
           closing("the default candidates, pruned at the reach margin S, keep them");
  }
  return source + " leaves out " + count + "meet" + first + ": they are not watched" +
         closing("replay and evaluate judge a contact on one missed; the cell's default "
                 "candidates, capwatch candidates without --samples, keep them");
}

std::vector<PairIndex> inter_robot_pairs(const Cell& cell, std::span<const PairIndex> pairs) {
  std::vector<PairIndex> out;
  for (const PairIndex& p : pairs) {
    if (cell.robot_of(p.a) != cell.robot_of(p.b)) out.push_back(p);
  }
  return out;
}

std::vector<PairIndex> judged_pairs(const Cell& cell, std::span<const PairIndex> watched) {
  std::vector<PairIndex> out =
      without_unreachable(cell, inter_robot_pairs(cell, all_pairs(cell.num_components())), 0.0);
  out.insert(out.end(), watched.begin(), watched.end());
  const auto key = [](const PairIndex& p) { return std::pair{std::min(p.a, p.b), std::max(p.a, p.b)}; };
  std::sort(out.begin(), out.end(), [&](const PairIndex& x, const PairIndex& y) { return key(x) < key(y); });
  out.erase(std::unique(out.begin(), out.end(),
                        [&](const PairIndex& x, const PairIndex& y) { return key(x) == key(y); }),
            out.end());
  return out;
}

}  // namespace capwatch::kinematics
