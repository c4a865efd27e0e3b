#pragma once
// The narrow interface every distance backend implements.

#include "capwatch/core/capsule.hpp"
#include "capwatch/core/capsule_buffer.hpp"
#include "capwatch/core/distance_result.hpp"

#include <memory>
#include <span>
#include <string_view>

namespace capwatch {

/// What a backend can do; the conformance suite and the experiments read these flags.
struct BackendCapabilities {
  bool separation_distance = true;  ///< distance() returns a number for separated capsules
  bool penetration_depth = true;    ///< distance() is negative (signed) for overlapping capsules
  bool witness_points = true;       ///< closest points are reported
  bool paper_diagnostics = false;   ///< case_id, condition and mu are filled
  bool exact_arithmetic = false;    ///< extended precision oracle
};

/// One distance backend. Not thread safe: use clone() for one instance per thread. No globals.
class DistanceBackend {
 public:
  virtual ~DistanceBackend() = default;

  /// Registry name, as given to --backend.
  virtual std::string_view name() const = 0;
  virtual BackendCapabilities capabilities() const = 0;

  /// Distance between two capsules. The inputs must satisfy is_valid(); a backend does not check.
  virtual DistanceResult distance(const Capsule& a, const Capsule& b) = 0;

  /// The watchdog's boolean: true when the capsules, each inflated so that the sum of radii grows by
  /// inflate_m, touch or overlap, i.e. signed distance <= inflate_m. A backend that cannot decide
  /// (status != ok) answers true: an unknown pair is treated as a contact, never as clear.
  virtual bool intersects(const Capsule& a, const Capsule& b, double inflate_m);

  /// Batch entry point: out[i] = distance(capsules[pairs[i].a], capsules[pairs[i].b]).
  /// out.size() must equal pairs.size(). The default loops; a backend may vectorise.
  virtual void distance_batch(std::span<const Capsule> capsules, std::span<const PairIndex> pairs,
                              std::span<DistanceResult> out);

  /// Lean batch entry point: distance_m[i] is the signed surface distance (m) of capsules
  /// pairs[i].a and pairs[i].b of one buffer, i.e. distance(...).distance_m; NaN where the backend
  /// has no answer (status != ok), which a watchdog must treat as a contact. distance_m.size() must
  /// equal pairs.size() (std::invalid_argument) and every index must be < capsules.size()
  /// (std::out_of_range). The default loops over distance(); a backend may vectorise.
  virtual void signed_distance_batch(const CapsuleBuffer& capsules,
                                     std::span<const PairIndex> pairs,
                                     std::span<double> distance_m);

  /// signed_distance_batch plus the closest points on the two segments (world frame, m), the
  /// point_a_W / point_b_W of distance(); NaN where the backend has no answer. Every span has one
  /// entry per pair.
  virtual void closest_points_batch(const CapsuleBuffer& capsules, std::span<const PairIndex> pairs,
                                    std::span<double> distance_m,
                                    std::span<Eigen::Vector3d> point_a_W,
                                    std::span<Eigen::Vector3d> point_b_W);

  /// A fresh, independent instance with the same settings.
  virtual std::unique_ptr<DistanceBackend> clone() const = 0;
};

}  // namespace capwatch
