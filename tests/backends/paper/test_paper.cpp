// paper backend: every case of the decision tree and every singular branch on hand-derived pairs,
// and the one-sided error of cases B and C against the reference oracle.
#include "capwatch/testing/capsules.hpp"
#include "capwatch/backends/paper.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/pair_sets.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

namespace capwatch {
namespace {

using testing::seg;

// Segment n runs along x from (0,0,0) to (1,0,0); segment m runs along +y at height z = 1 from
// (x0, y0, 1) to (x0, y0 + 1, 1). The lines' closest points are (x0, 0, 0) and (x0, 0, 1), so
// mu_n = x0 and mu_m = -y0, the line-line distance is 1, and both systems of eq. (9) are signed
// permutation matrices: kappa_inf = 1 exactly.
struct CaseRow {
  int case_id;
  double x0, y0;
  double expected_axis;
  Eigen::Vector3d expected_a, expected_b;
};

const double kB = std::sqrt(1.25);  // endpoint to line: hypot(0.5, 1)
const double kC = std::sqrt(1.5);   // endpoint to endpoint: |(0.5, 0.5, 1)|

const CaseRow kCases[] = {
    // id 1: both inside, case A, eq. (5).
    {1, 0.5, -0.5, 1.0, {0.5, 0, 0}, {0.5, 0, 1}},
    // ids 2, 3: mu_n inside, mu_m < 0 / > 1: case B from P_m / P_m+1 to line n.
    {2, 0.5, 0.5, kB, {0.5, 0, 0}, {0.5, 0.5, 1}},
    {3, 0.5, -1.5, kB, {0.5, 0, 0}, {0.5, -0.5, 1}},
    // ids 4, 7: mu_n < 0 / > 1, mu_m inside: case B from P_n / P_n+1 to line m.
    {4, -0.5, -0.5, kB, {0, 0, 0}, {-0.5, 0, 1}},
    {7, 1.5, -0.5, kB, {1, 0, 0}, {1.5, 0, 1}},
    // ids 5, 6, 8, 9: both outside, case C, eq. (7), the two nearer endpoints.
    {5, -0.5, 0.5, kC, {0, 0, 0}, {-0.5, 0.5, 1}},
    {6, -0.5, -1.5, kC, {0, 0, 0}, {-0.5, -0.5, 1}},
    {8, 1.5, 0.5, kC, {1, 0, 0}, {1.5, 0.5, 1}},
    {9, 1.5, -1.5, kC, {1, 0, 0}, {1.5, -0.5, 1}},
};

TEST(PaperBackend, EveryCaseOfTheDecisionTreeOnHandDerivedPairs) {
  PaperBackend paper;
  for (const CaseRow& row : kCases) {
    SCOPED_TRACE("case " + std::to_string(row.case_id));
    const Capsule a = seg({0, 0, 0}, {1, 0, 0}, 0.1);
    const Capsule b = seg({row.x0, row.y0, 1}, {row.x0, row.y0 + 1, 1}, 0.2);
    const DistanceResult r = paper.distance(a, b);
    ASSERT_EQ(r.status, Status::ok);
    EXPECT_EQ(r.case_id, row.case_id);
    EXPECT_NEAR(r.mu_a, row.x0, 1e-15);
    EXPECT_NEAR(r.mu_b, -row.y0, 1e-15);
    EXPECT_DOUBLE_EQ(r.condition, 1.0);
    EXPECT_NEAR(r.axis_distance_m, row.expected_axis, 1e-15);
    EXPECT_NEAR(r.distance_m, row.expected_axis - 0.3, 1e-15);
    EXPECT_LT((r.point_a_W - row.expected_a).norm(), 1e-15);
    EXPECT_LT((r.point_b_W - row.expected_b).norm(), 1e-15);
  }
}

TEST(PaperBackend, CaseIdFormula) {
  // 3 * class(mu_n) + class(mu_m) + 1 with class 0 inside [0, 1], 1 below, 2 above; bounds inclusive.
  EXPECT_EQ(paper_case_id(0.0, 1.0), 1);
  EXPECT_EQ(paper_case_id(0.5, -1e-300), 2);
  EXPECT_EQ(paper_case_id(1.0, 1.0 + 1e-15), 3);
  EXPECT_EQ(paper_case_id(-0.1, 0.2), 4);
  EXPECT_EQ(paper_case_id(2.0, 2.0), 9);
}

TEST(PaperBackend, ParallelSegmentsAreSkippedNotGuessed) {
  PaperBackend paper;
  const DistanceResult r = paper.distance(seg({0, 0, 0}, {1, 0, 0}), seg({0, 1, 0}, {2, 1, 0}));
  EXPECT_EQ(r.status, Status::parallel);
  EXPECT_TRUE(std::isinf(r.condition));
  EXPECT_TRUE(std::isnan(r.distance_m));
  EXPECT_TRUE(std::isnan(r.axis_distance_m));
  EXPECT_EQ(r.case_id, 0);
}

TEST(PaperBackend, ZeroLengthSegmentsAreDegenerate) {
  // The paper has no branch for them: A has a zero column, the pair is skipped for ever.
  PaperBackend paper;
  const Capsule line = seg({0, 0, 0}, {1, 0, 0});
  const Capsule point = seg({0, 1, 0}, {0, 1, 0});
  EXPECT_EQ(paper.distance(point, line).status, Status::degenerate);  // n has zero length
  EXPECT_EQ(paper.distance(line, point).status, Status::degenerate);  // m has zero length
  EXPECT_EQ(paper.distance(point, point).status, Status::degenerate);
  EXPECT_TRUE(std::isnan(paper.distance(line, point).distance_m));
}

TEST(PaperBackend, NearParallelAboveKappaMaxIsIllConditioned) {
  // Angle 1e-9 rad between unit segments: kappa_inf ~ 1e9 > the default limit 1e6.
  PaperBackend paper;
  const Capsule a = seg({0, 0, 0}, {1, 0, 0});
  const Capsule b = seg({0, 0.5, 0.5}, {1, 0.5, 0.5 + 1e-9});
  const DistanceResult r = paper.distance(a, b);
  EXPECT_EQ(r.status, Status::ill_conditioned);
  EXPECT_GT(r.condition, 1e8);
  EXPECT_TRUE(std::isnan(r.distance_m));
  // With a limit above its condition the same pair is solved.
  PaperBackend lenient(1e12);
  EXPECT_EQ(lenient.distance(a, b).status, Status::ok);
}

TEST(PaperBackend, OverflowingSystemIsTreatedAsSingular) {
  // Coordinates of 1e120 m overflow det(A) (~1e480): the solver cannot invert and must not answer.
  // Such input is outside the capsule domain, so distance() answers failed without solving; the
  // solver's own overflow guard is checked directly.
  const PaperSolve s = paper_solve({0, 0, 0}, {1e120, 0, 0}, {0, 1e120, 1e120}, {0, 2e120, 1e120});
  EXPECT_TRUE(s.singular);
  PaperBackend paper;
  const DistanceResult r =
      paper.distance(seg({0, 0, 0}, {1e120, 0, 0}), seg({0, 1e120, 1e120}, {0, 2e120, 1e120}));
  EXPECT_EQ(r.status, Status::failed);
  EXPECT_TRUE(std::isnan(r.distance_m));
}

TEST(PaperBackend, KappaDependsOnTheUnit) {
  // A mixes columns of length L and L^2: the same geometry in millimetres has another condition.
  const PaperSolve m = paper_solve({0, 0, 0}, {0.3, 0, 0}, {0.1, -0.1, 0.2}, {0.1, 0.2, 0.25});
  const PaperSolve mm =
      paper_solve({0, 0, 0}, {0.3, 0, 0}, {0.1, -0.1, 0.2}, {0.1, 0.2, 0.25}, 1000.0);
  EXPECT_NEAR(m.mu_n, mm.mu_n, 1e-12);  // the parameters are unit-free
  EXPECT_GT(mm.kappa_n / m.kappa_n, 10.0);
}

TEST(PaperBackend, CloneAndRegistrationKeepKappaMax) {
  PaperBackend paper(42.0);
  auto c = paper.clone();
  EXPECT_EQ(dynamic_cast<PaperBackend&>(*c).kappa_max(), 42.0);
  EXPECT_TRUE(paper.capabilities().paper_diagnostics);
  Registry registry;
  register_paper(registry);
  BackendOptions options;
  options.kappa_max = 7.0;
  auto made = registry.create("paper", options);
  EXPECT_EQ(made->name(), "paper");
  EXPECT_EQ(dynamic_cast<PaperBackend&>(*made).kappa_max(), 7.0);
}

// Case A (id 1) is the true segment distance. Case B (an endpoint to the other's infinite line) can
// only under-estimate: over segment m the distance to line n is convex with its minimum at the
// line-line point, outside [0, 1], so on the segment it is smallest at the nearer endpoint, and the
// distance to a line is never more than to a segment of it. Case C (endpoint to endpoint) can only
// over-estimate: the two endpoints are points of the segments.
TEST(PaperBackend, OneSidedErrorsAgainstReference) {
  PaperBackend paper(1e12);
  ReferenceBackend reference;
  std::map<int, int> count, wrong;
  std::map<char, double> worst;
  const auto pairs = random_pairs(20000, 7);
  for (const auto& p : pairs) {
    const DistanceResult r = paper.distance(p.a, p.b);
    if (!r.ok()) continue;
    const double ref = reference.distance(p.a, p.b).axis_distance_m;
    const double err = r.axis_distance_m - ref;
    const double tol = 1e-12;
    ++count[r.case_id];
    switch (r.case_id) {
      case 1:
        EXPECT_NEAR(err, 0.0, tol);
        break;
      case 2: case 3: case 4: case 7:
        EXPECT_LE(err, tol) << "case B over-estimated";
        if (err < -tol) ++wrong[r.case_id], worst['B'] = std::min(worst['B'], err);
        break;
      default:
        EXPECT_GE(err, -tol) << "case C under-estimated";
        if (err > tol) ++wrong[r.case_id], worst['C'] = std::max(worst['C'], err);
    }
  }
  for (int id = 1; id <= 9; ++id) {
    EXPECT_GT(count[id], 0) << "random pairs never reached case " << id;
    std::printf("case %d: %6d pairs, %6d wrong\n", id, count[id], wrong[id]);
  }
  std::printf("worst case-B under-estimate %.3g m, worst case-C over-estimate %.3g m\n", worst['B'],
              worst['C']);
  // Both flaws are real: each wrong side is reached on random pairs.
  EXPECT_LT(worst['B'], -1e-3);
  EXPECT_GT(worst['C'], 1e-3);
}

}  // namespace
}  // namespace capwatch
