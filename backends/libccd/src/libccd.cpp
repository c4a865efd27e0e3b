// libccd sees a capsule only through its support function (a segment's farthest endpoint plus the
// radius along the direction), so the conversion and the support function are all the geometry here.
//
// Why the two queries give what they give: the Minkowski difference of two capsules is the
// Minkowski difference P of their segments (a parallelogram, flat) grown by the sum of the radii R.
// Its penetration depth (the distance from the origin to its boundary) is therefore R - dist(0, P),
// i.e. minus our signed distance, even when the segments cross (P is flat, so leaving it
// perpendicular to its plane costs exactly R). For separated capsules libccd has no query at all.
#include "capwatch/backends/libccd.hpp"

#include <ccd/ccd.h>

#include <algorithm>
#include <cmath>
#include <memory>

namespace capwatch {

static_assert(sizeof(ccd_real_t) == sizeof(double), "libccd must be its double-precision build");

LibccdCapsule to_libccd_capsule(const Capsule& c, double radius_m) {
  LibccdCapsule out;
  out.half_axis_W = 0.5 * (c.p1_W - c.p0_W);
  out.centre_W = c.p0_W + out.half_axis_W;
  out.radius_m = radius_m;
  return out;
}

Eigen::Vector3d support_W(const LibccdCapsule& c, const Eigen::Vector3d& dir_W) {
  const Eigen::Vector3d end_W = c.half_axis_W.dot(dir_W) >= 0.0
                                    ? Eigen::Vector3d(c.centre_W + c.half_axis_W)
                                    : Eigen::Vector3d(c.centre_W - c.half_axis_W);
  const double n = dir_W.norm();
  if (n == 0.0) return end_W;
  return end_W + (c.radius_m / n) * dir_W;
}

namespace {

void capsule_support(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto* c = static_cast<const LibccdCapsule*>(obj);
  const Eigen::Vector3d s_W = support_W(*c, Eigen::Vector3d(dir->v[0], dir->v[1], dir->v[2]));
  out->v[0] = s_W.x();
  out->v[1] = s_W.y();
  out->v[2] = s_W.z();
}

// GJK on round shapes converges only asymptotically near touching; the cap bounds the latency of a
// query. Reaching it makes libccd answer "no intersection", which the accuracy command counts.
constexpr unsigned long kMaxIterations = 1000;
// EPA stops when a new support point improves the polytope by less than this (metres). libccd's
// default (1e-4) would dominate every error figure; much smaller values cost polytope growth on the
// round caps for little gain.
constexpr double kEpaTolerance_m = 1e-6;

class LibccdBackend final : public DistanceBackend {
 public:
  LibccdBackend() {
    CCD_INIT(&ccd_);
    ccd_.support1 = capsule_support;
    ccd_.support2 = capsule_support;
    ccd_.max_iterations = kMaxIterations;
    ccd_.epa_tolerance = kEpaTolerance_m;
  }

  std::string_view name() const override { return "libccd"; }

  BackendCapabilities capabilities() const override {
    BackendCapabilities c;
    c.separation_distance = false;
    c.penetration_depth = true;
    c.witness_points = false;  // EPA gives a contact position and direction, not segment points
    c.check_tolerance = 5e-3;  // EPA's own termination tolerance dominates
    return c;
  }

  std::unique_ptr<DistanceBackend> clone() const override {
    return std::make_unique<LibccdBackend>(*this);
  }

 protected:
  /// Overlapping capsules: ok, distance_m = -depth from GJK+EPA, points NaN (no witness points).
  /// Separated capsules: Status::unsupported with every number NaN.
  DistanceResult do_distance(const Capsule& a, const Capsule& b) override {
    const LibccdCapsule ca = to_libccd_capsule(a, a.radius_m);
    const LibccdCapsule cb = to_libccd_capsule(b, b.radius_m);
    ccd_real_t depth_m = 0.0;
    ccd_vec3_t dir;
    ccd_vec3_t pos;
    const int rc = ccdGJKPenetration(&ca, &cb, &ccd_, &depth_m, &dir, &pos);
    DistanceResult r;
    if (rc == -1) {
      r.status = Status::unsupported;  // not intersecting: libccd has no separation distance
      return r;
    }
    if (rc != 0 || !std::isfinite(depth_m)) {
      r.status = Status::failed;  // -2: libccd could not allocate its polytope
      return r;
    }
    r.distance_m = -depth_m;
    r.axis_distance_m = a.radius_m + b.radius_m - depth_m;
    r.status = Status::ok;
    return r;
  }

  /// GJK's boolean on the capsules with their radii grown so that their sum grows by inflate_m.
  /// Only the sum of the radii matters (see the top of the file), so when inflate_m is negative the
  /// shrinking is moved between the two radii to keep both non-negative.
  bool do_intersects(const Capsule& a, const Capsule& b, double inflate_m) override {
    const double total_m = a.radius_m + b.radius_m + inflate_m;
    if (total_m < 0.0) return false;  // the segment distance can never be negative
    const double ra_m = std::clamp(a.radius_m + 0.5 * inflate_m, 0.0, total_m);
    const LibccdCapsule ca = to_libccd_capsule(a, ra_m);
    const LibccdCapsule cb = to_libccd_capsule(b, total_m - ra_m);
    return ccdGJKIntersect(&ca, &cb, &ccd_) == 1;
  }

 private:
  ccd_t ccd_;
};

}  // namespace

void register_libccd(Registry& registry) {
  // libccd's headers define no version macro (checked: ccd/ccd.h, ccd/config.h, ccd/vec3.h,
  // ccd/compiler.h, ccd/quat.h, ccd/ccd_export.h); its config.h only says it is the double build.
  registry.add({"libccd", "libccd", "2.1 (Debian package; no version macro in headers), double",
                "ccdGJKIntersect for intersects(); ccdGJKPenetration (GJK+EPA) depth for overlaps; "
                "no separation distance",
                /*crash_safe=*/false, /*aborts_on_pair_sets=*/"",
                "libccd's GJK has answered 'no intersection' for capsules that overlap, e.g. two "
                "links whose ends meet, overlapping by 0.8 mm, and near-parallel pairs "
                "(docs/results/accuracy.md, column 'missed')"},
               [](const BackendOptions&) { return std::make_unique<LibccdBackend>(); });
}

}  // namespace capwatch
