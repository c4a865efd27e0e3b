#pragma once
// The one result type of every distance query.

#include <Eigen/Core>

#include <limits>
#include <optional>
#include <string_view>

namespace capwatch {

/// What a backend could say about a pair.
enum class Status {
  ok,               ///< distance and points are valid
  ill_conditioned,  ///< paper solver: kappa_inf(A) above the limit; no number is reported
  parallel,         ///< paper solver: the two segments are exactly parallel (A singular)
  degenerate,       ///< paper solver: a segment has zero length (A singular)
  unsupported,      ///< the backend cannot answer this query at all (libccd has no separation distance)
  failed,           ///< the library reported an error or returned a non-finite value
};

/// CLI spelling of a status ("ok", "ill_conditioned", ...).
std::string_view to_string(Status s);
std::optional<Status> status_from_string(std::string_view s);

/// Result of one capsule-capsule distance query.
///
/// Guarantees when status == Status::ok:
///  - distance_m == axis_distance_m - radius_a - radius_b (signed surface distance in metres;
///    negative means the capsules overlap by -distance_m);
///  - point_a_W / point_b_W are the closest points on segment a / segment b (world frame, metres) and
///    are axis_distance_m apart. (The paper backend reports the points that its case implies: for its
///    case B the foot of the perpendicular lies on the *infinite line*, possibly off the segment; that is
///    one of the paper's flaws and is measured, not hidden.)
/// When status != ok, distance_m, axis_distance_m and the points are NaN: never a made-up number.
///
/// Paper diagnostics (case_id, condition, mu_a, mu_b) are filled by the paper backend only: case_id
/// is 1..9 (0 where it does not apply), condition is kappa_inf(A) in SI units (the larger of the two
/// systems), mu_a / mu_b are the infinite-line parameters (mu_n / mu_m in the paper).
struct DistanceResult {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

  double distance_m = kNaN;
  double axis_distance_m = kNaN;
  Eigen::Vector3d point_a_W = Eigen::Vector3d::Constant(kNaN);
  Eigen::Vector3d point_b_W = Eigen::Vector3d::Constant(kNaN);
  Status status = Status::failed;

  int case_id = 0;
  double condition = kNaN;
  double mu_a = kNaN;
  double mu_b = kNaN;

  bool ok() const { return status == Status::ok; }
};

/// Fills distance, axis distance and points from two closest points and the radii (status ok).
DistanceResult make_result(const Eigen::Vector3d& point_a_W, const Eigen::Vector3d& point_b_W,
                           double radius_a_m, double radius_b_m);

/// A result from a signed surface distance and witness points reported by a library (world frame):
/// axis_distance_m = distance_m + r_a + r_b, status ok; status failed (numbers NaN) when any input is
/// non-finite.
DistanceResult make_signed_result(double distance_m, const Eigen::Vector3d& point_a_W,
                                  const Eigen::Vector3d& point_b_W, double radius_a_m,
                                  double radius_b_m);

}  // namespace capwatch
