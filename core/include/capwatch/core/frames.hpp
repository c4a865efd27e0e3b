#pragma once
// Frames for the capsule conversions of the library backends.

#include <Eigen/Core>

namespace capwatch {

/// A rotation whose third column is the unit vector z_W; the other two columns complete a
/// right-handed orthonormal basis (Duff et al., "Building an orthonormal basis, revisited", 2017).
/// Unlike the shortest-arc quaternion from +z, it stays orthonormal to rounding for every z_W,
/// including z_W near -z. Which basis is picked does not matter to a capsule, which is symmetric about
/// its axis.
Eigen::Matrix3d rotation_with_z_along(const Eigen::Vector3d& z_W);

}  // namespace capwatch
