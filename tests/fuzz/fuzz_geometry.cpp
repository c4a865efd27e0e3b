// Differential check of the distance backends on two capsules decoded from the input.
//
// Inside the geometry domain (every coordinate within +-1e6 m, radii in [0, 1e6] m): `exact` and
// `reference` both answer ok and agree within 1e-12 relative, relative meaning to
// max(1 m, |d|, the largest coordinate or radius); every witness pair they report is a pair of
// points on the two segments (within the same tolerance), so its separation is an upper bound of the
// true segment distance, and it is the reported axis distance.
//
// Outside the domain (a coordinate beyond 1e6 m, a radius beyond 1e6 m or negative, a NaN or an
// infinity): once capwatch::is_valid enforces the domain, is_valid rejects one of the capsules and
// no backend answers ok. Until then (is_valid accepts a point 2e6 m away) that half is skipped: the
// backends' contract says they may assume is_valid inputs, so calling them with NaN would test
// nothing that capwatch promises.
//
// Decoding, front to back (missing bytes read as zero), byte 0 modulo 3 picks the encoding:
// 0: fourteen raw little-endian doubles (any bit pattern: NaN, inf, subnormals, 1e300);
// 1: a byte e for the scale 2^(e % 65 - 40), then fourteen int8 times it (parallel, collinear,
//    touching and crossing segments on a grid, at any size);
// 2: three raw doubles (modulo 1e6: a base point anywhere in the domain), a byte e for the scale
//    2^(e % 35 - 30), then fourteen int8 offsets times it (capsules close together far from the
//    origin). The order of the fourteen numbers: a.p0 xyz, a.p1 xyz, a.radius, then b likewise.
#include "fuzz_support.hpp"

#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/capsule.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>

namespace {

using namespace capwatch;

constexpr double kDomain_m = 1e6;
constexpr double kRelTol = 1e-12;

// The input read front to back; past its end every byte is zero.
class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  std::uint8_t byte() { return at_ < size_ ? data_[at_++] : 0; }
  std::int8_t small() { return static_cast<std::int8_t>(byte()); }
  double raw_double() {
    std::uint64_t bits = 0;
    for (int i = 0; i < 8; ++i) bits |= std::uint64_t{byte()} << (8 * i);  // little-endian
    double x;
    std::memcpy(&x, &bits, sizeof x);
    return x;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_, at_ = 0;
};

std::array<double, 14> decode(Bytes& in) {
  std::array<double, 14> v{};
  switch (in.byte() % 3) {
    case 0:
      for (double& x : v) x = in.raw_double();
      break;
    case 1: {
      const double scale = std::ldexp(1.0, in.byte() % 65 - 40);  // 2^-40 .. 2^24
      for (double& x : v) x = scale * in.small();
      break;
    }
    default: {
      std::array<double, 3> base{};
      for (double& x : base) {
        x = in.raw_double();
        x = std::isfinite(x) ? std::fmod(x, kDomain_m) : 0.0;
      }
      const double scale = std::ldexp(1.0, in.byte() % 35 - 30);  // 2^-30 .. 2^4
      for (std::size_t i = 0; i < v.size(); ++i) {
        const std::size_t pos = i % 7;  // 0..5 the endpoints' coordinates, 6 the radius
        const double offset = scale * in.small();
        v[i] = pos == 6 ? std::abs(offset) : base[pos % 3] + offset;
      }
      break;
    }
  }
  return v;
}

Capsule capsule(const std::array<double, 14>& v, std::size_t at) {
  return {{v[at], v[at + 1], v[at + 2]}, {v[at + 3], v[at + 4], v[at + 5]}, v[at + 6]};
}

bool in_domain(const Capsule& c) {
  const auto inside = [](double x) { return std::abs(x) <= kDomain_m; };  // false for NaN
  return c.p0_W.unaryExpr(inside).all() && c.p1_W.unaryExpr(inside).all() &&
         c.radius_m >= 0.0 && c.radius_m <= kDomain_m;
}

double size_of(const Capsule& c) {
  return std::max({c.p0_W.cwiseAbs().maxCoeff(), c.p1_W.cwiseAbs().maxCoeff(), c.radius_m});
}

void fail_pair(const char* what, const Capsule& a, const Capsule& b, const DistanceResult& r,
               double truth_m, double tol_m) {
  char buf[640];
  std::snprintf(buf, sizeof buf,
                "%s: a (%.17g,%.17g,%.17g)-(%.17g,%.17g,%.17g) r %.17g, b (%.17g,%.17g,%.17g)-"
                "(%.17g,%.17g,%.17g) r %.17g: axis %.17g, reference %.17g, tolerance %.3g",
                what, a.p0_W.x(), a.p0_W.y(), a.p0_W.z(), a.p1_W.x(), a.p1_W.y(), a.p1_W.z(),
                a.radius_m, b.p0_W.x(), b.p0_W.y(), b.p0_W.z(), b.p1_W.x(), b.p1_W.y(), b.p1_W.z(),
                b.radius_m, r.axis_distance_m, truth_m, tol_m);
  fuzz::fail(buf);
}

// A result's witness pair lies on the segments, is as far apart as its axis distance, and is no
// closer than the true distance; its surface distance is the axis distance minus the radii.
void check_witnesses(const char* name, const Capsule& a, const Capsule& b, const DistanceResult& r,
                     double truth_m, double tol_m) {
  if (!r.ok()) fail_pair((std::string(name) + " is not ok inside the domain").c_str(), a, b, r,
                         truth_m, tol_m);
  const double on_a = (r.point_a_W - closest_point_on_segment(r.point_a_W, a)).norm();
  const double on_b = (r.point_b_W - closest_point_on_segment(r.point_b_W, b)).norm();
  if (!(on_a <= tol_m && on_b <= tol_m)) {
    fail_pair((std::string(name) + ": a witness point is off its segment").c_str(), a, b, r,
              truth_m, tol_m);
  }
  const double apart = (r.point_a_W - r.point_b_W).norm();
  if (!(apart >= truth_m - tol_m)) {
    fail_pair((std::string(name) + ": witnesses closer than the true distance").c_str(), a, b, r,
              truth_m, tol_m);
  }
  if (!(std::abs(apart - r.axis_distance_m) <= tol_m)) {
    fail_pair((std::string(name) + ": witnesses not axis_distance apart").c_str(), a, b, r,
              truth_m, tol_m);
  }
  if (!(std::abs(r.distance_m - (r.axis_distance_m - a.radius_m - b.radius_m)) <= tol_m)) {
    fail_pair((std::string(name) + ": distance is not axis distance minus radii").c_str(), a, b,
              r, truth_m, tol_m);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static ExactBackend exact;
  static ReferenceBackend reference;
  // True once is_valid enforces the domain (a point 2e6 m away is then invalid).
  static const bool domain_enforced = !is_valid(Capsule{{2e6, 0.0, 0.0}, {0.0, 0.0, 0.0}, 0.1});

  Bytes in(data, size);
  const std::array<double, 14> v = decode(in);
  const Capsule a = capsule(v, 0), b = capsule(v, 7);

  if (in_domain(a) && in_domain(b)) {
    fuzz::check(is_valid(a) && is_valid(b), "is_valid rejects a capsule inside the domain");
    const DistanceResult rf = reference.distance(a, b);
    const DistanceResult ex = exact.distance(a, b);
    const double truth_m = rf.axis_distance_m;
    const double tol_m =
        kRelTol * std::max({1.0, std::abs(truth_m), size_of(a), size_of(b)});
    check_witnesses("reference", a, b, rf, truth_m, tol_m);
    check_witnesses("exact", a, b, ex, truth_m, tol_m);
    if (!(std::abs(ex.axis_distance_m - truth_m) <= tol_m)) {
      fail_pair("exact and reference disagree", a, b, ex, truth_m, tol_m);
    }
    return 0;
  }
  if (!domain_enforced) return 0;
  fuzz::check(!is_valid(a) || !is_valid(b), "is_valid accepts a capsule outside the domain");
  fuzz::check(!exact.distance(a, b).ok(), "exact answers ok outside the domain");
  fuzz::check(!reference.distance(a, b).ok(), "reference answers ok outside the domain");
  return 0;
}
