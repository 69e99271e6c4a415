// The motion core every stage of a probing job uses (ProbeJob): the obstacle points every move is checked against
// (and the planner's occupancy built from them), PRMCE planning with exact validation of the result and the
// via-home and over-the-top fallbacks, execution (the executing hook, the estimated motion time), straight Cartesian
// lines (sweeps, lifts) and the way home. A planner that cannot be asked (PlanStatus::kPlannerUnavailable) is
// remembered: plannerUnavailable() tells every stage to stop.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/planning/arm_model.h"
#include "leaf_probe/planning/path_validator.h"
#include "leaf_probe/probing/chamber_hardware.h"
#include "leaf_probe/probing/job_config.h"
#include "leaf_probe/probing/job_events.h"
#include "leaf_probe/probing/motion_planner.h"
#include "leaf_probe/robot/ur_kinematics.h"

namespace leaf_probe {

/// A planned and validated move, or why there is none.
struct PlannedMove {
  std::vector<JointVector> path;
  PlanResult plan;
  std::string error;  ///< why there is no path (planner or validator); empty when ok
  bool ok() const { return error.empty(); }
  /// The planner could not leave the start (not connected to its roadmap, or in its occupied cells): every plan from
  /// this pose would fail alike, so the caller moves the arm before it tries again.
  bool startCutOff() const {
    return plan.status == PlanStatus::kStartNotConnected || plan.status == PlanStatus::kStartInCollision;
  }
};

class ArmMotion {
 public:
  /// Uses config.clearance_m, motion, order_tip_weight_s_per_m and long_move_m; `tip_in_flange_m`: the probe tip.
  ArmMotion(const ProbeJobConfig& config, const ArmModel& arm, const Eigen::Vector3d& tip_in_flange_m,
            MotionPlanner& planner, ChamberHardware& hardware, JobEvents& events);

  const UrKinematics& kinematics() const { return kinematics_; }
  const ArmModel& arm() const { return arm_; }
  ChamberHardware& hardware() { return hardware_; }

  /// Where the routine started: the fallback waypoint between far poses, and where returnHome() goes.
  void setHome(const JointVector& q) {
    home_ = q;
    trail_.assign(1, q);
  }
  const JointVector& home() const { return home_; }

  /// What every later move is planned and validated against (base_link); the planner's occupancy follows (only
  /// the cells that differ change). A planner that cannot take it is a warning, and refuses plans until the next set.
  void setObstacles(const std::vector<Eigen::Vector3d>& points);
  const std::vector<Eigen::Vector3d>& obstacles() const { return obstacles_; }

  /// Collision-free (self, chamber, and config.clearance_m from every obstacle point).
  bool isValid(const JointVector& q) const;
  /// isValid, and the links config.probe_self_clearance_m apart: a probing pose and its approach (see there).
  bool isValidAtLeaf(const JointVector& q) const;
  /// What makes q invalid, for error messages (slow: brute force).
  std::string describeCollision(const JointVector& q) const;

  /// Plans from the current joints with the planner and validates the result exactly against the obstacle points.
  PlannedMove planMove(const JointVector& goal);
  /// Executes `path` (the executing hook first) and adds its estimated duration to robotMotionS().
  Status execute(const std::vector<JointVector>& path, const std::string& what, PathKind kind = PathKind::kPlanned);
  /// Adds motion the hardware performs itself (a sweep) to robotMotionS().
  void addMotionTime(double seconds) { robot_motion_s_ += seconds; }
  /// Motion the hardware performed itself along `path` (a sweep's line, sampled as checkStraightLine samples it):
  /// part of the way back to the last planned pose (backToPlannedPose).
  void noteDenseMotion(const std::vector<JointVector>& path) { extendTrail(path); }
  /// Moves back the way the arm came since its last planned path (sweeps, lifts, approaches, each checked again)
  /// to the pose that path ended at, which the planner connected: for a pose the planner's grid cuts off (the far
  /// end of a sweep close to the canopy, at the arm's reach, where the tool cannot be lifted). False (nothing moved)
  /// when there is no such way or it now collides.
  bool backToPlannedPose(const std::string& stage);
  /// Moves back the way the arm came (the dense motions since its last planned path, then that path backwards, each
  /// checked again) to the nearest waypoint of that path from which the planner reaches `goal`: for a pose the
  /// planner's grid cuts off that a planned path reached without connecting it (a direct or over-the-top leg to an
  /// approach pose among leaves). False (nothing moved) when no waypoint does or the way back now collides.
  bool backUntilPlannable(const JointVector& goal, const std::string& stage);
  /// Over the given flange poses, the collision-free IK solution nearest to the current joints.
  std::optional<JointVector> nearestValidSolution(const std::vector<Isometry>& T_base_flange_candidates) const;
  /// The straight flange line from q_start (`length_m` along `direction`, base_link), sampled densely, stays on one
  /// IK branch and collision-free. `geometric` (optional) is set when the failure is a collision, the same for every
  /// 2 pi variant of q_start. `path` (optional) receives the sampled configurations, q_start first.
  Status checkStraightLine(const JointVector& q_start, double length_m, const Eigen::Vector3d& direction,
                           bool* geometric = nullptr, std::vector<JointVector>* path = nullptr) const;
  /// Lifts the tool straight up from where the arm is (the end of a sweep close to the canopy, from which the
  /// planner may not connect to its roadmap), by the first of 0.10, 0.20, 0.05 m whose straight line is free.
  /// `stage` prefixes the progress lines.
  bool liftTool(const std::string& stage = "scan");
  /// Moves the tool straight along `direction` (base_link) by the first of `lengths_m` whose line checkStraightLine
  /// finds free, as a dense motion; `what` ("lifting the tool") names it in the progress lines, `where` is added after
  /// the length. True when it moved, false when no line is free, an error when the hardware did not execute it.
  Result<bool> moveToolStraight(const Eigen::Vector3d& direction, const std::vector<double>& lengths_m,
                                const std::string& stage, const std::string& what, const std::string& where = "");
  /// Plans and moves back home (lifting the tool first when the planner cannot connect where the arm is); no path
  /// is a warning (the arm stays), an unavailable planner an error.
  Status returnHome();

  /// Tool (probe tip) travel along `path`.
  double toolTravel(const std::vector<JointVector>& path) const;
  /// The job's cost of a path: its motion time (rest to rest at each waypoint) plus the tool travel, weighted as
  /// the tour and the pose choice weigh it.
  double pathCost(const std::vector<JointVector>& path) const;

  /// Set when the planner could not be asked (kPlannerUnavailable): the job stops.
  bool plannerUnavailable() const { return !planner_error_.empty(); }
  const std::string& plannerError() const { return planner_error_; }
  /// Set when the hardware did not execute a path (a lost robot, a protective stop, a cancel): where the arm is,
  /// is not known, so no stage may try another move as if a plan had just failed.
  bool executionFailed() const { return execution_failed_; }
  /// Either of the two: every stage stops.
  bool mustStop() const { return plannerUnavailable() || executionFailed(); }
  /// Planned paths the exact validator refused (never executed).
  size_t validatorRejections() const { return validator_rejections_; }
  /// Estimated duration of every executed path and sweep.
  double robotMotionS() const { return robot_motion_s_; }

 private:
  /// isValid with the links also self_clearance_m apart (0: as the arm model keeps them); the boxes computed once.
  bool isValidKeeping(const JointVector& q, double self_clearance_m) const;
  /// Over the top: the tool lifted straight up at both ends, three legs; replaces move.plan when it costs less.
  void tryOverTheTop(const JointVector& start, const JointVector& goal, PlannedMove& move);
  /// Through home, when start or goal is not connected to the roadmap.
  void tryViaHome(const JointVector& start, const JointVector& goal, PlannedMove& move);
  bool awayFromHome(const JointVector& start, const JointVector& goal) const;

  const ProbeJobConfig& config_;
  const ArmModel& arm_;
  Eigen::Vector3d tip_in_flange_m_;
  MotionPlanner& planner_;
  ChamberHardware& hardware_;
  JobEvents& events_;
  UrKinematics kinematics_;
  PathValidator validator_;
  std::vector<Eigen::Vector3d> obstacles_;
  std::unique_ptr<ObstaclePoints> obstacle_index_;
  size_t validator_rejections_ = 0;
  std::string planner_error_;
  bool execution_failed_ = false;
  double robot_motion_s_ = 0.0;
  JointVector home_ = JointVector::Zero();
  /// The last planned path's end, then every dense motion since, in order; empty when the way back is not known.
  std::vector<JointVector> trail_;
  std::vector<JointVector> planned_path_;  ///< the last planned path executed (backUntilPlannable)
  void extendTrail(const std::vector<JointVector>& path);
  /// The trail backwards from q (where it ends) to the last planned path's end, cut where it first passed q; empty
  /// when the trail does not end at q.
  std::vector<JointVector> wayBackToPlannedEnd(const JointVector& q) const;
};

}  // namespace leaf_probe
