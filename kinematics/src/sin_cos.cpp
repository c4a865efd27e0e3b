// See sin_cos.hpp for the method and its error. Compiled with -ffp-contract=off (CMakeLists.txt):
// every clone rounds every operation as written.
#include "capwatch/kinematics/sin_cos.hpp"

#include "capwatch/core/cpu_clones.hpp"

#include <bit>
#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace capwatch::kinematics {
namespace {

constexpr double kTwoOverPi = 0x1.45f306dc9c883p-1;
// 1.5 * 2^52: x + kRound rounds x to an integer (to nearest, for |x| < 2^51), held in the low bits.
constexpr double kRound = 0x1.8p52;
// pi/2 = kPio2Hi + kPio2Mid + kPio2Lo to about 1e-37 (2^-123); the first two have 31 and 32
// significant bits, so that k times them is exact for |k| < 2^21 (here |k| < 2^16).
constexpr double kPio2Hi = 0x1.921fb54400000p+0;
constexpr double kPio2Mid = 0x1.0b4611a600000p-34;
constexpr double kPio2Lo = 0x1.3198a2e037073p-69;
// (-1)^j / (2j+1)! for j = 1..8 (sine) and (-1)^j / (2j)! for j = 2..9 (cosine).
constexpr double kS3 = -0x1.5555555555555p-3, kS5 = 0x1.1111111111111p-7,
                 kS7 = -0x1.a01a01a01a01ap-13, kS9 = 0x1.71de3a556c734p-19,
                 kS11 = -0x1.ae64567f544e4p-26, kS13 = 0x1.6124613a86d09p-33,
                 kS15 = -0x1.ae7f3e733b81fp-41, kS17 = 0x1.952c77030ad4ap-49;
constexpr double kC4 = 0x1.5555555555555p-5, kC6 = -0x1.6c16c16c16c17p-10,
                 kC8 = 0x1.a01a01a01a01ap-16, kC10 = -0x1.27e4fb7789f5cp-22,
                 kC12 = 0x1.1eed8eff8d898p-29, kC14 = -0x1.93974a8c07c9dp-37,
                 kC16 = 0x1.ae7f3e733b81fp-45, kC18 = -0x1.6827863b97d97p-53;

// The vector pass over every angle; answers whether every one was in the fast range.
CAPWATCH_CPU_CLONES
bool sin_cos_fast(const double* __restrict x, std::size_t n, double* __restrict s_out,
                  double* __restrict c_out) {
  // A count, not a bool: a bool's reduction keeps the loop from vectorising.
  std::uint64_t slow = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double xi = x[i];
    slow += static_cast<std::uint64_t>(!(std::abs(xi) <= kSinCosFastRange));  // NaN is slow
    const double t = xi * kTwoOverPi + kRound;
    const double kd = t - kRound;
    const std::uint64_t k = std::bit_cast<std::uint64_t>(t);  // k mod 4 in the low two bits
    const double r = ((xi - kd * kPio2Hi) - kd * kPio2Mid) - kd * kPio2Lo;
    const double z = r * r;
    const double z2 = z * z;
    const double z4 = z2 * z2;
    const double ps = ((kS3 + z * kS5) + z2 * (kS7 + z * kS9)) +
                      z4 * ((kS11 + z * kS13) + z2 * (kS15 + z * kS17));
    // Below 2^-27 the series' correction is under half an ulp of r, so sin r rounds to r; taking r
    // there also keeps the sign of a zero (r + (r z) ps would turn -0 into +0).
    const double sin_r = std::abs(r) < 0x1p-27 ? r : r + (r * z) * ps;
    const double pc = ((kC4 + z * kC6) + z2 * (kC8 + z * kC10)) +
                      z4 * ((kC12 + z * kC14) + z2 * (kC16 + z * kC18));
    const double half_z = 0.5 * z;
    const double w = 1.0 - half_z;  // 1 - r^2/2; (1 - w) - half_z is its rounding error, exactly
    const double cos_r = w + (((1.0 - w) - half_z) + z2 * pc);
    // Quadrant k mod 4: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s).
    const std::uint64_t sb = std::bit_cast<std::uint64_t>(sin_r);
    const std::uint64_t cb = std::bit_cast<std::uint64_t>(cos_r);
    const std::uint64_t odd = std::uint64_t{0} - (k & 1);  // all ones for odd k
    const std::uint64_t sin_bits = ((sb & ~odd) | (cb & odd)) ^ ((k & 2) << 62);
    const std::uint64_t cos_bits = ((cb & ~odd) | (sb & odd)) ^ (((k + 1) & 2) << 62);
    s_out[i] = std::bit_cast<double>(sin_bits);
    c_out[i] = std::bit_cast<double>(cos_bits);
  }
  return slow == 0;
}

}  // namespace

void sin_cos(std::span<const double> x, std::span<double> sin_out, std::span<double> cos_out) {
  if (sin_out.size() != x.size() || cos_out.size() != x.size()) {
    throw std::invalid_argument("sin_cos: the outputs need one entry per angle");
  }
  if (sin_cos_fast(x.data(), x.size(), sin_out.data(), cos_out.data())) return;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!(std::abs(x[i]) <= kSinCosFastRange)) ::sincos(x[i], &sin_out[i], &cos_out[i]);
  }
}

}  // namespace capwatch::kinematics
