// What a probing job needs from motion planning, behind one small interface beside ChamberHardware: an occupancy
// built from the job's obstacle points and start -> goal queries with the planner's stage times. Two
// implementations:
//  - InProcessMotionPlanner (here): the PRMCE planner in this process (probe_job, scripts/demo, tests);
//  - RosMotionPlanner (ros/ros_motion_planner.h): the prmce_planner node's services (sim.launch, bringup.launch).
// The job validates every returned path itself (PathValidator) against its own points before executing it, so a
// planner that is wrong or stale costs a rejected path, never a collision.
#pragma once

#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/planning/occupancy_grid.h"
#include "leaf_probe/planning/prmce_planner.h"

namespace leaf_probe {

class MotionPlanner {
 public:
  virtual ~MotionPlanner() = default;

  /// Frees every cell. A failure (the planner cannot be reached) makes every later plan() fail with the reason
  /// until the occupancy has been set again without error: a plan never runs against occupancy the job did not set.
  virtual Status clearOccupancy() = 0;
  /// Adds obstacle points (base_link) to the occupancy; failures as clearOccupancy().
  virtual Result<PointInsertStats> addObstaclePoints(const std::vector<Eigen::Vector3d>& points) = 0;
  /// Sets the occupancy to exactly these points: the occupancy of clearOccupancy() + addObstaclePoints(points),
  /// reached by changing only the cells that differ (PrmcePlanner::setObstaclePoints), so the planner's segment
  /// cache keeps the verdicts of unchanged regions. Failures as clearOccupancy().
  virtual Result<PointInsertStats> setObstaclePoints(const std::vector<Eigen::Vector3d>& points) = 0;
  /// Plans from start to goal against the occupancy set so far. Failures are a PlanResult whose status and message say
  /// why; one that is no verdict about the move (the planner cannot be reached or answers nonsense) is
  /// PlanStatus::kPlannerUnavailable, and the job stops on it instead of trying the next target.
  virtual PlanResult plan(const JointVector& start, const JointVector& goal) = 0;
};

/// The PRMCE planner of this process: every call goes straight to it (same results as calling it directly).
class InProcessMotionPlanner : public MotionPlanner {
 public:
  explicit InProcessMotionPlanner(PrmcePlanner& planner) : planner_(planner) {}

  Status clearOccupancy() override {
    planner_.clearOccupancy();
    return Status::Ok();
  }
  Result<PointInsertStats> addObstaclePoints(const std::vector<Eigen::Vector3d>& points) override {
    return planner_.addObstaclePoints(points);
  }
  Result<PointInsertStats> setObstaclePoints(const std::vector<Eigen::Vector3d>& points) override {
    return planner_.setObstaclePoints(points);
  }
  PlanResult plan(const JointVector& start, const JointVector& goal) override { return planner_.plan(start, goal); }

 private:
  PrmcePlanner& planner_;
};

}  // namespace leaf_probe
