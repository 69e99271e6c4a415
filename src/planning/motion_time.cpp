#include "leaf_probe/planning/motion_time.h"

#include <algorithm>
#include <cmath>

namespace leaf_probe {

Status validateMotionLimits(const MotionLimits& limits) {
  for (int j = 0; j < kNumJoints; ++j) {
    if (!std::isfinite(limits.max_speed_rad_s[j]) || !(limits.max_speed_rad_s[j] > 0.0)) {
      return Error{"joint " + std::to_string(j + 1) + " speed limit must be positive and finite"};
    }
    if (!std::isfinite(limits.max_acceleration_rad_s2[j]) || !(limits.max_acceleration_rad_s2[j] > 0.0)) {
      return Error{"joint " + std::to_string(j + 1) + " acceleration limit must be positive and finite"};
    }
  }
  if (!std::isfinite(limits.dense_step_rad) || limits.dense_step_rad < 0.0) {
    return Error{"dense_step_rad must be non-negative and finite"};
  }
  return Status::Ok();
}

double trapezoidTime(double distance, double max_speed, double max_acceleration) {
  const double d = std::abs(distance);
  if (d == 0.0) return 0.0;
  // Accelerating to v takes v / a and covers v^2 / (2 a); twice that is the shortest distance with a cruise.
  const double d_ramps = max_speed * max_speed / max_acceleration;
  if (d <= d_ramps) return 2.0 * std::sqrt(d / max_acceleration);
  return d / max_speed + max_speed / max_acceleration;
}

namespace {
double synchronisedTime(const JointVector& distance, const MotionLimits& limits) {
  double t = 0.0;
  for (int j = 0; j < kNumJoints; ++j) {
    t = std::max(t, trapezoidTime(distance[j], limits.max_speed_rad_s[j], limits.max_acceleration_rad_s2[j]));
  }
  return t;
}
}  // namespace

double moveTime(const JointVector& from, const JointVector& to, const MotionLimits& limits) {
  return synchronisedTime((to - from).cwiseAbs(), limits);
}

double pathTime(const std::vector<JointVector>& path, const MotionLimits& limits) {
  if (path.size() < 2) return 0.0;
  JointVector total = JointVector::Zero();
  bool dense = true;
  for (size_t i = 1; i < path.size(); ++i) {
    const JointVector step = (path[i] - path[i - 1]).cwiseAbs();
    total += step;
    if (step.maxCoeff() > limits.dense_step_rad) dense = false;
  }
  if (dense) return synchronisedTime(total, limits);
  double t = 0.0;
  for (size_t i = 1; i < path.size(); ++i) t += moveTime(path[i - 1], path[i], limits);
  return t;
}

}  // namespace leaf_probe
