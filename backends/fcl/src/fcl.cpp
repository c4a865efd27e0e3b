// Both FCL backends share one class: they differ only in the DistanceRequest. The two collision
// objects and their Capsuled shapes are created once per instance and updated in place before each
// query, so a query allocates nothing of ours (FCL's GJK path allocates its own libccd objects).
#include "capwatch/backends/fcl.hpp"

#include "capwatch/core/frames.hpp"

#include <fcl/config.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <memory>
#include <type_traits>

namespace capwatch {

// The conversion hands X_WC to FCL unchanged; this is what makes that valid.
static_assert(std::is_same_v<fcl::Transform3d, Eigen::Isometry3d>);

FclCapsuleFrame to_fcl_capsule(const Capsule& c) {
  const Eigen::Vector3d d_W = c.p1_W - c.p0_W;
  const double length_m = d_W.norm();
  FclCapsuleFrame f;
  f.length_m = length_m;
  f.radius_m = c.radius_m;
  if (length_m > 0.0) f.X_WC.linear() = rotation_with_z_along(d_W / length_m);
  // The midpoint as p0 + d/2 (not (p0 + p1)/2) keeps the exact endpoints for a zero-length segment.
  f.X_WC.translation() = c.p0_W + 0.5 * d_W;
  return f;
}

namespace {

/// FCL's EPA (fcl-gjk) has no iteration limit, only the absolute termination tolerance
/// `DistanceRequest::distance_tolerance`. When the axes (nearly) meet at an endpoint of one of them
/// (identical, coincident, coaxial or concentric capsules, a sphere on the other's axis, segments
/// sharing an end, a T junction), the points of the Minkowski difference's boundary nearest to the
/// origin form an arc, a circle or a sphere, not one or two points, and EPA refines all of it to
/// that tolerance: its polytope, and each iteration's linear search over it, grow without bound
/// (tenths of a second for identical capsules, minutes for concentric spheres or two segments
/// sharing an end at 45 degrees). Axes that cross inside both segments do not do this. The bound is
/// a fraction of the summed radii, so the test does not depend on the scale.
constexpr double kEpaEndpointFraction = 1e-2;

/// FCL's GJK (fcl-gjk) on capsules of (almost) no radius, bare segments: where the support
/// function of a segment ties between its two endpoints (the other shape's nearest point lies
/// over its midpoint, e.g. axis-aligned poses with exact coordinates), GJK stops at one endpoint
/// and returns the endpoint's distance, an over-estimate of up to the segment's half length with
/// status ok (1.118 m for 1 m between a point and the midpoint of a bare 1 m segment). Seen for
/// summed radii up to 6e-7 m, not at 2e-6 m; declined below 1e-4 m. Capsules of a robot are
/// centimetres thick.
constexpr double kGjkMinRadiusSum_m = 1e-4;

}  // namespace

bool fcl_gjk_declines(const Capsule& a, const Capsule& b) {
  // The smallest endpoint-to-segment distance: where the axes meet at an endpoint, it is zero.
  const double endpoint_gap_m = std::min(
      {(a.p0_W - closest_point_on_segment(a.p0_W, b)).norm(),
       (a.p1_W - closest_point_on_segment(a.p1_W, b)).norm(),
       (b.p0_W - closest_point_on_segment(b.p0_W, a)).norm(),
       (b.p1_W - closest_point_on_segment(b.p1_W, a)).norm()});
  return endpoint_gap_m <= kEpaEndpointFraction * (a.radius_m + b.radius_m) ||
         !(a.radius_m + b.radius_m >= kGjkMinRadiusSum_m);
}

namespace {


class FclBackend final : public DistanceBackend {
 public:
  enum class Solver { closed_form, gjk };

  explicit FclBackend(Solver solver)
      : solver_(solver),
        shape_a_(std::make_shared<fcl::Capsuled>(0.0, 0.0)),
        shape_b_(std::make_shared<fcl::Capsuled>(0.0, 0.0)),
        object_a_(shape_a_),
        object_b_(shape_b_) {
    // Witness points are needed for our result; this does not change which solver FCL picks.
    request_.enable_nearest_points = true;
    if (solver_ == Solver::gjk) {
      request_.enable_signed_distance = true;
      request_.gjk_solver_type = fcl::GST_LIBCCD;
    }
  }
  FclBackend(const FclBackend&) = delete;  // the objects point at this instance's shapes
  FclBackend& operator=(const FclBackend&) = delete;

  std::string_view name() const override { return solver_ == Solver::gjk ? "fcl-gjk" : "fcl"; }
  BackendCapabilities capabilities() const override {
    BackendCapabilities c;
    if (solver_ == Solver::gjk) c.check_tolerance = 5e-3;  // GJK/EPA's own termination tolerance
    return c;
  }

  std::unique_ptr<DistanceBackend> clone() const override {
    return std::make_unique<FclBackend>(solver_);
  }

 protected:
  DistanceResult do_distance(const Capsule& a, const Capsule& b) override {
    DistanceResult r;
    if (solver_ == Solver::gjk && fcl_gjk_declines(a, b)) {
      r.status = Status::failed;  // FCL's EPA would not finish in bounded time (see above)
      return r;
    }
    place(a, *shape_a_, object_a_);
    place(b, *shape_b_, object_b_);
    result_.clear();  // FCL keeps the minimum over calls unless cleared
    double d_m = 0.0;
    try {
      d_m = fcl::distance(&object_a_, &object_b_, request_, result_);
    } catch (const std::exception&) {
      r.status = Status::failed;  // FCL's GJK path throws FailedAtThisConfiguration
      return r;
    }
    return make_signed_result(d_m, closest_point_on_segment(result_.nearest_points[0], a),
                              closest_point_on_segment(result_.nearest_points[1], b), a.radius_m,
                              b.radius_m);
  }

 private:
  static void place(const Capsule& c, fcl::Capsuled& shape, fcl::CollisionObjectd& object) {
    const FclCapsuleFrame f = to_fcl_capsule(c);
    shape.radius = f.radius_m;
    shape.lz = f.length_m;
    shape.computeLocalAABB();
    object.setTransform(f.X_WC);
    object.computeAABB();
  }

  Solver solver_;
  std::shared_ptr<fcl::Capsuled> shape_a_;
  std::shared_ptr<fcl::Capsuled> shape_b_;
  fcl::CollisionObjectd object_a_;
  fcl::CollisionObjectd object_b_;
  fcl::DistanceRequestd request_;
  fcl::DistanceResultd result_;
};

}  // namespace

void register_fcl(Registry& registry) {
  registry.add({"fcl", "FCL", FCL_VERSION,
                "fcl::distance, default request: FCL's closed-form capsule-capsule distance",
                /*crash_safe=*/true, /*aborts_on_pair_sets=*/"", /*watchdog_caveat=*/""},
               [](const BackendOptions&) {
                 return std::make_unique<FclBackend>(FclBackend::Solver::closed_form);
               });
  registry.add({"fcl-gjk", "FCL", FCL_VERSION,
                "fcl::distance with signed distance on and the libccd GJK/EPA solver",
                /*crash_safe=*/false,
                "FCL's libccd EPA asserts: isOutsidePolytopeFace",
                "FCL's GJK/EPA (libccd solver) has reported a distance at or above zero for "
                "capsules that overlap, e.g. two links whose ends meet, overlapping by 0.8 mm, "
                "answered as touching (docs/results/accuracy.md, column 'missed')"},
               [](const BackendOptions&) {
                 return std::make_unique<FclBackend>(FclBackend::Solver::gjk);
               });
}

}  // namespace capwatch
