// The oracle of DESIGN §2: min over the interior stationary point (when it lies inside the unit
// square, polished by projection, see below) and the four endpoint-to-segment distances, all in
// quad precision (113-bit significand).
// The double inputs convert to quad exactly, and the differences of two doubles are exact in quad
// unless their exponents differ by more than ~60, so the only rounding is quad's own (~1e-34
// relative). Each candidate is evaluated at its own parameters, so even where the 2x2 system is
// ill-conditioned in quad (angles below ~1e-16 rad) the candidate is a real pair of points and the
// boundary candidates, exact there, decide.
#include "capwatch/backends/reference.hpp"

#include <quadmath.h>

#include <array>

namespace capwatch {
namespace {

using quad = __float128;
using V = std::array<quad, 3>;

V to_quad(const Eigen::Vector3d& v) { return {quad(v.x()), quad(v.y()), quad(v.z())}; }
V sub(const V& a, const V& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
quad dot(const V& a, const V& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V along(const V& p, const V& d, quad t) { return {p[0] + t * d[0], p[1] + t * d[1], p[2] + t * d[2]}; }

quad clamp01(quad t) { return t < 0 ? quad(0) : (t > 1 ? quad(1) : t); }

quad project(const V& x, const V& p0, const V& d, quad dd) {
  if (dd == 0) return 0;
  return clamp01(dot(sub(x, p0), d) / dd);
}

}  // namespace

DistanceResult ReferenceBackend::do_distance(const Capsule& a, const Capsule& b) {
  const V a0 = to_quad(a.p0_W), a1 = to_quad(a.p1_W);
  const V b0 = to_quad(b.p0_W), b1 = to_quad(b.p1_W);
  const V da = sub(a1, a0), db = sub(b1, b0);
  const quad aa = dot(da, da), bb = dot(db, db);

  quad best_s = 0, best_t = 0;
  quad best_d2 = -1;
  V best_pa{}, best_pb{};
  auto consider = [&](quad s, quad t) {
    const V pa = along(a0, da, s);
    const V pb = along(b0, db, t);
    const V w = sub(pa, pb);
    const quad d2 = dot(w, w);
    if (best_d2 < 0 || d2 < best_d2) {
      best_d2 = d2;
      best_s = s;
      best_t = t;
      best_pa = pa;
      best_pb = pb;
    }
  };

  consider(0, project(a0, b0, db, bb));
  consider(1, project(a1, b0, db, bb));
  consider(project(b0, a0, da, aa), 0);
  consider(project(b1, a0, da, aa), 1);

  // Interior stationary point of |a0 + s da - b0 - t db|^2 from the normal equations.
  const V w0 = sub(a0, b0);
  const quad ab = dot(da, db), aw = dot(da, w0), bw = dot(db, w0);
  const quad den = aa * bb - ab * ab;
  if (den > 0) {
    const quad s = (ab * bw - bb * aw) / den;
    const quad t = (aa * bw - ab * aw) / den;
    if (s >= 0 && s <= 1 && t >= 0 && t <= 1) {
      consider(s, t);
      // The normal equations have condition ~1/sin^2(angle): at 1e-11 rad even quad leaves s and t
      // each ~1e-12 off, and the pair then sits off the narrow valley of the distance function by
      // ~1e-12 m. Projecting back (exact one-dimensional minimisations, well conditioned) lands on
      // the valley floor, where the remaining error only moves along it, at slope sin(angle).
      const quad tp = project(along(a0, da, s), b0, db, bb);
      const quad sp = project(along(b0, db, tp), a0, da, aa);
      consider(s, tp);
      consider(sp, project(along(a0, da, sp), b0, db, bb));
    }
  }

  DistanceResult r;
  r.point_a_W = Eigen::Vector3d(double(best_pa[0]), double(best_pa[1]), double(best_pa[2]));
  r.point_b_W = Eigen::Vector3d(double(best_pb[0]), double(best_pb[1]), double(best_pb[2]));
  // Endpoints are reported bit-exactly.
  if (best_s == 0) r.point_a_W = a.p0_W;
  if (best_s == 1) r.point_a_W = a.p1_W;
  if (best_t == 0) r.point_b_W = b.p0_W;
  if (best_t == 1) r.point_b_W = b.p1_W;
  const quad axis = sqrtq(best_d2);
  r.axis_distance_m = double(axis);
  r.distance_m = double(axis - quad(a.radius_m) - quad(b.radius_m));
  r.status = Status::ok;
  return r;
}

std::unique_ptr<DistanceBackend> ReferenceBackend::clone() const {
  return std::make_unique<ReferenceBackend>(*this);
}

void register_reference(Registry& registry) {
  registry.add({"reference", "libquadmath", "__float128 (113-bit significand)",
                "the oracle: boundary candidates and interior stationary point in quad precision",
                /*crash_safe=*/true, /*aborts_on_pair_sets=*/"", /*watchdog_caveat=*/""},
               [](const BackendOptions&) { return std::make_unique<ReferenceBackend>(); });
}

}  // namespace capwatch
