#pragma once
// The batch kernel of the exact method behind ExactBackend's batch entry points (private to the
// backend). The callers have checked the arguments: sizes match and every index is in the buffer.

#include "capwatch/core/backend.hpp"
#include "capwatch/core/capsule.hpp"
#include "capwatch/core/capsule_buffer.hpp"

#include <cstddef>
#include <cstdint>

namespace capwatch::exact_batch {

/// The buffer's arrays, as the kernel reads them: the per-capsule records (p0, d, 1/|d|^2, radius;
/// see CapsuleBuffer::RecordField) and the p1 arrays for bit-exact endpoints. The portable loop
/// reads the other arrays.
struct Arrays {
  const double* records;
  const double* p0_W[3];
  const double* p1_W[3];
  const double* d_W[3];
  const double* inv_length_sq_per_m2;
  const double* radius_m;
};

inline Arrays arrays_of(const CapsuleBuffer& b) {
  return {b.records(),
          {b.p0_W(0), b.p0_W(1), b.p0_W(2)},
          {b.p1_W(0), b.p1_W(1), b.p1_W(2)},
          {b.d_W(0), b.d_W(1), b.d_W(2)},
          b.inv_length_sq_per_m2(),
          b.radius_m()};
}

/// Where the kernel writes, one entry per pair. Points are x, y, z interleaved (the layout of an
/// array of Eigen::Vector3d). The points may be null together (distances only); axis_distance_m
/// is written only with the points, and only when it is not null.
struct Outputs {
  double* distance_m = nullptr;
  double* axis_distance_m = nullptr;
  double* point_a_W = nullptr;
  double* point_b_W = nullptr;
};

/// Runs the kernel on the target chosen at run time (SIMD build) or the portable loop.
void run(const Arrays& arrays, const PairIndex* pairs, std::size_t count, const Outputs& out);

/// The distances of `pairs` into distance_m with the result check's fast test fused into the kernel
/// (DistanceBackend::do_signed_distance_batch_fused); false, with nothing written, in a build
/// without SIMD, whose portable loop leaves the test to the check pass.
bool run_fused(const Arrays& arrays, const PairIndex* pairs, std::size_t count, double* distance_m,
               const FusedCheck& check);

}  // namespace capwatch::exact_batch
