// URDF-style pose helpers (rpy in radians, R = Rz(yaw) Ry(pitch) Rx(roll)) and the distance between two poses: used
// by the calibration tools and nodes to print and score mounts, and by the simulated world to read its own.
#pragma once

#include "leaf_probe/common/types.h"

namespace leaf_probe {

Isometry poseFromXyzRpy(const Eigen::Vector3d& xyz_m, const Eigen::Vector3d& rpy_rad);
Eigen::Vector3d rpyFromRotation(const Eigen::Matrix3d& R);

/// Translation distance (m) and rotation angle (deg) between two poses.
double translationError(const Isometry& a, const Isometry& b);
double rotationErrorDeg(const Isometry& a, const Isometry& b);

}  // namespace leaf_probe
