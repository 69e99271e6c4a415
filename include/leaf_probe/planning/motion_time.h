// How long the UR10 takes to follow a joint path: the pipeline's own estimate of execution time (the simulated
// controller has its own motion model; this one never calls it).
//
// A move between two configurations is a synchronised trapezoid, as the controller executes a movej: every joint
// starts and stops at rest together, the move lasts as long as the slowest joint needs at its own speed and
// acceleration limits (triangular when the distance is too short to reach full speed), and the other joints are
// slowed to the same duration. A path is followed waypoint to waypoint, each segment from rest to rest (movej
// without blending: an upper bound for blended moves), except a dense path (every step at most
// `dense_step_rad`: a straight approach or retreat sampled every few mm, streamed as servoj), which moves as one
// synchronised trapezoid over each joint's total travel.
#pragma once

#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"

namespace leaf_probe {

struct MotionLimits {
  /// UR10 joint speed limits: 120 deg/s base and shoulder, 180 deg/s elbow and wrists.
  JointVector max_speed_rad_s = (JointVector() << 2.094, 2.094, 3.142, 3.142, 3.142, 3.142).finished();
  JointVector max_acceleration_rad_s2 = JointVector::Constant(15.0);
  /// Paths whose every step is at most this large are followed as one continuous move (servoj stream).
  double dense_step_rad = 0.05;
};

/// Limits that are positive and finite, or the reason they are not.
Status validateMotionLimits(const MotionLimits& limits);

/// Minimum rest-to-rest time of one joint moving `distance` (sign ignored) at speed <= v and |acceleration| <= a:
/// 2 sqrt(d / a) when the joint never reaches v, else d / v + v / a.
double trapezoidTime(double distance, double max_speed, double max_acceleration);

/// Rest-to-rest duration of the synchronised move from `from` to `to`: the slowest joint's trapezoid time.
double moveTime(const JointVector& from, const JointVector& to, const MotionLimits& limits);

/// Duration of following `path` (see the header comment); 0 for fewer than two waypoints.
double pathTime(const std::vector<JointVector>& path, const MotionLimits& limits);

}  // namespace leaf_probe
