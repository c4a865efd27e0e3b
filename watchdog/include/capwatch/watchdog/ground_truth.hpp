#pragma once
// The ground truth a watchdog is judged against: when do two watched capsules first touch?

#include "capwatch/core/capsule.hpp"
#include "capwatch/kinematics/cell.hpp"
#include "capwatch/watchdog/trajectory.hpp"

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace capwatch {

/// The first sample of a trajectory that the ground truth cannot judge: one outside the joint
/// domain the watchdog accepts (first_invalid_joint: a non-finite value, whose pose is unknown, or
/// one beyond a joint limit, a pose the robot cannot take). Between the sample before it and the
/// next judged one the motion is unknown, so the ground truth ends at the sample before it.
struct UnjudgedSample {
  std::size_t index = 0;  ///< of the sample in the trajectory
  std::string detail;     ///< the first offending joint, as the watchdog reports it ("r1.q1=nan")
};
std::optional<UnjudgedSample> first_unjudged_sample(const kinematics::Cell& cell,
                                                    const Trajectory& trajectory);

/// First time any of `pairs` has a `reference` signed distance below zero: a grid of
/// (sample interval) / substeps with joint values interpolated linearly finds the first grid point in
/// contact, and bisection between it and the grid point before refines the time to 1e-9 s. The
/// walk ends at the last sample before first_unjudged_sample's: nullopt when there is no contact
/// up to there (replay then calls the run unjudged, not contact-free). `exact`
/// screens each pair first (its agreement with `reference` is tested to 1e-12 m, so a pair it places
/// more than 1 um clear cannot be in contact for the oracle). Throws std::invalid_argument for
/// substeps < 1.
std::optional<double> first_contact_time(const kinematics::Cell& cell,
                                         const std::vector<PairIndex>& pairs,
                                         const Trajectory& trajectory, int substeps);

/// The braking model: after a stop at t_stop the robots follow the trajectory for the response
/// time t_r (held at the last sample if it ends sooner), then every joint decelerates from the
/// trajectory's velocity at t_stop + t_r (the slope of the sample interval it falls in) at its own
/// constant rate to rest, each joint on its own straight line in joint space (joint limits are not
/// enforced while braking).
struct BrakingModel {
  double response_time_s = 0.5;
  /// Joint deceleration = this * the joint's velocity limit (rad/s^2 per rad/s); like the
  /// generator's acceleration limit (trajectories.acceleration_per_s), since the data sheet gives none.
  double deceleration_per_s = 4.0;
};

/// The path from a stop to rest under a BrakingModel, judged by the ground truth.
struct BrakingPath {
  double rest_t_s = 0.0;                 ///< when the last joint comes to rest
  std::optional<double> contact_t_s;     ///< first contact in [t_stop, rest] (nullopt: none)
};

/// Ground truth under the braking model for one trajectory: where the robots come to rest after a
/// stop at a given time, and whether they touch before. Contacts are found as by
/// first_contact_time (grid of period / substeps, bisection to 1e-9 s, `reference` decides). A
/// joint without a velocity limit (0) stops at once when braking starts. Memoised per stop time,
/// since many watchdogs of one trajectory stop in the same cycle; not thread safe.
class BrakingGroundTruth {
 public:
  BrakingGroundTruth(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs,
                     const Trajectory& trajectory, const BrakingModel& model, int substeps);
  ~BrakingGroundTruth();
  BrakingGroundTruth(const BrakingGroundTruth&) = delete;
  BrakingGroundTruth& operator=(const BrakingGroundTruth&) = delete;

  const BrakingPath& after_stop(double stop_t_s);
  /// Joint values at time t of the path after a stop at stop_t_s (for tests and plots).
  void braked_joints(double stop_t_s, double t_s, std::vector<double>& q_out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The ground truth of one trajectory for the replays of its watchdogs, made in one place: the first
/// contact among `judged` (kinematics::judged_pairs of the watched pairs: every pair that can
/// touch) and, with a braking model, the braking paths on the same pairs, memoised across the
/// replays (which must share the model's t_r). `judged` is computed once per cell by the caller.
struct TrajectoryTruth {
  TrajectoryTruth(const kinematics::Cell& cell, const std::vector<PairIndex>& judged,
                  const Trajectory& trajectory, int substeps,
                  const std::optional<BrakingModel>& braking_model);

  std::optional<double> first_contact_t_s;
  std::optional<BrakingGroundTruth> braking;
};

}  // namespace capwatch
