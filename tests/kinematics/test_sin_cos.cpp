// sin_cos(): the sines and cosines of the cycle's forward kinematics (sin_cos.hpp). What it must
// hold: within 2 ulp of the C library on the angles joints take and far beyond, the C library's own
// answer outside its fast range, exact symmetry, and the same bits whatever the length of the call
// (whole vectors, the remainder and one angle at a time all round alike).
#include "capwatch/core/rng.hpp"
#include "capwatch/kinematics/sin_cos.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numbers>
#include <vector>

namespace {

using capwatch::Rng;
using capwatch::kinematics::kSinCosFastRange;
using capwatch::kinematics::sin_cos;

// |a - b| in units of the last place of b (the spacing of doubles at |b|).
double ulps(double a, double b) {
  const double spacing = std::nextafter(std::abs(b), std::numeric_limits<double>::infinity()) -
                         std::abs(b);
  return std::abs(a - b) / spacing;
}

struct SinCos {
  std::vector<double> s, c;
};

SinCos run(const std::vector<double>& x) {
  SinCos out{std::vector<double>(x.size()), std::vector<double>(x.size())};
  sin_cos(x, out.s, out.c);
  return out;
}

// Seeded angles: joint ranges (|x| <= 8 rad), the whole fast range, and the neighbourhoods of the
// multiples of pi/4 (quadrant borders and the ends of the polynomials' interval), where reduction
// and quadrant choice are hardest.
std::vector<double> test_angles() {
  Rng rng(20261223);
  std::vector<double> x;
  for (int i = 0; i < 400000; ++i) x.push_back(rng.uniform(-8.0, 8.0));
  for (int i = 0; i < 100000; ++i) x.push_back(rng.uniform(-kSinCosFastRange, kSinCosFastRange));
  for (int k = -2000; k <= 2000; ++k) {
    double v = k * (std::numbers::pi / 4.0);
    for (int step = 0; step < 4; ++step) v = std::nextafter(v, -1e9);
    for (int step = 0; step < 9; ++step, v = std::nextafter(v, 1e9)) x.push_back(v);
  }
  x.push_back(0.0);
  x.push_back(-0.0);
  x.push_back(1e-300);
  x.push_back(std::numeric_limits<double>::denorm_min());
  return x;
}

// The largest difference from the C library in ulp of its value, over angles with |x| <= max_abs.
struct Worst {
  double sin_ulps = 0.0, cos_ulps = 0.0, absolute = 0.0;
  std::size_t angles = 0;
};
Worst worst_against_c_library(const std::vector<double>& x, const SinCos& ours, double max_abs) {
  Worst w;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!(std::abs(x[i]) <= max_abs)) continue;
    double s = 0.0, c = 0.0;
    ::sincos(x[i], &s, &c);
    w.sin_ulps = std::max(w.sin_ulps, ulps(ours.s[i], s));
    w.cos_ulps = std::max(w.cos_ulps, ulps(ours.c[i], c));
    w.absolute = std::max({w.absolute, std::abs(ours.s[i] - s), std::abs(ours.c[i] - c)});
    ++w.angles;
  }
  std::printf("|x| <= %g: worst sin %.2f ulp, cos %.2f ulp, %.3g absolute, over %zu angles\n",
              max_abs, w.sin_ulps, w.cos_ulps, w.absolute, w.angles);
  return w;
}

TEST(SinCos, AgreesWithTheCLibraryToOneUlpOnJointAnglesAndTwoBeyond) {
  const std::vector<double> x = test_angles();
  const SinCos ours = run(x);
  // Joint angles (a revolute joint's range is at most a few turns): reduction by one or two
  // quadrants, one rounding of the series.
  const Worst joints = worst_against_c_library(x, ours, 8.0);
  EXPECT_GT(joints.angles, 400000u);
  EXPECT_LE(joints.sin_ulps, 1.0);
  EXPECT_LE(joints.cos_ulps, 1.0);
  EXPECT_LE(joints.absolute, 1.2e-16);
  // The whole fast range: the reduction's own rounding adds up to one more.
  const Worst all = worst_against_c_library(x, ours, kSinCosFastRange);
  EXPECT_LE(all.sin_ulps, 2.0);
  EXPECT_LE(all.cos_ulps, 2.0);
  EXPECT_LE(all.absolute, 2.3e-16);
  // Not trivially the C library itself: the two differ somewhere.
  std::size_t differing = 0;
  for (std::size_t i = 0; i < x.size(); ++i) differing += ours.s[i] != std::sin(x[i]);
  EXPECT_GT(differing, 0u);
}

TEST(SinCos, OutsideItsRangeItIsTheCLibrary) {
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<double> x = {kSinCosFastRange * (1 + 1e-15), -3e7, 1e300, -1e300, inf, -inf,
                                 std::numeric_limits<double>::quiet_NaN(), 1.0};
  const SinCos ours = run(x);
  for (std::size_t i = 0; i + 1 < x.size(); ++i) {
    double s = 0.0, c = 0.0;
    ::sincos(x[i], &s, &c);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(ours.s[i]), std::bit_cast<std::uint64_t>(s)) << x[i];
    EXPECT_EQ(std::bit_cast<std::uint64_t>(ours.c[i]), std::bit_cast<std::uint64_t>(c)) << x[i];
  }
  // An angle in range beside them keeps its own answer.
  EXPECT_NEAR(ours.s.back(), std::sin(1.0), 2.3e-16);
}

TEST(SinCos, IsOddAndEvenBitForBit) {
  std::vector<double> x = test_angles();
  std::vector<double> minus(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) minus[i] = -x[i];
  const SinCos plus_x = run(x), minus_x = run(minus);
  for (std::size_t i = 0; i < x.size(); ++i) {
    ASSERT_EQ(std::bit_cast<std::uint64_t>(minus_x.s[i]), std::bit_cast<std::uint64_t>(-plus_x.s[i]))
        << x[i];
    ASSERT_EQ(std::bit_cast<std::uint64_t>(minus_x.c[i]), std::bit_cast<std::uint64_t>(plus_x.c[i]))
        << x[i];
  }
}

TEST(SinCos, EveryLengthGivesTheBitsOfOneAngleAtATime) {
  Rng rng(7);
  for (std::size_t n = 0; n <= 70; ++n) {
    std::vector<double> x(n);
    for (double& v : x) v = rng.uniform(-7.0, 7.0);
    const SinCos all = run(x);
    for (std::size_t i = 0; i < n; ++i) {
      const SinCos one = run({x[i]});
      ASSERT_EQ(std::bit_cast<std::uint64_t>(all.s[i]), std::bit_cast<std::uint64_t>(one.s[0]));
      ASSERT_EQ(std::bit_cast<std::uint64_t>(all.c[i]), std::bit_cast<std::uint64_t>(one.c[0]));
    }
  }
}

TEST(SinCos, RefusesOutputsOfAnotherLength) {
  std::vector<double> x(3), s(3), c(2);
  EXPECT_THROW(sin_cos(x, s, c), std::invalid_argument);
}

}  // namespace
