#include "capwatch/backends/paper.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <limits>

namespace capwatch {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

double inf_norm(const Matrix3d& m) { return m.cwiseAbs().rowwise().sum().maxCoeff(); }

struct SystemSolution {
  Vector3d x = Vector3d::Constant(DistanceResult::kNaN);  // (alpha, beta, mu)
  double kappa = std::numeric_limits<double>::infinity();
  bool singular = true;
};

// Eq. (9): A x = P_n - P_m with A = [d_m, d_m x d_n, P_n - P_{n+1}], x = (alpha, beta, mu_n).
// The paper inverts A and takes kappa_inf(A) = ||A^-1||_inf ||A||_inf (eq. 10); so do we.
SystemSolution solve_system(const Vector3d& pn, const Vector3d& pn1, const Vector3d& pm,
                            const Vector3d& pm1) {
  const Vector3d dn = pn1 - pn;
  const Vector3d dm = pm1 - pm;
  Matrix3d a;
  a.col(0) = dm;
  a.col(1) = dm.cross(dn);
  a.col(2) = pn - pn1;
  SystemSolution s;
  const double det = a.determinant();
  if (det == 0.0 || !std::isfinite(det)) return s;  // exactly singular: kappa = infinity
  const Matrix3d inv = a.inverse();
  s.x = inv * (pn - pm);
  s.kappa = inf_norm(inv) * inf_norm(a);
  s.singular = false;
  return s;
}

// Eq. (6): distance from point p to the infinite line through q with direction d.
double point_line_distance(const Vector3d& p, const Vector3d& q, const Vector3d& d) {
  return (p - q).cross(d).norm() / d.norm();
}

Vector3d foot_on_line(const Vector3d& p, const Vector3d& q, const Vector3d& d) {
  return q + ((p - q).dot(d) / d.squaredNorm()) * d;
}

}  // namespace

PaperSolve paper_solve(const Vector3d& pn, const Vector3d& pn1, const Vector3d& pm,
                       const Vector3d& pm1, double scale) {
  const SystemSolution sn = solve_system(scale * pn, scale * pn1, scale * pm, scale * pm1);
  const SystemSolution sm = solve_system(scale * pm, scale * pm1, scale * pn, scale * pn1);
  PaperSolve out;
  out.mu_n = sn.x(2);
  out.mu_m = sm.x(2);
  out.kappa_n = sn.kappa;
  out.kappa_m = sm.kappa;
  // Both systems are always solved (as in the paper); in exact arithmetic det(A_n) = -det(A_m), so
  // they are singular together and only rounding could split them.
  out.singular = sn.singular | sm.singular;
  return out;
}

int paper_mu_class(double mu) {
  if (mu < 0.0) return 1;
  if (mu > 1.0) return 2;
  return 0;
}

int paper_case_id(double mu_n, double mu_m) {
  return 3 * paper_mu_class(mu_n) + paper_mu_class(mu_m) + 1;
}

BackendCapabilities PaperBackend::capabilities() const {
  BackendCapabilities c;
  c.penetration_depth = true;  // distance - ra - rb is signed
  c.paper_diagnostics = true;
  c.segment_distance = false;  // case B: distance to an infinite line; case C: chosen endpoints
  return c;
}

DistanceResult PaperBackend::do_distance(const Capsule& a, const Capsule& b) {
  const Vector3d& pn = a.p0_W;
  const Vector3d& pn1 = a.p1_W;
  const Vector3d& pm = b.p0_W;
  const Vector3d& pm1 = b.p1_W;
  const Vector3d dn = pn1 - pn;
  const Vector3d dm = pm1 - pm;

  DistanceResult r;
  const PaperSolve s = paper_solve(pn, pn1, pm, pm1);
  r.condition = std::fmax(s.kappa_n, s.kappa_m);
  if (s.singular) {
    // The paper has no branch for these: A is singular, kappa = infinity, the pair is skipped.
    r.condition = std::numeric_limits<double>::infinity();
    r.status = (dn.squaredNorm() == 0.0 || dm.squaredNorm() == 0.0) ? Status::degenerate
                                                                    : Status::parallel;
    return r;
  }
  r.mu_a = s.mu_n;
  r.mu_b = s.mu_m;
  if (!(r.condition <= kappa_max_)) {  // also catches a NaN condition
    r.status = Status::ill_conditioned;
    return r;
  }
  r.case_id = paper_case_id(s.mu_n, s.mu_m);
  const int class_n = paper_mu_class(s.mu_n);
  const int class_m = paper_mu_class(s.mu_m);
  // The nearer endpoint of a segment whose parameter is out of range.
  const Vector3d& end_n = class_n == 1 ? pn : pn1;
  const Vector3d& end_m = class_m == 1 ? pm : pm1;

  double axis = 0.0;
  if (class_n == 0 && class_m == 0) {
    // Case A (id 1), eq. (5): line-line distance.
    Eigen::Matrix3d m;
    m.col(0) = pn - pm;
    m.col(1) = dn;
    m.col(2) = dm;
    axis = std::abs(m.determinant()) / dn.cross(dm).norm();
    r.point_a_W = pn + s.mu_n * dn;
    r.point_b_W = pm + s.mu_m * dm;
  } else if (class_n == 0) {
    // Case B (ids 2, 3), eq. (6): endpoint of m to the infinite line n.
    axis = point_line_distance(end_m, pn, dn);
    r.point_a_W = foot_on_line(end_m, pn, dn);
    r.point_b_W = end_m;
  } else if (class_m == 0) {
    // Case B (ids 4, 7), eq. (6): endpoint of n to the infinite line m.
    axis = point_line_distance(end_n, pm, dm);
    r.point_a_W = end_n;
    r.point_b_W = foot_on_line(end_n, pm, dm);
  } else {
    // Case C (ids 5, 6, 8, 9), eq. (7): endpoint to endpoint.
    axis = (end_n - end_m).norm();
    r.point_a_W = end_n;
    r.point_b_W = end_m;
  }
  r.axis_distance_m = axis;
  r.distance_m = axis - a.radius_m - b.radius_m;
  // With finite inputs and a non-singular A of finite condition every term above is finite.
  r.status = Status::ok;
  return r;
}

std::unique_ptr<DistanceBackend> PaperBackend::clone() const {
  return std::make_unique<PaperBackend>(kappa_max_);
}

void register_paper(Registry& registry) {
  registry.add({"paper", "capwatch", "0.1.0",
                "the paper's solver as published: eq. (9) by inversion, kappa_inf watchdog, 9-case tree",
                /*crash_safe=*/true, /*aborts_on_pair_sets=*/"",
                "the paper's solver as written: in its cases B and C it "
                "over-estimates some distances, and it has said GO to capsules that overlap "
                "(docs/claims.md, claim 3)"},
               [](const BackendOptions& o) { return std::make_unique<PaperBackend>(o.kappa_max); });
}

}  // namespace capwatch
