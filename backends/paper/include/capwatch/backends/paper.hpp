#pragma once
// The paper's segment-distance solver, exactly as published (flaws included): see DESIGN §1 and the
// README section "The paper backend". Corrections live in other backends.

#include "capwatch/core/backend.hpp"
#include "capwatch/core/registry.hpp"

#include <Eigen/Core>

namespace capwatch {

/// The intermediate quantities of the paper's procedure for one pair, for tests and experiments.
struct PaperSolve {
  double mu_n = DistanceResult::kNaN;  ///< parameter on line n (segment a), from system (9)
  double mu_m = DistanceResult::kNaN;  ///< parameter on line m (segment b), from (9) with n, m swapped
  double kappa_n = DistanceResult::kNaN;  ///< kappa_inf of the system that gives mu_n
  double kappa_m = DistanceResult::kNaN;  ///< kappa_inf of the system that gives mu_m
  bool singular = false;                  ///< a system matrix is exactly singular
};

/// Solves both 3x3 systems of eq. (9) by explicit inversion and reports kappa_inf (eq. 10) of each.
/// `scale` multiplies every coordinate first (1 = metres, 1000 = millimetres): kappa_inf depends on it.
PaperSolve paper_solve(const Eigen::Vector3d& pn, const Eigen::Vector3d& pn1,
                       const Eigen::Vector3d& pm, const Eigen::Vector3d& pm1, double scale = 1.0);

/// class(mu): 0 if 0 <= mu <= 1, 1 if mu < 0, 2 if mu > 1.
int paper_mu_class(double mu);
/// Case id = 3 * class(mu_n) + class(mu_m) + 1, in 1..9.
int paper_case_id(double mu_n, double mu_m);

class PaperBackend final : public DistanceBackend {
 public:
  explicit PaperBackend(double kappa_max = BackendOptions{}.kappa_max) : kappa_max_(kappa_max) {}
  std::string_view name() const override { return "paper"; }
  BackendCapabilities capabilities() const override;
  std::unique_ptr<DistanceBackend> clone() const override;
  double kappa_max() const { return kappa_max_; }

 protected:
  DistanceResult do_distance(const Capsule& a, const Capsule& b) override;

 private:
  double kappa_max_;
};

void register_paper(Registry& registry);

}  // namespace capwatch
