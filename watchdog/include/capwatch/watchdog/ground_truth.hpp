#pragma once
// The ground truth a watchdog is judged against: when do two watched capsules first touch?

#include "capwatch/core/capsule.hpp"
#include "capwatch/kinematics/cell.hpp"
#include "capwatch/watchdog/trajectory.hpp"

#include <optional>
#include <vector>

namespace capwatch {

/// First time any of `pairs` has a `reference` signed distance below zero: a grid of
/// (sample interval) / substeps with joint values interpolated linearly finds the first grid point in
/// contact, and bisection between it and the grid point before refines the time to 1e-9 s. Grid
/// points with non-finite joint values are passed over. nullopt when there is no contact. `exact`
/// screens each pair first (its agreement with `reference` is tested to 1e-12 m, so a pair it places
/// more than 1 um clear cannot be in contact for the oracle). Throws std::invalid_argument for
/// substeps < 1.
std::optional<double> first_contact_time(const kinematics::Cell& cell,
                                         const std::vector<PairIndex>& pairs,
                                         const Trajectory& trajectory, int substeps);

}  // namespace capwatch
