#include "capwatch/core/distance_result.hpp"

#include "capwatch/core/enum_names.hpp"

#include <array>
#include <cmath>
#include <utility>

namespace capwatch {
namespace {
constexpr std::array<std::pair<Status, std::string_view>, 6> kNames{{
    {Status::ok, "ok"},
    {Status::ill_conditioned, "ill_conditioned"},
    {Status::parallel, "parallel"},
    {Status::degenerate, "degenerate"},
    {Status::unsupported, "unsupported"},
    {Status::failed, "failed"},
}};
}  // namespace

std::string_view to_string(Status s) { return name_of(kNames, s, "failed"); }

std::optional<Status> status_from_string(std::string_view s) {
  return value_of<Status>(kNames, s);
}

DistanceResult make_result(const Eigen::Vector3d& point_a_W, const Eigen::Vector3d& point_b_W,
                           double radius_a_m, double radius_b_m) {
  DistanceResult r;
  r.point_a_W = point_a_W;
  r.point_b_W = point_b_W;
  r.axis_distance_m = (point_a_W - point_b_W).norm();
  r.distance_m = r.axis_distance_m - radius_a_m - radius_b_m;
  r.status = Status::ok;
  return r;
}

DistanceResult make_signed_result(double distance_m, const Eigen::Vector3d& point_a_W,
                                  const Eigen::Vector3d& point_b_W, double radius_a_m,
                                  double radius_b_m) {
  DistanceResult r;
  if (!std::isfinite(distance_m) || !point_a_W.allFinite() || !point_b_W.allFinite()) {
    r.status = Status::failed;
    return r;
  }
  r.distance_m = distance_m;
  r.axis_distance_m = distance_m + radius_a_m + radius_b_m;
  r.point_a_W = point_a_W;
  r.point_b_W = point_b_W;
  r.status = Status::ok;
  return r;
}

}  // namespace capwatch
