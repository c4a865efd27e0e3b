// Two Bullet backends on the same shapes: `bullet` goes through the collision world, as an
// application would (btCollisionWorld::contactPairTest dispatches a capsule pair to
// btConvexConvexAlgorithm, which has a closed-form capsule-capsule case); `bullet-gjk` calls the GJK
// pair detector directly, the path every other convex pair takes. Shapes and collision objects are
// created once per instance and updated in place before each query.
#include "capwatch/backends/bullet.hpp"

#include "capwatch/backends/bullet_capsule.hpp"
#include "capwatch/core/frames.hpp"

#include <BulletCollision/NarrowPhaseCollision/btGjkEpaPenetrationDepthSolver.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkPairDetector.h>
#include <BulletCollision/NarrowPhaseCollision/btPointCollector.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>
#include <LinearMath/btScalar.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

namespace capwatch {

BulletCapsule to_bullet_capsule(const Capsule& c) {
  const Eigen::Vector3d d_W = c.p1_W - c.p0_W;
  const double length_m = d_W.norm();
  BulletCapsule out;
  out.height_m = length_m;
  out.radius_m = c.radius_m;
  if (length_m > 0.0) {
    const Eigen::Matrix3d R_WC = rotation_with_z_along(d_W / length_m);
    out.X_WC.setBasis(btMatrix3x3(R_WC(0, 0), R_WC(0, 1), R_WC(0, 2), R_WC(1, 0), R_WC(1, 1),
                                  R_WC(1, 2), R_WC(2, 0), R_WC(2, 1), R_WC(2, 2)));
  }
  // p0 + d/2 rather than (p0 + p1)/2 keeps a zero-length segment's point exact.
  const Eigen::Vector3d centre_W = c.p0_W + 0.5 * d_W;
  out.X_WC.setOrigin(btVector3(centre_W.x(), centre_W.y(), centre_W.z()));
  return out;
}

namespace {

Eigen::Vector3d to_eigen(const btVector3& v) { return {v.x(), v.y(), v.z()}; }


// Rebuilds the shape at the same address (the collision object and the GJK detector keep pointers
// to it). btCapsuleShape has no radius or height setter and ignores setMargin (its margin is its
// radius), so assigning a freshly constructed shape is the in-place update; it allocates nothing.
void set_shape(const BulletCapsule& c, btCapsuleShapeZ& shape) {
  shape = btCapsuleShapeZ(c.radius_m, c.height_m);
}

DistanceResult make_bullet_result(double distance_m, const btVector3& on_a_W,
                                  const btVector3& on_b_W, const Capsule& a, const Capsule& b) {
  return make_signed_result(distance_m, closest_point_on_segment(to_eigen(on_a_W), a),
                            closest_point_on_segment(to_eigen(on_b_W), b), a.radius_m, b.radius_m);
}

// Pairs farther apart than this are not reported by contactPairTest. Large enough for any cell;
// finite so that Bullet's squared thresholds cannot overflow.
constexpr btScalar kClosestDistanceThreshold_m = 1e9;

// Keeps the deepest (smallest-distance) contact that contactPairTest reports, with its points
// ordered as (a, b) whichever way round Bullet dispatched the pair.
struct ClosestContact final : btCollisionWorld::ContactResultCallback {
  explicit ClosestContact(const btCollisionObject* a) : object_a(a) {
    m_closestDistanceThreshold = kClosestDistanceThreshold_m;
  }
  btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper* wrap0, int, int,
                           const btCollisionObjectWrapper*, int, int) override {
    if (found && cp.getDistance() >= distance_m) return 0;
    found = true;
    distance_m = cp.getDistance();
    const bool swapped = wrap0->getCollisionObject() != object_a;
    on_a_W = swapped ? cp.m_positionWorldOnB : cp.m_positionWorldOnA;
    on_b_W = swapped ? cp.m_positionWorldOnA : cp.m_positionWorldOnB;
    return 0;
  }

  const btCollisionObject* object_a;
  bool found = false;
  double distance_m = std::numeric_limits<double>::quiet_NaN();
  btVector3 on_a_W{0, 0, 0};
  btVector3 on_b_W{0, 0, 0};
};

class BulletWorldBackend final : public DistanceBackend {
 public:
  BulletWorldBackend()
      : dispatcher_(&configuration_), world_(&dispatcher_, &broadphase_, &configuration_) {
    object_a_.setCollisionShape(&shape_a_);
    object_b_.setCollisionShape(&shape_b_);
  }
  BulletWorldBackend(const BulletWorldBackend&) = delete;  // members point at each other
  BulletWorldBackend& operator=(const BulletWorldBackend&) = delete;

  std::string_view name() const override { return "bullet"; }
  BackendCapabilities capabilities() const override { return {}; }

  std::unique_ptr<DistanceBackend> clone() const override {
    return std::make_unique<BulletWorldBackend>();
  }

 protected:
  DistanceResult do_distance(const Capsule& a, const Capsule& b) override {
    place(a, shape_a_, object_a_);
    place(b, shape_b_, object_b_);
    // The objects are never added to the world: contactPairTest only needs its dispatcher.
    ClosestContact contact(&object_a_);
    world_.contactPairTest(&object_a_, &object_b_, contact);
    if (!contact.found) return {};  // status failed: Bullet reported nothing
    return make_bullet_result(contact.distance_m, contact.on_a_W, contact.on_b_W, a, b);
  }

 private:
  static void place(const Capsule& c, btCapsuleShapeZ& shape, btCollisionObject& object) {
    const BulletCapsule bc = to_bullet_capsule(c);
    set_shape(bc, shape);
    object.setWorldTransform(bc.X_WC);
  }

  btDefaultCollisionConfiguration configuration_;
  btCollisionDispatcher dispatcher_;
  btDbvtBroadphase broadphase_;
  btCollisionWorld world_;
  btCapsuleShapeZ shape_a_{0.0, 0.0};
  btCapsuleShapeZ shape_b_{0.0, 0.0};
  btCollisionObject object_a_;
  btCollisionObject object_b_;
};

class BulletGjkBackend final : public DistanceBackend {
 public:
  BulletGjkBackend() = default;
  BulletGjkBackend(const BulletGjkBackend&) = delete;  // clone() builds fresh shapes and solvers
  BulletGjkBackend& operator=(const BulletGjkBackend&) = delete;

  std::string_view name() const override { return "bullet-gjk"; }
  BackendCapabilities capabilities() const override { return {}; }

  std::unique_ptr<DistanceBackend> clone() const override {
    return std::make_unique<BulletGjkBackend>();
  }

 protected:
  DistanceResult do_distance(const Capsule& a, const Capsule& b) override {
    const BulletCapsule ca = to_bullet_capsule(a);
    const BulletCapsule cb = to_bullet_capsule(b);
    set_shape(ca, shape_a_);
    set_shape(cb, shape_b_);
    btDiscreteCollisionDetectorInterface::ClosestPointInput input;
    input.m_transformA = ca.X_WC;
    input.m_transformB = cb.X_WC;
    btPointCollector out;
    // The detector copies the shapes' margins (our radii) when it is constructed, so it is built per
    // query, on the stack: it only stores pointers and numbers.
    btGjkPairDetector detector(&shape_a_, &shape_b_, &simplex_, &epa_);
    detector.getClosestPoints(input, out, nullptr);
    if (!out.m_hasResult) return {};  // status failed: GJK and EPA both gave up
    // Bullet: the point is on B, the normal points from B to A, and distance < 0 is penetration.
    const btVector3 on_a_W = out.m_pointInWorld + out.m_normalOnBInWorld * out.m_distance;
    return make_bullet_result(out.m_distance, on_a_W, out.m_pointInWorld, a, b);
  }

 private:
  btCapsuleShapeZ shape_a_{0.0, 0.0};
  btCapsuleShapeZ shape_b_{0.0, 0.0};
  btVoronoiSimplexSolver simplex_;
  btGjkEpaPenetrationDepthSolver epa_;
};

std::string bullet_version() {
  // BT_BULLET_VERSION is major * 100 + minor, the minor in two digits (324 is 3.24, 305 is 3.05).
  const int v = btGetVersion();
  const int minor = v % 100;
  return std::to_string(v / 100) + (minor < 10 ? ".0" : ".") + std::to_string(minor) +
         " (double precision)";
}

}  // namespace

void register_bullet(Registry& registry) {
  registry.add({"bullet", "Bullet", bullet_version(),
                "btCollisionWorld::contactPairTest: Bullet's closed-form capsule-capsule case",
                /*crash_safe=*/true, /*aborts_on_pair_sets=*/"", /*watchdog_caveat=*/""},
               [](const BackendOptions&) { return std::make_unique<BulletWorldBackend>(); });
  registry.add({"bullet-gjk", "Bullet", bullet_version(),
                "btGjkPairDetector + btVoronoiSimplexSolver + btGjkEpaPenetrationDepthSolver",
                /*crash_safe=*/false, /*aborts_on_pair_sets=*/"",
                "Bullet's GJK has reported capsules that overlap as 0.64 m apart for a short "
                "capsule beside one about 1e6 m long (its error grows with the segments' length; "
                "the result check's tolerance, 1e-6 of the pair's size, lets it pass), so a GO "
                "from it does not prove clearance"},
               [](const BackendOptions&) { return std::make_unique<BulletGjkBackend>(); });
}

}  // namespace capwatch
