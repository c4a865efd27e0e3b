#pragma once
// A seeded generator whose streams are identical on every platform and standard library: the
// distributions of <random> are implementation-defined, so capwatch draws its own from raw bits.

#include <Eigen/Core>

#include <cstdint>
#include <random>

namespace capwatch {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n).
  std::uint64_t below(std::uint64_t n) { return engine_() % n; }
  Eigen::Vector3d in_cube(double half_width) {
    return {uniform(-half_width, half_width), uniform(-half_width, half_width),
            uniform(-half_width, half_width)};
  }
  /// Uniform on the unit sphere (normalised Gaussian via Box-Muller on our own uniforms).
  Eigen::Vector3d unit_vector();

 private:
  std::mt19937_64 engine_;
};

}  // namespace capwatch
