#pragma once
// The result check of the lean batches over a CapsuleBuffer (private to core): the fast test of
// result_check_fast.hpp on every pair, vectorised over the buffer's 64-byte records where the build
// has SIMD (check_batch.cpp, the targets of the exact kernel, dispatched at run time) and a plain
// loop otherwise (check_batch_portable.cpp). The pairs it does not pass are handed to `decide`,
// which runs check_result on them.

#include "capwatch/core/capsule.hpp"

#include <cstddef>
#include <cstdint>

namespace capwatch::check_batch {

/// Called for pair i when the fast test does not pass it.
using Decide = void (*)(void* context, std::size_t i);

/// The fast test of pairs[0, count) of the buffer's records with the answers distance_m (and the
/// points, x, y, z interleaved, when point_a_W is not null); `decide(context, i)` for each pair
/// that does not pass, in increasing i. The indices are in range and every capsule is valid.
void run(const double* records, const PairIndex* pairs, std::size_t count, const double* distance_m,
         const double* point_a_W, const double* point_b_W, double check_tolerance, Decide decide,
         void* context);

/// The largest capsule index in pairs[0, count), 0 for none (vectorised where the build has SIMD:
/// a scalar loop costs a sizeable part of the kernel).
std::uint32_t max_pair_index(const PairIndex* pairs, std::size_t count);

}  // namespace capwatch::check_batch
