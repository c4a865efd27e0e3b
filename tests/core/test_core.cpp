// core: value types, status names, the registry and strict parsing.
#include "capwatch/core/backend.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/frames.hpp"
#include "capwatch/core/io/pairs_csv.hpp"
#include "capwatch/core/limits.hpp"
#include "capwatch/core/pair_sets.hpp"
#include "capwatch/core/parse.hpp"
#include "capwatch/core/registry.hpp"
#include "capwatch/core/rng.hpp"

#include <Eigen/LU>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <iterator>
#include <set>
#include <limits>
#include <sstream>

namespace capwatch {
namespace {

Capsule make(double x0, double y0, double z0, double x1, double y1, double z1, double r) {
  Capsule c;
  c.p0_W = {x0, y0, z0};
  c.p1_W = {x1, y1, z1};
  c.radius_m = r;
  return c;
}

// A backend with a fixed answer, to test the interface's default methods.
class FixedBackend final : public DistanceBackend {
 public:
  explicit FixedBackend(DistanceResult r) : r_(r) {}
  std::string_view name() const override { return "fixed"; }
  BackendCapabilities capabilities() const override { return {}; }
  std::unique_ptr<DistanceBackend> clone() const override {
    return std::make_unique<FixedBackend>(r_);
  }
  int calls = 0;

 protected:
  DistanceResult do_distance(const Capsule&, const Capsule&) override {
    ++calls;
    return r_;
  }

 private:
  DistanceResult r_;
};

TEST(DistanceResult, DefaultIsFailedAndNaN) {
  // A default result must never look like an answer.
  const DistanceResult r;
  EXPECT_EQ(r.status, Status::failed);
  EXPECT_TRUE(std::isnan(r.distance_m));
  EXPECT_TRUE(std::isnan(r.axis_distance_m));
  EXPECT_TRUE(r.point_a_W.array().isNaN().all());
  EXPECT_EQ(r.case_id, 0);
}

TEST(DistanceResult, MakeResultKeepsTheSignConvention) {
  // distance == axis_distance - ra - rb, negative on overlap.
  const DistanceResult r = make_result({0, 0, 0}, {0, 0, 1}, 0.3, 0.9);
  EXPECT_EQ(r.status, Status::ok);
  EXPECT_DOUBLE_EQ(r.axis_distance_m, 1.0);
  EXPECT_DOUBLE_EQ(r.distance_m, 1.0 - 0.3 - 0.9);
}

TEST(DistanceResult, SignedResultKeepsTheConventionAndRejectsNonFinite) {
  // A library's signed distance (negative on overlap) and witness points; NaN anywhere -> failed.
  const DistanceResult r = make_signed_result(-0.1, {0, 0, 0}, {0, 0, 0.2}, 0.15, 0.15);
  EXPECT_EQ(r.status, Status::ok);
  EXPECT_DOUBLE_EQ(r.axis_distance_m, 0.2);
  const DistanceResult bad = make_signed_result(0.5, {0, std::nan(""), 0}, {0, 0, 1}, 0.1, 0.1);
  EXPECT_EQ(bad.status, Status::failed);
  EXPECT_TRUE(std::isnan(bad.distance_m));
}

TEST(Status, NamesRoundTrip) {
  for (Status s : {Status::ok, Status::ill_conditioned, Status::parallel, Status::degenerate,
                   Status::unsupported, Status::failed}) {
    const auto back = status_from_string(to_string(s));
    ASSERT_TRUE(back.has_value());
    EXPECT_EQ(*back, s);
  }
  EXPECT_FALSE(status_from_string("fine").has_value());
}

TEST(Capsule, ValidityRejectsNonFiniteAndNegativeRadius) {
  EXPECT_TRUE(is_valid(make(0, 0, 0, 0, 0, 0, 0)));  // a zero-radius point is valid
  EXPECT_FALSE(is_valid(make(0, 0, 0, 1, 0, 0, -1e-9)));
  EXPECT_FALSE(is_valid(make(std::nan(""), 0, 0, 1, 0, 0, 0.1)));
  EXPECT_FALSE(is_valid(make(0, 0, 0, 1, std::numeric_limits<double>::infinity(), 0, 0.1)));
  EXPECT_FALSE(is_valid(make(0, 0, 0, 1, 0, 0, std::numeric_limits<double>::infinity())));
}

TEST(Capsule, ValidityTestsEachOfTheSevenValuesWhereverItIs) {
  // is_valid compares the values in pairs (x86) or one at a time; either way each of the seven
  // values, in its own position, must decide as the one-value definitions of the domain do, for
  // values on both sides of every edge and those that fail every comparison.
  const double c = kMaxCoordinate_m, inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double probes[] = {0.0, -0.0, 4.9e-324, -4.9e-324, -1e-9, 0.5, c, -c,
                           std::nextafter(c, inf), std::nextafter(-c, -inf), 1e308, -1e308,
                           inf, -inf, nan, -nan};
  for (int position = 0; position < 7; ++position) {
    for (double probe : probes) {
      double v[7] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.05};
      v[position] = probe;
      const bool expected = position < 6 ? coordinate_in_domain(probe) : radius_in_domain(probe);
      EXPECT_EQ(is_valid(make(v[0], v[1], v[2], v[3], v[4], v[5], v[6])), expected)
          << "value " << position << " = " << probe;
    }
  }
}

TEST(Capsule, DomainIncludesItsEdgesAndNothingBeyond) {
  // The domain is closed: +-kMaxCoordinate_m and kMaxRadius_m are valid, the next double is not,
  // for every one of the seven values of a capsule.
  const double c = kMaxCoordinate_m;
  const double above = std::nextafter(c, 2 * c);
  EXPECT_TRUE(is_valid(make(c, -c, c, -c, c, -c, kMaxRadius_m)));
  for (int i = 0; i < 6; ++i) {
    double v[6] = {0, 0, 0, 1, 0, 0};
    v[i] = (i % 2 == 0) ? above : -above;
    EXPECT_FALSE(is_valid(make(v[0], v[1], v[2], v[3], v[4], v[5], 0.1))) << "value " << i;
  }
  EXPECT_FALSE(is_valid(make(0, 0, 0, 1, 0, 0, std::nextafter(kMaxRadius_m, 2 * kMaxRadius_m))));
  EXPECT_FALSE(is_valid(make(1e308, 0, 0, -1e308, 0, 0, 0)));
  EXPECT_TRUE(is_valid(make(1e-300, 0, 0, 4.9e-324, 0, 0, 1e-300)));  // tiny values are inside
  // The messages name the value and the limit.
  EXPECT_EQ(coordinate_domain_error(c), "");
  EXPECT_EQ(coordinate_domain_error(-2e6), "coordinate -2000000 is outside [-1000000, 1000000] m");
  EXPECT_EQ(radius_domain_error(2e6), "radius 2000000 is outside [0, 1000000] m");
  EXPECT_EQ(radius_domain_error(-1), "radius -1 is negative");
  EXPECT_NE(coordinate_domain_error(std::nan("")), "");
  // No two points of the domain are farther apart than kMaxAxisDistance_m.
  EXPECT_GE(kMaxAxisDistance_m, 2.0 * std::sqrt(3.0) * kMaxCoordinate_m);
}

// check_result on a capsule pair with known geometry: two points 1 m apart on the x axis.
struct CheckCase {
  Capsule a = make(0, 0, 0, 0, 0, 0, 0.25);
  Capsule b = make(1, 0, 0, 1, 0, 0, 0.25);
  BackendCapabilities caps;
  DistanceResult good = make_result({0, 0, 0}, {1, 0, 0}, 0.25, 0.25);
  Status check(const DistanceResult& r) const { return check_result(a, b, caps, r).status; }
};

TEST(CheckResult, KeepsAConsistentAnswer) {
  // A correct answer passes unchanged.
  const CheckCase k;
  const DistanceResult r = check_result(k.a, k.b, k.caps, k.good);
  EXPECT_EQ(r.status, Status::ok);
  EXPECT_EQ(r.distance_m, 0.5);
  EXPECT_EQ(r.point_b_W, Eigen::Vector3d(1, 0, 0));
}

TEST(CheckResult, FailsNonFiniteOutOfRangeAndInconsistentAnswers) {
  // Each broken field alone turns ok into failed with every number NaN.
  const CheckCase k;
  const double inf = std::numeric_limits<double>::infinity();
  auto with = [&](auto edit) {
    DistanceResult r = k.good;
    edit(r);
    return r;
  };
  EXPECT_EQ(k.check(with([&](DistanceResult& r) { r.distance_m = inf; })), Status::failed);
  EXPECT_EQ(k.check(with([&](DistanceResult& r) { r.distance_m = std::nan(""); })), Status::failed);
  EXPECT_EQ(k.check(with([&](DistanceResult& r) { r.distance_m = 1.797e308; })), Status::failed);
  EXPECT_EQ(k.check(with([&](DistanceResult& r) { r.distance_m = -0.6; })), Status::failed);
  EXPECT_EQ(k.check(with([&](DistanceResult& r) { r.axis_distance_m = inf; })), Status::failed);
  EXPECT_EQ(k.check(with([&](DistanceResult& r) { r.axis_distance_m = 1.1; })), Status::failed);
  EXPECT_EQ(k.check(with([&](DistanceResult& r) { r.point_a_W.x() = std::nan(""); })),
            Status::failed);
  // Witness points closer than the reported distance: the distance is an over-estimate.
  EXPECT_EQ(k.check(with([&](DistanceResult& r) { r.point_b_W.x() = 0.5; })), Status::failed);
  // Witness points farther apart are only inaccurate witnesses: kept.
  EXPECT_EQ(k.check(with([&](DistanceResult& r) { r.point_b_W.y() = 0.1; })), Status::ok);
  const DistanceResult failed = check_result(k.a, k.b, k.caps, with([&](DistanceResult& r) {
    r.distance_m = inf;
  }));
  EXPECT_TRUE(std::isnan(failed.distance_m));
  EXPECT_TRUE(failed.point_a_W.array().isNaN().all());
}

TEST(CheckResult, FailsAnswersOutsideTheSegmentBounds) {
  // A segment distance must lie between the bounding-sphere lower bound and the closest endpoint
  // pair; a consistent answer (points apart by the axis distance) outside them is still failed.
  CheckCase k;
  k.a = make(0, 0, 0, 1, 0, 0, 0.25);  // a and b: parallel unit segments 1 m apart
  k.b = make(0, 1, 0, 1, 1, 0, 0.25);
  EXPECT_EQ(k.check(make_result({0.5, 0, 0}, {0.5, 1, 0}, 0.25, 0.25)), Status::ok);
  // Too far: 2 m, above every endpoint pair (a made-up witness pair off the segments).
  EXPECT_EQ(k.check(make_result({0, -1, 0}, {0, 1, 0}, 0.25, 0.25)), Status::failed);
  // Too close: the bounding spheres (radius 0.5 each, centres 1 m apart) allow at least 0.
  k.a = make(0, 0, 0, 0.2, 0, 0, 0.25);
  k.b = make(0, 1, 0, 0.2, 1, 0, 0.25);
  EXPECT_EQ(k.check(make_result({0, 0, 0}, {0, 0.5, 0}, 0.25, 0.25)), Status::failed);
  // The paper solver's answers are not segment distances: only domain and consistency apply.
  k.caps.segment_distance = false;
  EXPECT_EQ(k.check(make_result({0, 0, 0}, {0, 0.5, 0}, 0.25, 0.25)), Status::ok);
}

TEST(CheckResult, BackendWithoutWitnessPointsNeedsNone) {
  // libccd's kind: a depth only (points NaN) passes; its axis distance must still agree.
  CheckCase k;
  k.caps.witness_points = false;
  k.b = make(0.25, 0, 0, 0.25, 0, 0, 0.25);  // 0.25 m apart: overlap by 0.25 m
  DistanceResult r;
  r.status = Status::ok;
  r.distance_m = -0.25;
  r.axis_distance_m = 0.25;
  EXPECT_EQ(k.check(r), Status::ok);
  r.axis_distance_m = 0.3;
  EXPECT_EQ(k.check(r), Status::failed);
}

TEST(CheckResult, NonOkKeepsItsStatusAndDiagnosticsButNoNumbers) {
  // A skip is not turned into an answer, and a number left in it is cleared.
  const CheckCase k;
  DistanceResult r = k.good;
  r.status = Status::ill_conditioned;
  r.condition = 1e9;
  const DistanceResult c = check_result(k.a, k.b, k.caps, r);
  EXPECT_EQ(c.status, Status::ill_conditioned);
  EXPECT_EQ(c.condition, 1e9);
  EXPECT_TRUE(std::isnan(c.distance_m));
  EXPECT_TRUE(c.point_a_W.array().isNaN().all());
}

// check_result's contract as backend.hpp states it, written out independently (the full
// comparisons with the bounding-box tolerance): whether an ok answer with distance d, axis distance
// axis and, if given, points pa, pb passes.
bool contract_passes(const Capsule& a, const Capsule& b, double check_tolerance, double d,
                     double axis, const Eigen::Vector3d* pa, const Eigen::Vector3d* pb) {
  const Eigen::Vector3d lo = a.p0_W.cwiseMin(a.p1_W).cwiseMin(b.p0_W).cwiseMin(b.p1_W);
  const Eigen::Vector3d hi = a.p0_W.cwiseMax(a.p1_W).cwiseMax(b.p0_W).cwiseMax(b.p1_W);
  const double tol =
      check_tolerance * std::max({1.0, (hi - lo).maxCoeff(), a.radius_m, b.radius_m}) +
      1e-12 * std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff());
  const double radii = a.radius_m + b.radius_m;
  if (!(d >= -radii - tol && d <= kMaxAxisDistance_m)) return false;
  if (!(axis >= -tol && axis <= kMaxAxisDistance_m)) return false;
  if (!(std::abs(d - (axis - radii)) <= tol)) return false;
  if (pa != nullptr && axis - tol > (*pa - *pb).norm()) return false;
  const double ub = std::sqrt(std::min({(a.p0_W - b.p0_W).squaredNorm(),
                                        (a.p0_W - b.p1_W).squaredNorm(),
                                        (a.p1_W - b.p0_W).squaredNorm(),
                                        (a.p1_W - b.p1_W).squaredNorm()}));
  const double lb = (0.5 * (a.p0_W + a.p1_W) - 0.5 * (b.p0_W + b.p1_W)).norm() -
                    0.5 * (length_m(a) + length_m(b));
  return d + radii - tol <= ub && d + radii >= lb - tol;
}

// A backend whose answers are set by the test, through every entry point.
class ScriptedBackend final : public DistanceBackend {
 public:
  explicit ScriptedBackend(double check_tolerance) : check_tolerance_(check_tolerance) {}
  std::string_view name() const override { return "scripted"; }
  BackendCapabilities capabilities() const override {
    BackendCapabilities c;
    c.check_tolerance = check_tolerance_;
    return c;
  }
  std::unique_ptr<DistanceBackend> clone() const override {
    return std::make_unique<ScriptedBackend>(*this);
  }
  std::vector<double> distance_m;
  std::vector<Eigen::Vector3d> point_a_W, point_b_W;
  DistanceResult answer;  ///< what do_distance answers

 protected:
  DistanceResult do_distance(const Capsule&, const Capsule&) override { return answer; }
  void do_signed_distance_batch(const CapsuleBuffer&, std::span<const PairIndex> pairs,
                                std::span<double> d) override {
    for (std::size_t i = 0; i < pairs.size(); ++i) d[i] = distance_m[i];
  }
  void do_closest_points_batch(const CapsuleBuffer&, std::span<const PairIndex> pairs,
                               std::span<double> d, std::span<Eigen::Vector3d> pa,
                               std::span<Eigen::Vector3d> pb) override {
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      d[i] = distance_m[i];
      pa[i] = point_a_W[i];
      pb[i] = point_b_W[i];
    }
  }

 private:
  double check_tolerance_;
};

TEST(CheckResult, TheFastTestsDecideExactlyAsTheWrittenContract) {
  // Proves that the cheap checks (the fast test of check_result and of distance(), and the
  // vectorised check of the lean batches, which fall back to the full comparisons for what they do
  // not pass) accept and reject exactly what the contract in backend.hpp says: answers 0.5 and 1.5
  // tolerances beyond and inside each bound (the endpoint pairs, the bounding spheres, zero axis
  // distance, the witness points' distance), for pairs near the origin, 3e5 m away, with large
  // radii and 2e4 times larger, and for tolerances above and below the fast tests' minimum. Every pair is also answered through
  // distance() and check_signed_distance; all five must agree with the contract on every answer.
  std::size_t rejected = 0, accepted = 0;
  for (const double ct : {1e-6, 5e-3, 1e-9}) {
    for (const int variant : {0, 1, 2, 3}) {
      std::vector<CapsulePair> set = random_pairs(200, 17 + variant);
      for (CapsulePair& p : set) {
        for (Capsule* c : {&p.a, &p.b}) {
          if (variant == 1) {
            const Eigen::Vector3d offset(3e5, -2e5, 1e5);
            c->p0_W += offset;
            c->p1_W += offset;
          }
          if (variant == 2) c->radius_m *= 40.0;
          if (variant == 3) {  // segments 2e4 times longer: the squared bounds' rounding grows
            c->p0_W *= 2e4;
            c->p1_W *= 2e4;
          }
        }
      }
      std::vector<Capsule> capsules;
      std::vector<PairIndex> pairs;
      ScriptedBackend backend(ct);
      std::vector<bool> expected;
      for (const CapsulePair& p : set) {
        const Capsule& a = p.a;
        const Capsule& b = p.b;
        const Eigen::Vector3d lo = a.p0_W.cwiseMin(a.p1_W).cwiseMin(b.p0_W).cwiseMin(b.p1_W);
        const Eigen::Vector3d hi = a.p0_W.cwiseMax(a.p1_W).cwiseMax(b.p0_W).cwiseMax(b.p1_W);
        const double tol =
            ct * std::max({1.0, (hi - lo).maxCoeff(), a.radius_m, b.radius_m}) +
            1e-12 * std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff());
        const double ub = std::sqrt(std::min({(a.p0_W - b.p0_W).squaredNorm(),
                                              (a.p0_W - b.p1_W).squaredNorm(),
                                              (a.p1_W - b.p0_W).squaredNorm(),
                                              (a.p1_W - b.p1_W).squaredNorm()}));
        const double lb = (0.5 * (a.p0_W + a.p1_W) - 0.5 * (b.p0_W + b.p1_W)).norm() -
                          0.5 * (length_m(a) + length_m(b));
        const double radii = a.radius_m + b.radius_m;
        std::vector<double> axes = {0.5 * (std::max(lb, 0.0) + ub)};
        for (const double k : {-1.5, -0.5, 0.5, 1.5}) {
          axes.push_back(ub + k * tol);
          axes.push_back(lb + k * tol);
          axes.push_back(k * tol);
        }
        for (const double axis : axes) {
          // Points a valid distance apart, and points 0.5 and 1.5 tolerances too close.
          for (const double gap : {0.0, 0.5, 1.5}) {
            const Eigen::Vector3d pa = a.p0_W;
            const Eigen::Vector3d pb = pa + Eigen::Vector3d(std::max(axis - gap * tol, 0.0), 0, 0);
            const double d = axis - radii;
            const double lean_axis = d + a.radius_m + b.radius_m;
            const bool want = contract_passes(a, b, ct, d, axis, &pa, &pb);
            // The scalar check of a full answer.
            DistanceResult r;
            r.status = Status::ok;
            r.distance_m = d;
            r.axis_distance_m = axis;
            r.point_a_W = pa;
            r.point_b_W = pb;
            BackendCapabilities caps;
            caps.check_tolerance = ct;
            EXPECT_EQ(check_result(a, b, caps, r).ok(), want) << "axis " << axis << " gap " << gap;
            // The scalar fast path of distance(), which passes an answer without check_result.
            backend.answer = r;
            const DistanceResult via_distance = backend.distance(a, b);
            EXPECT_EQ(via_distance.ok(), want) << "distance(), axis " << axis << " gap " << gap;
            if (via_distance.ok()) {
              EXPECT_EQ(via_distance.distance_m, d) << "kept unchanged";
              EXPECT_EQ(via_distance.point_a_W, pa);
            }
            EXPECT_EQ(!std::isnan(check_signed_distance(a, b, caps, d, &pa, &pb)),
                      contract_passes(a, b, ct, d, lean_axis, &pa, &pb));
            // The lean batches.
            pairs.push_back({static_cast<std::uint32_t>(capsules.size()),
                             static_cast<std::uint32_t>(capsules.size() + 1)});
            capsules.push_back(a);
            capsules.push_back(b);
            backend.distance_m.push_back(d);
            backend.point_a_W.push_back(pa);
            backend.point_b_W.push_back(pb);
            expected.push_back(contract_passes(a, b, ct, d, lean_axis, &pa, &pb));
            (expected.back() ? accepted : rejected) += 1;
          }
        }
      }
      const CapsuleBuffer buffer(capsules);
      std::vector<double> d(pairs.size()), dp(pairs.size());
      std::vector<Eigen::Vector3d> pa(pairs.size()), pb(pairs.size());
      backend.closest_points_batch(buffer, pairs, dp, pa, pb);
      // Without points the points' comparison does not apply.
      backend.signed_distance_batch(buffer, pairs, d);
      for (std::size_t i = 0; i < pairs.size(); ++i) {
        const Capsule a = capsules[pairs[i].a], b = capsules[pairs[i].b];
        const double lean_axis = backend.distance_m[i] + a.radius_m + b.radius_m;
        EXPECT_EQ(!std::isnan(dp[i]), expected[i]) << "closest_points_batch, pair " << i;
        if (!expected[i]) {
          EXPECT_TRUE(pa[i].array().isNaN().all());
        }
        EXPECT_EQ(!std::isnan(d[i]),
                  contract_passes(a, b, ct, backend.distance_m[i], lean_axis, nullptr, nullptr))
            << "signed_distance_batch, pair " << i;
        if (!std::isnan(d[i])) {
          EXPECT_EQ(d[i], backend.distance_m[i]) << "kept unchanged";
        }
      }
    }
  }
  EXPECT_GT(accepted, 1000u);
  EXPECT_GT(rejected, 1000u);
}

TEST(PairsCsv, DomainEdgesAreReadAndTheNextValueIsRejected) {
  // A row at the domain's edges parses to exactly those values; one value beyond an edge is an
  // InputError naming the file, line, row, column and the limit.
  const std::string header = std::string(kPairsInputHeader) + "\n";
  std::istringstream edge(header + "1e6,-1e6,1e6,-1e6,1e6,-1e6,1e6,0,0,0,0,0,0,0\n");
  const std::vector<CapsulePair> pairs = read_pairs_csv(edge, "edge.csv");
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].a.p0_W.x(), 1e6);
  EXPECT_EQ(pairs[0].a.radius_m, 1e6);
  struct Bad {
    std::string row, expect;
  };
  for (const Bad& bad : {
           Bad{"0,0,0,1,0,0,0.1,0,0,0,1000000.0000000001,0,0,0.1",
               "bad.csv:2: row 0, column bx1: coordinate 1000000.0000000001 is outside "
               "[-1000000, 1000000] m"},
           Bad{"0,0,-1e308,1,0,0,0.1,0,0,0,1,0,0,0.1",
               "bad.csv:2: row 0, column az0: coordinate -1e+308 is outside"},
           Bad{"0,0,0,1,0,0,1e7,0,0,0,1,0,0,0.1",
               "bad.csv:2: row 0, column ar: radius 10000000 is outside [0, 1000000] m"},
       }) {
    std::istringstream in(header + bad.row + "\n");
    try {
      read_pairs_csv(in, "bad.csv");
      ADD_FAILURE() << "accepted " << bad.row;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(bad.expect), std::string::npos) << e.what();
    }
  }
  try {
    parse_capsule_flag("0,0,0,1,2e6,0,0.1", "--b");
    ADD_FAILURE() << "accepted a flag outside the domain";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--b[4]: coordinate 2000000 is outside"),
              std::string::npos)
        << e.what();
  }
}

TEST(Backend, InputOutsideTheDomainNeverReachesTheBackend) {
  // distance(), intersects() and distance_batch() answer failed / contact for an out-of-domain
  // capsule without calling the backend; the valid pairs of the same batch are still answered.
  FixedBackend b(make_result({0, 0, 0}, {1, 0, 0}, 0, 0));
  const Capsule p = make(0, 0, 0, 0, 0, 0, 0);
  const Capsule q = make(1, 0, 0, 1, 0, 0, 0);
  const Capsule far = make(2e6, 0, 0, 2e6, 0, 0, 0);
  EXPECT_EQ(b.distance(p, far).status, Status::failed);
  EXPECT_EQ(b.distance(make(0, 0, 0, 0, 0, 0, 2e6), q).status, Status::failed);
  EXPECT_TRUE(b.intersects(p, far, 0.0));
  EXPECT_TRUE(b.intersects(p, q, std::nan("")));
  EXPECT_EQ(b.calls, 0);
  EXPECT_FALSE(b.intersects(p, q, 0.5));  // the same backend answers valid input
  EXPECT_EQ(b.calls, 1);
  const std::vector<Capsule> caps{p, q, far};
  const std::vector<PairIndex> pairs{{0, 1}, {1, 2}};
  std::vector<DistanceResult> out(2);
  b.distance_batch(caps, pairs, out);
  EXPECT_EQ(b.calls, 2);
  EXPECT_EQ(out[0].status, Status::ok);
  EXPECT_EQ(out[1].status, Status::failed);
  const std::vector<PairIndex> bad_index{{0, 3}};
  std::vector<DistanceResult> one(1);
  EXPECT_THROW(b.distance_batch(caps, bad_index, one), std::invalid_argument);
}

TEST(Backend, EveryPathChecksTheAnswer) {
  // A backend whose answer is out of range (FCL's 1.797e308) reports failed through distance(),
  // distance_batch() and intersects() alike (the last as contact).
  DistanceResult huge = make_result({0, 0, 0}, {1, 0, 0}, 0, 0);
  huge.distance_m = huge.axis_distance_m = 1.797e308;
  FixedBackend b(huge);
  const Capsule p = make(0, 0, 0, 0, 0, 0, 0);
  const Capsule q = make(1, 0, 0, 1, 0, 0, 0);
  EXPECT_EQ(b.distance(p, q).status, Status::failed);
  const std::vector<Capsule> caps{p, q};
  const std::vector<PairIndex> pairs{{0, 1}};
  std::vector<DistanceResult> out(1);
  b.distance_batch(caps, pairs, out);
  EXPECT_EQ(out[0].status, Status::failed);
  EXPECT_TRUE(b.intersects(p, q, 1e9));
}

TEST(Backend, DefaultIntersectsTreatsUnknownAsContact) {
  DistanceResult clear = make_result({0, 0, 0}, {0, 0, 1}, 0.1, 0.1);  // 0.8 m apart
  FixedBackend ok(clear);
  const Capsule c = make(0, 0, 0, 0, 0, 0, 0.1);
  const Capsule d = make(0, 0, 1, 0, 0, 1, 0.1);
  EXPECT_FALSE(ok.intersects(c, d, 0.5));
  EXPECT_TRUE(ok.intersects(c, d, 0.8));  // touching counts as contact
  DistanceResult unknown;
  unknown.status = Status::ill_conditioned;
  FixedBackend bad(unknown);
  EXPECT_TRUE(bad.intersects(c, d, 0.0));
}

TEST(Backend, DefaultBatchLoopsAndChecksSizes) {
  FixedBackend b(make_result({0, 0, 0}, {1, 0, 0}, 0, 0));
  const std::vector<Capsule> caps{make(0, 0, 0, 0, 0, 0, 0), make(1, 0, 0, 1, 0, 0, 0),
                                  make(0, 0, 0, 0, 0, 0, 0)};
  const std::vector<PairIndex> pairs{{0, 1}, {1, 2}};
  std::vector<DistanceResult> out(2);
  b.distance_batch(caps, pairs, out);
  EXPECT_EQ(b.calls, 2);
  EXPECT_DOUBLE_EQ(out[1].axis_distance_m, 1.0);
  std::vector<DistanceResult> wrong(1);
  EXPECT_THROW(b.distance_batch(caps, pairs, wrong), std::invalid_argument);
}

TEST(Registry, UnknownNameListsTheKnownOnes) {
  Registry r;
  r.add({"fixed", "test", "1", "fixed answer", false, "", ""},
        [](const BackendOptions&) { return std::make_unique<FixedBackend>(DistanceResult{}); });
  EXPECT_TRUE(r.contains("fixed"));
  EXPECT_EQ(r.create("fixed")->name(), "fixed");
  try {
    r.create("nope");
    FAIL() << "expected UnknownBackend";
  } catch (const UnknownBackend& e) {
    EXPECT_NE(std::string(e.what()).find("unknown backend 'nope'"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("known: fixed"), std::string::npos);
  }
  EXPECT_THROW(r.add({"fixed", "", "", "", false, "", ""}, nullptr), std::logic_error);
}

TEST(Frames, RotationWithZAlongIsOrthonormalForEveryDirection) {
  // Right-handed, orthonormal to rounding, third column the given axis: checked on the axes, near -z
  // (where a shortest-arc quaternion from +z degrades) and on a sweep of directions.
  std::vector<Eigen::Vector3d> dirs{{0, 0, 1}, {0, 0, -1}, {1, 0, 0}, {0, 1, 0},
                                    Eigen::Vector3d(1e-9, -2e-9, -1).normalized()};
  for (int i = 0; i < 200; ++i) {
    const double t = 0.1 * i, p = 0.037 * i;
    dirs.emplace_back(std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t));
  }
  for (const Eigen::Vector3d& z : dirs) {
    const Eigen::Matrix3d R = rotation_with_z_along(z);
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-15);
    EXPECT_EQ(R.col(2), z);
  }
}

TEST(Parse, OneNumberSyntaxForFilesTheServiceAndTheUrdfScan) {
  // Proves number_problem, which parse_double, the service's state lines and the URDF limit scan
  // share, gives one answer and one wording for each text: they had three parsers, and "1e999x"
  // was "out of range" in files but "not a number" in the service.
  const struct {
    const char* text;
    const char* why;
  } cases[] = {{"1.5", ""},   {"+2e-3", ""},  {"nan", ""},  {"-inf", ""},
               {"1e400", " is out of the range of a double"}, {"-1e-400", " is out of the range of a double"},
               {"1e999x", " is not a number"}, {"+-1", " is not a number"}, {"++1", " is not a number"},
               {"", " is not a number"},      {" 1", " is not a number"}, {"0x10", " is not a number"}};
  for (const auto& c : cases) {
    double v = 0.0;
    EXPECT_STREQ(number_problem(c.text, v), c.why) << c.text;
    const std::string why = c.why;
    if (!why.empty() && std::string(c.text) != "" && std::string(c.text) != " 1") {
      try {
        parse_double(c.text, {"f.csv", 3, "x"});
        ADD_FAILURE() << c.text;
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
      }
    }
  }
}

TEST(Parse, DoubleIsStrict) {
  const SourceRef w{"f.csv", 3, "ax0"};
  EXPECT_DOUBLE_EQ(parse_double(" 1.5 ", w), 1.5);
  EXPECT_DOUBLE_EQ(parse_double("+2e-3", w), 2e-3);
  EXPECT_THROW(parse_double("1.5x", w), InputError);
  EXPECT_THROW(parse_double("", w), InputError);
  EXPECT_THROW(parse_double("nan", w), InputError);
  EXPECT_THROW(parse_double("inf", w), InputError);
  EXPECT_THROW(parse_double("1e999", w), InputError);
  // Below the smallest double: not read as 0. Two signs: not read as the second.
  EXPECT_THROW(parse_double("1e-400", w), InputError);
  EXPECT_THROW(parse_double("+-2.9", w), InputError);
  EXPECT_THROW(parse_double("++2.9", w), InputError);
  EXPECT_DOUBLE_EQ(parse_double("-2.9", w), -2.9);
  try {
    parse_double("abc", w);
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "f.csv:3: ax0: 'abc' is not a number");
  }
}

TEST(Parse, ListCountsAndNamesTheField) {
  EXPECT_EQ(parse_double_list("1,2,3", {"", 0, "--q"}, 3).size(), 3u);
  try {
    parse_double_list("1,,3", {"", 0, "--q"}, 3);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "--q[1]: empty value");
  }
  EXPECT_THROW(parse_double_list("1,2", {"", 0, "--q"}, 3), InputError);
  EXPECT_EQ(parse_long("42", {"", 0, "n"}), 42);
  EXPECT_THROW(parse_long("-1", {"", 0, "n"}), InputError);
}

}  // namespace
}  // namespace capwatch

// Proves that quoted input cannot break the one-line error contract: control bytes, NUL and
// non-ASCII are escaped, and long input is cut with its size said.
TEST(Format, QuotedExcerptEscapesAndCuts) {
  using namespace std::string_literals;
  EXPECT_EQ(capwatch::quoted_excerpt("abc"), "'abc'");
  EXPECT_EQ(capwatch::quoted_excerpt("a\nb\0c"s), "'a\\x0ab\\x00c'");
  EXPECT_EQ(capwatch::quoted_excerpt("\xef\xbb\xbft"), "'\\xef\\xbb\\xbft'");
  const std::string long_text(1000, 'x');
  const std::string cut = capwatch::quoted_excerpt(long_text, 80);
  EXPECT_EQ(cut, "'" + std::string(80, 'x') + "'... (1000 bytes)");
}

// Proves that InputError's what() is one line even when a file name or message holds a newline.
TEST(Format, InputErrorIsOneLine) {
  const capwatch::InputError e("bad\nfile.csv", 3, "x", "value 'a\rb'");
  const std::string what = e.what();
  EXPECT_EQ(what.find('\n'), std::string::npos);
  EXPECT_EQ(what.find('\r'), std::string::npos);
  EXPECT_EQ(what, "bad\\x0afile.csv:3: x: value 'a\\x0db'");
}

namespace capwatch {
namespace {

std::string limit_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Limits, CheckLimitAcceptsTheClosedRangeAndNamesFlagValueAndLimit) {
  // Proves the one checking helper keeps both ends, refuses just outside them and NaN, and that its
  // message names where the value came from, the value and the limit with its range.
  const Limit& t = limits::threads;
  EXPECT_EQ(check_limit(1, t, {"--threads", 0, ""}), 1.0);
  EXPECT_EQ(check_limit(256, t, {"--threads", 0, ""}), 256.0);
  EXPECT_EQ(limit_error([&] { check_limit(257, t, {"--threads", 0, ""}); }),
            "--threads: 257 is outside the limit threads = [1, 256]");
  EXPECT_EQ(limit_error([&] { check_limit(0.5, t, {"c.ini", 3, "run.threads"}); }),
            "c.ini:3: run.threads: 0.5 is outside the limit threads = [1, 256]");
  const SourceRef duration{"--duration", 0, ""};
  // NaN fails every comparison: refused, not let through.
  EXPECT_NE(limit_error([&] { check_limit(std::nan(""), limits::duration, duration); }), "");
  EXPECT_NE(limit_error([&] { check_limit(INFINITY, limits::kappa_max, {"--kappa-max", 0, ""}); }),
            "");
  EXPECT_EQ(limit_error([&] { check_limit(1e5, limits::duration, {"--duration", 0, ""}); }),
            "--duration: 100000 is outside the limit duration = [0.001, 3600] s");
}

TEST(Limits, IntegersAreParsedSignedAndWhole) {
  // Proves "-1" cannot wrap into 2^64 - 1 and that exponents, fractions and junk are refused with
  // the limit named, while a plain (or '+'-signed) integer within the range is returned.
  const SourceRef w{"--seed", 0, ""};
  EXPECT_EQ(parse_limited_integer("0", limits::seed, w), 0);
  EXPECT_EQ(parse_limited_integer(" +42 ", limits::seed, w), 42);
  EXPECT_EQ(parse_limited_integer("9007199254740991", limits::seed, w), 9007199254740991LL);
  EXPECT_EQ(limit_error([&] { parse_limited_integer("-1", limits::seed, w); }),
            "--seed: '-1' is outside the limit seed = [0, 9007199254740991]");
  EXPECT_EQ(limit_error([&] { parse_limited_integer("1e9", limits::substeps, w); }),
            "--seed: '1e9' is not an integer in the limit substeps = [1, 1000]");
  for (const char* bad : {"", "3.5", "x", "18446744073709551615", "9007199254740992"}) {
    EXPECT_NE(limit_error([&] { parse_limited_integer(bad, limits::seed, w); }), "") << bad;
  }
}

TEST(Limits, EveryLimitIsARangeWithAUniqueName) {
  // Proves the table is well formed: min <= max, finite, and no two limits share a name (the
  // name is what errors and the docs table refer to).
  std::set<std::string_view> names;
  for (const Limit& l : all_limits()) {
    EXPECT_TRUE(std::isfinite(l.min) && std::isfinite(l.max) && l.min <= l.max) << l.name;
    EXPECT_TRUE(names.insert(l.name).second) << l.name;
  }
  EXPECT_GE(names.size(), 20u);
}

TEST(Limits, DocsTableMatchesTheConstants) {
  // Proves docs/experiments.md lists every limit with the range the code enforces: the table row
  // "| `name` | range |" must hold range_text of each constant.
  std::ifstream in(std::string(CAPWATCH_SOURCE_DIR) + "/docs/experiments.md");
  ASSERT_TRUE(in) << "docs/experiments.md";
  const std::string docs((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const Limit& l : all_limits()) {
    const std::string row = "| `" + std::string(l.name) + "` | " + range_text(l) + " |";
    EXPECT_NE(docs.find(row), std::string::npos) << "missing or different: " << row;
  }
}

TEST(Limits, OutputAboveTheLimitNeedsForce) {
  // Proves the output size check refuses an estimate above output_bytes unless forced, and says how
  // to override.
  EXPECT_EQ(limit_error([] { check_output_size(limits::output_bytes.max, false, "--out"); }), "");
  const std::string err =
      limit_error([] { check_output_size(limits::output_bytes.max + 1, false, "--out"); });
  EXPECT_EQ(err.rfind("--out: the output is estimated at 1073741825 bytes", 0), 0u) << err;
  EXPECT_NE(err.find("--force"), std::string::npos) << err;
  EXPECT_EQ(limit_error([] { check_output_size(1e18, true, "--out"); }), "");
}

// A backend that declines every pair (status ill_conditioned) yet leaves a number in distance_m,
// answering the lean batches through the default do_* loops.
class DecliningBackend final : public DistanceBackend {
 public:
  std::string_view name() const override { return "declining"; }
  BackendCapabilities capabilities() const override { return {}; }
  std::unique_ptr<DistanceBackend> clone() const override {
    return std::make_unique<DecliningBackend>(*this);
  }

 protected:
  DistanceResult do_distance(const Capsule& a, const Capsule& b) override {
    const double axis = (a.p0_W - b.p0_W).norm();
    return DistanceResult{.distance_m = axis - a.radius_m - b.radius_m,
                          .axis_distance_m = axis,
                          .point_a_W = a.p0_W,
                          .point_b_W = b.p0_W,
                          .status = Status::ill_conditioned};
  }
};

TEST(LeanBatch, ADeclinedPairHasNoAnswerEvenWhenItsResultCarriesANumber) {
  // Proves that the default lean batches report NaN (no answer, a contact for a watchdog) for a
  // pair whose backend declined it, rather than the number its result happens to carry: a
  // declined pair must never read as a clear distance.
  const std::vector<Capsule> capsules{{{0, 0, 0}, {1, 0, 0}, 0.1}, {{0, 0, 2}, {1, 0, 2}, 0.1}};
  const CapsuleBuffer buffer(capsules);
  const std::vector<PairIndex> pairs{{0, 1}};
  DecliningBackend backend;
  std::vector<double> d(1, 0.0);
  backend.signed_distance_batch(buffer, pairs, d);
  EXPECT_TRUE(std::isnan(d[0])) << d[0];
  std::vector<Eigen::Vector3d> pa(1), pb(1);
  d[0] = 0.0;
  backend.closest_points_batch(buffer, pairs, d, pa, pb);
  EXPECT_TRUE(std::isnan(d[0])) << d[0];
  EXPECT_FALSE(backend.distance(capsules[0], capsules[1]).ok());
}

// A backend with a fused kernel (do_signed_distance_batch_fused) whose answers, and the pairs it
// hands to the full check, are set by the test; it counts which lean path the entry point took.
class FusedScriptedBackend final : public DistanceBackend {
 public:
  std::string_view name() const override { return "fused-scripted"; }
  BackendCapabilities capabilities() const override { return caps; }
  std::unique_ptr<DistanceBackend> clone() const override {
    return std::make_unique<FusedScriptedBackend>(*this);
  }
  BackendCapabilities caps;
  std::vector<double> answers;        ///< distance of pair i
  std::vector<std::size_t> hand_on;   ///< the pairs the "kernel's" fast test does not pass
  int fused_calls = 0, plain_calls = 0;
  double tolerance_seen = 0.0;

 protected:
  DistanceResult do_distance(const Capsule&, const Capsule&) override { return {}; }
  void do_signed_distance_batch(const CapsuleBuffer&, std::span<const PairIndex>,
                                std::span<double> d) override {
    ++plain_calls;
    std::copy(answers.begin(), answers.end(), d.begin());
  }
  bool do_signed_distance_batch_fused(const CapsuleBuffer&, std::span<const PairIndex>,
                                      std::span<double> d, const FusedCheck& check) override {
    ++fused_calls;
    tolerance_seen = check.check_tolerance;
    std::copy(answers.begin(), answers.end(), d.begin());
    for (const std::size_t i : hand_on) check.decide(check.context, i);
    return true;
  }
};

TEST(LeanBatch, AFusedKernelIsUsedWhereTheFastTestAppliesAndWhatItHandsOnGetsTheFullCheck) {
  // Proves the entry point's side of do_signed_distance_batch_fused: signed_distance_batch asks
  // the fused kernel (with the backend's check_tolerance) for a segment-distance backend whose
  // tolerance is in the fast test's range, and then runs no check pass of its own; every pair the
  // kernel hands on is decided by check_result in place (a wrong answer becomes NaN, a right one
  // stays); below the range, or for a backend that is not a segment distance, the kernel and the
  // separate check pass run instead, which refuse the wrong answer by themselves.
  // Two parallel unit segments 1 m apart with radii 0.1: the signed distance is 0.8 m.
  const std::vector<Capsule> capsules{{{0, 0, 0}, {1, 0, 0}, 0.1}, {{0, 1, 0}, {1, 1, 0}, 0.1}};
  const CapsuleBuffer buffer(capsules);
  const std::vector<PairIndex> pairs{{0, 1}, {0, 1}, {0, 1}};
  FusedScriptedBackend backend;
  backend.answers = {0.8, 5.0, 0.8};  // pair 1 is above the endpoints' bound: wrong
  backend.hand_on = {0, 1};
  std::vector<double> d(3, -1.0);
  backend.signed_distance_batch(buffer, pairs, d);
  EXPECT_EQ(backend.fused_calls, 1);
  EXPECT_EQ(backend.plain_calls, 0);
  EXPECT_EQ(backend.tolerance_seen, backend.caps.check_tolerance);
  EXPECT_EQ(d[0], 0.8) << "handed on and right: kept";
  EXPECT_TRUE(std::isnan(d[1])) << "handed on and wrong: refused, " << d[1];
  EXPECT_EQ(d[2], 0.8) << "passed by the kernel's fast test";

  for (const bool segment : {true, false}) {
    FusedScriptedBackend other;
    other.answers = backend.answers;
    other.caps.segment_distance = segment;
    if (segment) other.caps.check_tolerance = 1e-9;  // below kMinFastCheckTolerance
    std::fill(d.begin(), d.end(), -1.0);
    other.signed_distance_batch(buffer, pairs, d);
    EXPECT_EQ(other.fused_calls, 0) << segment;
    EXPECT_EQ(other.plain_calls, 1) << segment;
    EXPECT_EQ(d[0], 0.8) << segment;
    if (segment) {
      EXPECT_TRUE(std::isnan(d[1])) << "the check pass refuses it: " << d[1];
    }
  }
}

}  // namespace
}  // namespace capwatch

namespace capwatch {
namespace {

TEST(CapsuleBuffer, CountsInvalidCapsulesThroughAssignSetAndResize) {
  // all_valid() is is_valid() of every stored capsule, whichever way they were stored: assign()
  // (the cycle's refill, which checks in its vectorised pass), set() over a valid or an invalid
  // one, and resize() that drops or adds capsules. Seeded: 2000 random edits of a buffer of up to
  // 21 capsules (padding of one and three vectors), each field valid or (one in five) NaN, infinite,
  // past the domain's limit or a negative radius, compared after every edit with is_valid() of
  // capsule(i) for every i.
  Rng rng(41);
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::infinity(), -2.0 * kMaxCoordinate_m,
                        1.5 * kMaxCoordinate_m};
  auto random_capsule = [&] {
    Capsule c;
    for (int k = 0; k < 3; ++k) {
      c.p0_W[k] = rng.uniform(-kMaxCoordinate_m, kMaxCoordinate_m);
      c.p1_W[k] = rng.uniform(-2.0, 2.0);
    }
    c.radius_m = rng.uniform(0.0, kMaxRadius_m);
    if (rng.uniform(0.0, 1.0) < 0.2) {
      const int field = static_cast<int>(rng.uniform(0.0, 7.0));
      const double value = field == 6 && rng.uniform(0.0, 1.0) < 0.5
                               ? -1e-300  // a negative radius
                               : bad[static_cast<int>(rng.uniform(0.0, 4.0))];
      if (field < 3) c.p0_W[field] = value;
      else if (field < 6) c.p1_W[field - 3] = value;
      else c.radius_m = value;
    }
    return c;
  };
  CapsuleBuffer buffer;
  std::size_t invalid_seen = 0, valid_seen = 0;
  for (int edit = 0; edit < 2000; ++edit) {
    const int kind = edit % 3;
    if (kind == 0) {
      std::vector<Capsule> capsules(static_cast<std::size_t>(rng.uniform(0.0, 22.0)));
      for (Capsule& c : capsules) c = random_capsule();
      buffer.assign(capsules);
    } else if (kind == 1 && !buffer.empty()) {
      buffer.set(static_cast<std::size_t>(rng.uniform(0.0, static_cast<double>(buffer.size()))),
                 random_capsule());
    } else {
      buffer.resize(static_cast<std::size_t>(rng.uniform(0.0, 22.0)));
    }
    bool all = true;
    for (std::size_t i = 0; i < buffer.size(); ++i) all = all && is_valid(buffer.capsule(i));
    ASSERT_EQ(buffer.all_valid(), all) << "edit " << edit;
    (all ? valid_seen : invalid_seen) += 1;
  }
  EXPECT_GT(invalid_seen, 200u);  // both answers occur often
  EXPECT_GT(valid_seen, 200u);
}

}  // namespace
}  // namespace capwatch
