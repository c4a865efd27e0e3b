#pragma once
// Seeded capsule-pair sets shared by the tests, the benchmarks and the experiment sweeps.

#include "capwatch/core/io/pairs_csv.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace capwatch {

/// Endpoints uniform in the cube [-1, 1]^3 m, radii uniform in [0, 0.2] m.
std::vector<CapsulePair> random_pairs(std::size_t n, std::uint64_t seed);

/// Segment b is segment a rotated by an angle 10^u rad, u uniform in [log10(min_angle), -2], about a
/// random axis through a random point near a, then shifted by up to 0.1 m: parallel-looking pairs that
/// cross, overlap along their length or pass at a small offset; a few are exactly anti-parallel.
std::vector<CapsulePair> near_parallel_pairs(std::size_t n, std::uint64_t seed,
                                             double min_angle_rad = 1e-12);

/// Segments that cross at interior points (axis distance exactly 0 up to rounding).
std::vector<CapsulePair> crossing_pairs(std::size_t n, std::uint64_t seed);

/// Pairs whose surfaces touch: the radii sum to the segment distance of a constructed
/// configuration (perpendicular offset from an interior point or an endpoint).
std::vector<CapsulePair> touching_pairs(std::size_t n, std::uint64_t seed);

/// One or both segments of zero or near-zero length, 10^u m with u in [-15, -6].
std::vector<CapsulePair> zero_length_pairs(std::size_t n, std::uint64_t seed);

/// random_pairs shifted by a common random offset of norm offset_m.
std::vector<CapsulePair> far_pairs(std::size_t n, std::uint64_t seed, double offset_m = 1e3);

/// Capsules overlapping by a known depth (random_pairs moved together).
std::vector<CapsulePair> overlapping_pairs(std::size_t n, std::uint64_t seed);

/// A set by name: random, near_parallel, crossing, touching, zero_length, far, overlapping.
/// Throws InputError for an unknown name.
std::vector<CapsulePair> pair_set(const std::string& name, std::size_t n, std::uint64_t seed);
const std::vector<std::string>& pair_set_names();
/// Throws InputError(field) listing the known sets when `name` is not one of pair_set_names().
void check_pair_set_name(const std::string& name, const std::string& field);

}  // namespace capwatch
