// sin_cos(): the sines and cosines of the cycle's forward kinematics (sin_cos.hpp). What it must
// hold: within 2 ulp of the C library on the angles joints take and far beyond, the C library's own
// answer outside its fast range, exact symmetry, and the same bits whatever the length of the call
// (whole vectors, the remainder and one angle at a time all round alike).
#include "capwatch/core/rng.hpp"
#include "capwatch/kinematics/sin_cos.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ios>
#include <limits>
#include <numbers>
#include <vector>

namespace {

using capwatch::Rng;
using capwatch::kinematics::kSinCosFastRange;
using capwatch::kinematics::sin_cos;

// |a - b| in units of the last place of b: the smaller spacing of doubles beside |b| (at a power of
// two the one below, so that a difference there is not counted as half of what it is).
double ulps(double a, double b) {
  const double m = std::abs(b);
  const double above = std::nextafter(m, std::numeric_limits<double>::infinity()) - m;
  const double below = m > 0.0 ? m - std::nextafter(m, 0.0) : above;
  return std::abs(a - b) / std::min(above, below);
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
  // The doubles nearest k pi/4 (from k pi/4 in long double) and their neighbours: every k up to
  // 2000, then a spread of k up to the fast range's end, where the reduction has most to cancel.
  const auto around = [&x](long k) {
    constexpr long double kQuarterPi = std::numbers::pi_v<long double> / 4;
    double v = static_cast<double>(static_cast<long double>(k) * kQuarterPi);
    for (int step = 0; step < 4; ++step) v = std::nextafter(v, -1e9);
    for (int step = 0; step < 9; ++step, v = std::nextafter(v, 1e9)) x.push_back(v);
  };
  for (long k = -2000; k <= 2000; ++k) around(k);
  for (long k = 2001; k < 127000; k += 97) {
    around(k);
    around(-k);
  }
  x.push_back(0x1.6c6cbc45dc8dep+5);  // within 6.2e-19 of 29 pi/2: the nearest below 1e5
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
  EXPECT_LE(all.absolute, 1.2e-16);
  // Not trivially the C library itself: the two differ somewhere.
  std::size_t differing = 0;
  for (std::size_t i = 0; i < x.size(); ++i) differing += ours.s[i] != std::sin(x[i]);
  EXPECT_GT(differing, 0u);
}

TEST(SinCos, KnownBitsThatEveryCpuLevelComputes) {
  // Known answers: the bits sin_cos gave when it was written, the same from the baseline, the
  // x86-64-v3 and the x86-64-v4 clones and from clang (checked then), the last two with the
  // series in Estrin's scheme. A build that fuses a*b + c (without -ffp-contract=off), sums the
  // series in another order or changes a constant changes them.
  struct Known {
    double x;
    std::uint64_t sin_bits, cos_bits;
  };
  const Known known[] = {
      {0x1.999999999999ap-4, 0x3fb98eaecb8bcb2cu, 0x3fefd712f9a817c1u},
      {0x1p+0, 0x3feaed548f090ceeu, 0x3fe14a280fb5068cu},
      {-0x1.4p+1, 0xbfe326af0dcfcab0u, 0xbfe9a2f7ef858b7du},
      {0x1.921f9f01b866ep+1, 0x3ec6428a6aa44cd1u, 0xbfefffffffff8420u},
      {0x1.f99999999999ap+2, 0x3feff753d53a5fa9u, 0xbfa78d9732562aabu},
      {-0x1.34a456d5cfaadp+10, 0xbfb3fa00084ee3ddu, 0xbfefe7053dc31387u},
      {0x1.869fe66666666p+16, 0x3fc152d095f16415u, 0xbfefb4a09c5331fdu},
      {0x1.6c6cbc45dc8dep+5, 0x3ff0000000000000u, 0xbc26d61b58c99c43u},
      {0x1.8p-30, 0x3e18000000000000u, 0x3ff0000000000000u},
      // Two where the series summed by Horner's rule gives another last bit (sin ...0601, cos
      // ...056a): these pin Estrin's scheme.
      {0x1.000000000000ap-1, 0x3fdeaee8744b0602u, 0x3fec1528065b7d4bu},
      {0x1.00000000000acp+0, 0x3feaed548f090da8u, 0x3fe14a280fb5056bu},
  };
  std::vector<double> x;
  for (const Known& k : known) x.push_back(k.x);
  // Padded to whole vectors and beyond, so that the vector path and the remainder both answer.
  const std::size_t count = x.size();
  for (int i = 0; i < 2; ++i) {
    x.insert(x.end(), x.begin(), x.begin() + static_cast<std::ptrdiff_t>(count));
  }
  const SinCos ours = run(x);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const Known& k = known[i % count];
    EXPECT_EQ(std::bit_cast<std::uint64_t>(ours.s[i]), k.sin_bits) << std::hexfloat << k.x;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(ours.c[i]), k.cos_bits) << std::hexfloat << k.x;
  }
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
    ASSERT_EQ(std::bit_cast<std::uint64_t>(minus_x.s[i]),
              std::bit_cast<std::uint64_t>(-plus_x.s[i]))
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
