// Independent check of planned paths (used by tests and the benchmark): the path is interpolated so densely that
// no reference point and no box corner moves more than `max_step_m` between samples, and the exact link OBBs of
// every sample are tested against the obstacle points themselves (not the planner's grid) and for self-collision.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

#include "leaf_probe/common/types.h"
#include "leaf_probe/geometry/point_grid.h"
#include "leaf_probe/planning/arm_model.h"

namespace leaf_probe {

/// Obstacle points bucketed in a hash grid for box queries (independent of the planner's occupancy grid).
class ObstaclePoints : public PointGrid {
 public:
  explicit ObstaclePoints(const std::vector<Eigen::Vector3d>& points, double bucket_m = 0.05)
      : PointGrid(points, bucket_m) {}
};

struct ValidationReport {
  size_t samples = 0;
  size_t obstacle_collisions = 0;                       ///< samples with an obstacle point inside a link box
  size_t self_collisions = 0;                           ///< samples in self-collision
  double max_step_m = 0.0;                              ///< largest reference-point/corner displacement between samples
  std::optional<JointVector> first_obstacle_collision;  ///< the first sample with an obstacle point inside a box
  bool ok() const { return obstacle_collisions == 0 && self_collisions == 0; }
};

class PathValidator {
 public:
  explicit PathValidator(const ArmModel& arm, double max_step_m = 0.005) : arm_(&arm), max_step_m_(max_step_m) {}
  ValidationReport validate(const std::vector<JointVector>& path, const ObstaclePoints& obstacles) const;

 private:
  /// Reference points and box corners of q (the points whose motion the step bound limits).
  void trackedPoints(const JointVector& q, std::vector<Eigen::Vector3d>& out) const;

  const ArmModel* arm_;
  double max_step_m_;
};

/// Length of the path traced by a point fixed in the flange frame (tool travel) or by a DH frame origin, measured
/// on a dense interpolation of the joint-space path.
double pointTravel(const ArmModel& arm, const std::vector<JointVector>& path, int frame,
                   const Eigen::Vector3d& point_in_frame, int samples_per_segment = 50);

}  // namespace leaf_probe
