#pragma once
// Sine and cosine of many angles at once, for the forward kinematics of a watchdog cycle.
//
// The C library's sincos() costs about as much per joint as the rest of a joint's transform, and
// it is one call per angle. sin_cos() takes every angle of a cell's chains in one call, in vectors
// as wide as the CPU has (cpu_clones.hpp), and computes the same bits on every CPU and in every
// clone: IEEE additions and multiplications in a fixed order and bit operations, nothing fused.
//
// Method. k = the integer nearest x * 2/pi (by adding and subtracting 1.5 * 2^52, whose sum holds k
// in its low bits), r = x - k pi/2 with pi/2 in three parts (Cody and Waite), the first two with
// at most 32 significant bits so that k times them is exact for |k| < 2^21; then the Taylor series
// of sin and cos on |r| <= pi/4 (+ rounding), truncated where the next term is below 1e-19, each
// correction polynomial in z = r^2 (eight terms) summed in Estrin's scheme (pairs, then pairs of
// pairs with z^2 and z^4: three dependent multiply-adds instead of Horner's seven, the same error
// bounds in the test), the cosine's leading 1 - r^2/2 with its rounding error added back; k mod 4
// picks the quadrant.
// Error (tests/kinematics/test_sin_cos.cpp: seeded angles against the C library): within 1 unit in
// the last place of the C library's value for |x| <= 8 rad (joint angles), within 2 for
// |x| <= kSinCosFastRange, where the reduction's own rounding adds one; below 1.2e-16 in absolute
// terms. A forward kinematics through it moves a capsule point by well under 1e-14 m. Below 2^-27
// sin x is x itself (signed zeros kept). Angles beyond the range, and NaN or infinite ones, go to
// the C library's sincos.

#include <cstddef>
#include <span>

namespace capwatch::kinematics {

/// |x| up to which sin_cos() reduces the angle itself (rad); beyond, it calls the C library.
inline constexpr double kSinCosFastRange = 1e5;

/// sin_out[i] = sin(x[i]), cos_out[i] = cos(x[i]) for every i (spans of equal size; the outputs may
/// not overlap the input). Allocation-free.
void sin_cos(std::span<const double> x, std::span<double> sin_out, std::span<double> cos_out);

}  // namespace capwatch::kinematics
