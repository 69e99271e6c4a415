// A whole probing job (docs/architecture.md section 1), sequenced over the ChamberHardware
// interface so that it runs the same against the simulated chamber and the real
// robot:
//   1. map the chamber from a few Kinect views (flying-pixel filter,
//   back-projection, 2 mm voxel grid); every view
//      is added to the planner's occupancy before the arm moves again;
//   2. find the plants (crop + k-means, one box per plant);
//   3. sweep the profilometer over each plant's top face (Eq. 1 and 2, 1 mm
//   voxel grid) and fuse: the accurate
//      scan replaces the Kinect points it explains, the rest (what the scanner
//      cannot see) stays;
//   4. segment leaves and extract probing candidates per plant;
//   5. for every leaf segment, try its candidates (lowest plane-fit RMS first):
//   probing-pose search, PRMCE plan to
//      the approach pose, exact validation of the path against the fused
//      points, execute, approach, measure, retreat. Every attempt is one row of
//      the results log, written at once.
// Moves to imaging and scanning poses are planned and validated the same way.
// ProbeJob is the sequencer; the stages live beside it: ArmMotion
// (probing/arm_motion.h, every move), PlantScanner (probing/plant_scanning.h,
// stage 3), ProbingStage (probing/probing_stage.h, stage 5), JobEvents
// (probing/job_events.h, hooks, warnings, stage events) and the settings
// (probing/job_config.h).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/chamber_mapper.h"
#include "leaf_probe/perception/depth_image.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/perception/plant_clustering.h"
#include "leaf_probe/perception/scan_coverage.h"
#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/planning/arm_model.h"
#include "leaf_probe/planning/motion_time.h"
#include "leaf_probe/planning/path_validator.h"
#include "leaf_probe/planning/prmce_planner.h"
#include "leaf_probe/probing/arm_motion.h"
#include "leaf_probe/probing/chamber_hardware.h"
#include "leaf_probe/probing/job_config.h"
#include "leaf_probe/probing/job_events.h"
#include "leaf_probe/probing/leaf_segmentation_provider.h"
#include "leaf_probe/probing/motion_planner.h"
#include "leaf_probe/probing/plant_scanning.h"
#include "leaf_probe/probing/probe_pose_search.h"
#include "leaf_probe/probing/probing_stage.h"
#include "leaf_probe/probing/results_log.h"
#include "leaf_probe/probing/visit_order.h"
#include "leaf_probe/robot/urdf_frames.h"

namespace leaf_probe {

class ProbeJob {
 public:
  /// `preferred`: the roadmap's sampling ranges; probing poses inside them are
  /// preferred.
  ProbeJob(const ProbeJobConfig& config, const ProbeSpec& probe, const ArmModel& arm, const JointLimits& preferred,
           const SensingUnitFrames& frames, MotionPlanner& planner, LeafSegmentationProvider& segmenter,
           ChamberHardware& hardware, ResultsLog& log, ProbeJobHooks hooks = {});

  /// Runs the whole job. Fails only when the job cannot go on (no plants found,
  /// hardware failure, a write that failed); unreachable or blocked targets are
  /// recorded as attempts and the job goes on.
  Result<ProbeJobSummary> run();

  /// The fused obstacle points (base_link) after run(): what the exact
  /// validator checked against.
  const std::vector<Eigen::Vector3d>& obstaclePoints() const { return motion_.obstacles(); }

  // --- Single steps, for routines other than the whole job
  // (probing/accuracy_test.h), planned, validated and executed exactly as run()
  // does them. ---
  /// Starts a routine at the current joints: they become home (the via-home and
  /// over-the-top fallbacks, the return).
  void beginRoutine() { motion_.setHome(hardware_.joints()); }
  /// What every later move is planned and validated against (base_link).
  void setObstacles(const std::vector<Eigen::Vector3d>& points) { motion_.setObstacles(points); }
  /// Plans to a collision-free start of the straight sweep with the scanner at
  /// `T_base_scanner` (or turned half a turn about its optical axis), moves
  /// there and sweeps `motion` (its T_base_flange_start is set here).
  Result<SweepScan> sweepFrom(const Isometry& T_base_scanner, SweepMotion motion, const CropBox& crop) {
    return scanner_.sweepFrom(T_base_scanner, std::move(motion), crop);
  }
  /// Probes one target as the job probes a candidate (pose search, plan,
  /// validate, approach, measure, retreat): first with poses inside the roadmap
  /// ranges, then with any IK branch. The attempt says what happened.
  ProbeAttempt probeTarget(const ProbeTarget& target) { return probing_.probeTarget(target); }
  /// Plans and moves back to where beginRoutine() was called.
  Status goHome() { return motion_.returnHome(); }

 private:
  // The stages of run() that are the sequencer's own; scanning and probing are
  // PlantScanner and ProbingStage.
  /// Also returns the Kinect's map of seen space (`kinect`), empty when the mapper did not give one.
  Status mapChamber(ProbeJobSummary& summary, std::vector<Eigen::Vector3d>& map_points,
                    std::optional<KinectSpace>& kinect);
  Result<std::vector<PlantBox>> separatePlants(ProbeJobSummary& summary,
                                               const std::vector<Eigen::Vector3d>& map_points);
  void segmentLeaves(ProbeJobSummary& summary, const std::vector<pcl::PointCloud<pcl::PointXYZ>>& scans);
  /// The results folder (beside the rows): where the job keeps the clouds it
  /// used.
  std::string resultsDir() const;

  ProbeJobConfig config_;
  SensingUnitFrames frames_;
  LeafSegmentationProvider& segmenter_;
  ChamberHardware& hardware_;
  ResultsLog& log_;
  JobEvents events_;
  ArmMotion motion_;
  PlantScanner scanner_;
  ProbingStage probing_;
};

}  // namespace leaf_probe
