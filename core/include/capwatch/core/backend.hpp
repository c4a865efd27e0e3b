#pragma once
// The narrow interface every distance backend implements.

#include "capwatch/core/capsule.hpp"
#include "capwatch/core/capsule_buffer.hpp"
#include "capwatch/core/distance_result.hpp"

#include <memory>
#include <span>
#include <string_view>

namespace capwatch {

/// What a backend can do; the conformance suite, the experiments and the result check read these.
struct BackendCapabilities {
  bool separation_distance = true;  ///< distance() returns a number for separated capsules
  bool penetration_depth = true;    ///< distance() is negative (signed) for overlapping capsules
  bool witness_points = true;       ///< closest points are reported
  bool paper_diagnostics = false;   ///< case_id, condition and mu are filled
  bool exact_arithmetic = false;    ///< extended precision oracle
  /// The answer is a distance between two points of the segments (or a library's estimate of it),
  /// so it obeys the bounds of check_result. False for the paper solver, whose case B reports a
  /// distance to an infinite line and case C a distance between chosen endpoints (its measured
  /// flaws); its results are checked for domain and consistency only.
  bool segment_distance = true;
  /// Largest error of an answer relative to the pair's size that the result check accepts in its
  /// bounds (see check_result): a gross-error bound at the backend's own termination tolerance, not
  /// the accuracy the conformance suite demands.
  double check_tolerance = 1e-6;
};

/// The one check of every backend answer, applied by DistanceBackend::distance and
/// distance_batch (callers cannot bypass it). For a result with status ok it demands:
///  - a finite distance_m in [-(r_a + r_b), kMaxAxisDistance_m] and, when reported, a finite
///    axis_distance_m in [0, kMaxAxisDistance_m] with distance_m == axis_distance_m - r_a - r_b;
///  - with witness points (capabilities().witness_points): finite points, at least axis_distance_m
///    apart (two points of the segments bound the segments' distance from above, so a larger
///    reported distance is an over-estimate; points farther apart are merely inaccurate witnesses
///    and are kept);
///  - for a segment distance (capabilities().segment_distance): the axis distance at most the
///    smallest of the four endpoint-to-endpoint distances (every pair of points of the segments is an
///    upper bound) and at least the distance of the segments' bounding spheres (a lower bound).
/// Each comparison allows tol = check_tolerance * max(1 m, largest side of the four endpoints'
/// bounding box, r_a, r_b) + 1e-12 * largest |coordinate| (rounding far from the origin). A result
/// that fails becomes status failed with every number NaN. A result with another status keeps its
/// status and diagnostics, and its distance, axis distance and points are set to NaN.
DistanceResult check_result(const Capsule& a, const Capsule& b, const BackendCapabilities& caps,
                            DistanceResult r);

/// check_result for the lean batches: the signed distance d of capsules a and b (and, when given,
/// the closest points) checked with the same bounds and tolerance; NaN when a check fails.
double check_signed_distance(const Capsule& a, const Capsule& b, const BackendCapabilities& caps,
                             double d, const Eigen::Vector3d* point_a_W = nullptr,
                             const Eigen::Vector3d* point_b_W = nullptr);

/// The result check's fast test as a backend's own batch kernel runs it
/// (DistanceBackend::do_signed_distance_batch_fused).
struct FusedCheck {
  double check_tolerance;                        ///< capabilities().check_tolerance
  void (*decide)(void* context, std::size_t i);  ///< check_result of pair i's written answer
  void* context;
};

/// One distance backend. Not thread safe: use clone() for one instance per thread. No globals.
///
/// The public queries are not virtual: they check the input against the domain (is_valid) and
/// every answer with check_result, and call the protected do_* functions that a backend
/// implements. A backend therefore sees only valid capsules and never reports an unchecked number.
class DistanceBackend {
 public:
  virtual ~DistanceBackend() = default;

  /// Registry name, as given to --backend.
  virtual std::string_view name() const = 0;
  virtual BackendCapabilities capabilities() const = 0;

  /// Distance between two capsules. An input outside the domain (!is_valid) gives status failed
  /// without calling the backend; an answer that fails check_result gives status failed.
  DistanceResult distance(const Capsule& a, const Capsule& b);

  /// The watchdog's boolean: true when the capsules, each inflated so that the sum of radii grows by
  /// inflate_m, touch or overlap, i.e. signed distance <= inflate_m. An input outside the domain, a
  /// non-finite inflate_m or a pair the backend cannot decide (status != ok) answers true: an unknown
  /// pair is treated as a contact, never as clear.
  bool intersects(const Capsule& a, const Capsule& b, double inflate_m);

  /// Batch entry point: out[i] = distance(capsules[pairs[i].a], capsules[pairs[i].b]), with the same
  /// input and result checks. out.size() must equal pairs.size(), and every index must be below
  /// capsules.size() (std::invalid_argument otherwise).
  void distance_batch(std::span<const Capsule> capsules, std::span<const PairIndex> pairs,
                      std::span<DistanceResult> out);

  /// Lean batch entry point: distance_m[i] is the signed surface distance (m) of capsules
  /// pairs[i].a and pairs[i].b of one buffer, i.e. distance(...).distance_m; NaN where there is no
  /// answer (an invalid capsule, status != ok, or an answer that fails check_signed_distance),
  /// which a watchdog must treat as a contact. distance_m.size() must equal pairs.size()
  /// (std::invalid_argument) and every index must be < capsules.size() (std::out_of_range).
  void signed_distance_batch(const CapsuleBuffer& capsules, std::span<const PairIndex> pairs,
                             std::span<double> distance_m);

  /// signed_distance_batch plus the closest points on the two segments (world frame, m), the
  /// point_a_W / point_b_W of distance(); NaN where there is no answer (and for a backend without
  /// witness points, whose distances alone are checked). Every span has one entry per pair.
  void closest_points_batch(const CapsuleBuffer& capsules, std::span<const PairIndex> pairs,
                            std::span<double> distance_m, std::span<Eigen::Vector3d> point_a_W,
                            std::span<Eigen::Vector3d> point_b_W);

  /// A fresh, independent instance with the same settings.
  virtual std::unique_ptr<DistanceBackend> clone() const = 0;

 protected:
  /// The backend's answer for two valid capsules; checked by distance().
  virtual DistanceResult do_distance(const Capsule& a, const Capsule& b) = 0;
  /// The backend's boolean for two valid capsules and a finite inflate_m. The default asks
  /// do_distance and checks the answer: true unless an ok distance is above inflate_m.
  virtual bool do_intersects(const Capsule& a, const Capsule& b, double inflate_m);
  /// The backend's batch for valid capsules and in-range indices; each result is checked by
  /// distance_batch. The default loops over do_distance; a backend may vectorise.
  virtual void do_distance_batch(std::span<const Capsule> capsules,
                                 std::span<const PairIndex> pairs, std::span<DistanceResult> out);
  /// The lean batches for a buffer of valid capsules and in-range indices; each answer is checked
  /// by the public entry point. The defaults loop over do_distance; a backend may vectorise.
  virtual void do_signed_distance_batch(const CapsuleBuffer& capsules,
                                        std::span<const PairIndex> pairs,
                                        std::span<double> distance_m);
  virtual void do_closest_points_batch(const CapsuleBuffer& capsules,
                                       std::span<const PairIndex> pairs,
                                       std::span<double> distance_m,
                                       std::span<Eigen::Vector3d> point_a_W,
                                       std::span<Eigen::Vector3d> point_b_W);

  /// do_signed_distance_batch with the fast test of the result check fused into the kernel: for
  /// each pair, the answer is written to distance_m[i], then the lanes' segment test of
  /// capwatch/core/simd/result_check_lanes-inl.h (the one the entry point's own check pass runs)
  /// decides on it with check.check_tolerance, and every pair it does not pass is handed to
  /// check.decide(check.context, i), in increasing i, which runs check_result on it. The answers
  /// are then exactly what do_signed_distance_batch and the check pass would leave, for less: the
  /// kernel has the pair's records in registers already. The default returns false (no fused
  /// kernel), and the entry point runs do_signed_distance_batch and its check pass instead. Only
  /// called for a segment-distance backend with check_tolerance >= the fast test's minimum.
  virtual bool do_signed_distance_batch_fused(const CapsuleBuffer& capsules,
                                              std::span<const PairIndex> pairs,
                                              std::span<double> distance_m,
                                              const FusedCheck& check);

 private:
  /// distance() for two valid capsules: do_distance and check_result.
  DistanceResult checked_distance(const Capsule& a, const Capsule& b);
};

}  // namespace capwatch
