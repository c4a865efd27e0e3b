#include "capwatch/core/pair_sets.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/rng.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace capwatch {

Eigen::Vector3d Rng::unit_vector() {
  while (true) {
    const Eigen::Vector3d v = in_cube(1.0);
    const double n = v.norm();
    if (n > 1e-3 && n <= 1.0) return v / n;  // rejection sampling in the unit ball
  }
}

namespace {

Eigen::Vector3d any_perpendicular(const Eigen::Vector3d& d, Rng& rng) {
  while (true) {
    const Eigen::Vector3d p = d.cross(rng.unit_vector());
    if (p.norm() > 1e-3) return p.normalized();
  }
}

Capsule capsule(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r) {
  Capsule c;
  c.p0_W = p0;
  c.p1_W = p1;
  c.radius_m = r;
  return c;
}

}  // namespace

std::vector<CapsulePair> random_pairs(std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<CapsulePair> out(n);
  for (auto& p : out) {
    p.a = capsule(rng.in_cube(1.0), rng.in_cube(1.0), rng.uniform(0.0, 0.2));
    p.b = capsule(rng.in_cube(1.0), rng.in_cube(1.0), rng.uniform(0.0, 0.2));
  }
  return out;
}

std::vector<CapsulePair> near_parallel_pairs(std::size_t n, std::uint64_t seed,
                                             double min_angle_rad) {
  Rng rng(seed);
  std::vector<CapsulePair> out(n);
  const double lo = std::log10(min_angle_rad);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d a0 = rng.in_cube(1.0);
    const Eigen::Vector3d da = rng.unit_vector() * rng.uniform(0.05, 2.0);
    const double angle = std::pow(10.0, rng.uniform(lo, -2.0));
    const Eigen::Vector3d axis = any_perpendicular(da, rng);
    const Eigen::AngleAxisd rot(angle, axis);
    // Pivot somewhere along a (or beyond it), then rotate a copy of a about it.
    const Eigen::Vector3d pivot = a0 + rng.uniform(-0.5, 1.5) * da;
    Eigen::Vector3d b0 = pivot + rot * (a0 - pivot);
    Eigen::Vector3d b1 = pivot + rot * (a0 + da - pivot);
    // Slide along and shift across: overlapping, gapped and offset configurations.
    const Eigen::Vector3d slide = rng.uniform(-1.2, 1.2) * da;
    const double kind = rng.uniform();
    Eigen::Vector3d shift = Eigen::Vector3d::Zero();
    if (kind < 0.4) shift = any_perpendicular(da, rng) * rng.uniform(0.0, 0.1);
    b0 += slide + shift;
    b1 += slide + shift;
    if (rng.uniform() < 0.5) std::swap(b0, b1);  // anti-parallel
    if (rng.uniform() < 0.05) {                  // exactly (anti-)parallel copy
      b0 = a0 + shift;
      b1 = a0 + da + shift;
    }
    out[i].a = capsule(a0, a0 + da, rng.uniform(0.0, 0.1));
    out[i].b = capsule(b0, b1, rng.uniform(0.0, 0.1));
  }
  return out;
}

std::vector<CapsulePair> crossing_pairs(std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<CapsulePair> out(n);
  for (auto& p : out) {
    const Eigen::Vector3d x = rng.in_cube(1.0);
    const Eigen::Vector3d da = rng.unit_vector() * rng.uniform(0.05, 2.0);
    const Eigen::Vector3d db = rng.unit_vector() * rng.uniform(0.05, 2.0);
    const double s = rng.uniform(0.01, 0.99), t = rng.uniform(0.01, 0.99);
    p.a = capsule(x - s * da, x + (1.0 - s) * da, rng.uniform(0.0, 0.1));
    p.b = capsule(x - t * db, x + (1.0 - t) * db, rng.uniform(0.0, 0.1));
  }
  return out;
}

std::vector<CapsulePair> touching_pairs(std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<CapsulePair> out(n);
  for (auto& p : out) {
    const Eigen::Vector3d a0 = rng.in_cube(1.0);
    const Eigen::Vector3d da = rng.unit_vector() * rng.uniform(0.1, 2.0);
    const Eigen::Vector3d normal = any_perpendicular(da, rng);
    const double gap = rng.uniform(0.01, 0.3);
    // Closest point on a: interior or an endpoint; b starts there, offset along the normal, and runs
    // perpendicular to both the normal and (for an interior point) the axis of a.
    const double s = rng.uniform() < 0.5 ? rng.uniform(0.1, 0.9) : (rng.uniform() < 0.5 ? 0.0 : 1.0);
    const Eigen::Vector3d foot = a0 + s * da;
    Eigen::Vector3d dir = normal.cross(da).normalized();
    if (s == 0.0 || s == 1.0) dir = normal.cross(any_perpendicular(normal, rng)).normalized();
    const Eigen::Vector3d b_mid = foot + gap * normal;
    const double half = rng.uniform(0.05, 1.0);
    const double ra = rng.uniform(0.0, gap);
    p.a = capsule(a0, a0 + da, ra);
    p.b = capsule(b_mid - half * dir, b_mid + half * dir, gap - ra);
  }
  return out;
}

std::vector<CapsulePair> zero_length_pairs(std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<CapsulePair> out(n);
  for (auto& p : out) {
    auto tiny = [&](const Eigen::Vector3d& at) {
      const double len = rng.uniform() < 0.3 ? 0.0 : std::pow(10.0, rng.uniform(-15.0, -6.0));
      return capsule(at, at + len * rng.unit_vector(), rng.uniform(0.0, 0.2));
    };
    p.a = tiny(rng.in_cube(1.0));
    p.b = rng.uniform() < 0.5 ? tiny(rng.in_cube(1.0))
                              : capsule(rng.in_cube(1.0), rng.in_cube(1.0), rng.uniform(0.0, 0.2));
    if (rng.uniform() < 0.5) std::swap(p.a, p.b);
  }
  return out;
}

std::vector<CapsulePair> far_pairs(std::size_t n, std::uint64_t seed, double offset_m) {
  std::vector<CapsulePair> out = random_pairs(n, seed);
  Rng rng(seed ^ 0x9e3779b97f4a7c15ULL);
  for (auto& p : out) {
    const Eigen::Vector3d off = rng.unit_vector() * offset_m;
    for (Capsule* c : {&p.a, &p.b}) {
      c->p0_W += off;
      c->p1_W += off;
    }
  }
  return out;
}

std::vector<CapsulePair> overlapping_pairs(std::size_t n, std::uint64_t seed) {
  std::vector<CapsulePair> out = touching_pairs(n, seed);
  Rng rng(seed ^ 0x5bd1e995ULL);
  for (auto& p : out) {
    // Grow both radii: the overlap depth is the growth, at most the smaller original distance scale.
    const double grow = rng.uniform(0.001, 0.05);
    p.a.radius_m += grow;
    p.b.radius_m += grow;
  }
  return out;
}

const std::vector<std::string>& pair_set_names() {
  static const std::vector<std::string> names{"random", "near_parallel", "crossing", "touching",
                                              "zero_length", "far", "overlapping"};
  return names;
}

std::vector<CapsulePair> pair_set(const std::string& name, std::size_t n, std::uint64_t seed) {
  if (name == "random") return random_pairs(n, seed);
  if (name == "near_parallel") return near_parallel_pairs(n, seed);
  if (name == "crossing") return crossing_pairs(n, seed);
  if (name == "touching") return touching_pairs(n, seed);
  if (name == "zero_length") return zero_length_pairs(n, seed);
  if (name == "far") return far_pairs(n, seed);
  if (name == "overlapping") return overlapping_pairs(n, seed);
  check_pair_set_name(name, "pair set");
  throw std::logic_error("pair_set: '" + name + "' is listed but has no generator");
}

void check_pair_set_name(const std::string& name, const std::string& field) {
  const std::vector<std::string>& names = pair_set_names();
  if (std::find(names.begin(), names.end(), name) != names.end()) return;
  std::string known;
  for (const auto& k : names) known += (known.empty() ? "" : ", ") + k;
  throw InputError(field, "unknown pair set " + quoted_excerpt(name) + " (known: " + known + ")");
}

}  // namespace capwatch
