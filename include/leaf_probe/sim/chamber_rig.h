// The guided calibration routines' rig (calibration/guided_routine.h CalibrationRig) around the in-process
// simulated chamber: what ur_driver and the sensor topics are on the robot. The chamber is the world (encoder
// offsets and noise on the reported joints, true mounts, the controller's own sweep profile, the profilometer's
// start delay and jitter); the rig hands the routine only what the robot and the sensors report.
//
// Lets the driver-mode routines (config/calibration_routine.yaml's fixture and pose generators) run in process, so
// their figures can be compared with the ones through ur_driver (sim_calibrate.launch) on the same world and seeds:
// `calibrate_sim --guided`.
#pragma once

#include <string>
#include <vector>

#include "leaf_probe/calibration/guided_routine.h"
#include "leaf_probe/sim/calibration_routines.h"
#include "leaf_probe/sim/simulated_chamber.h"

namespace leaf_probe {

/// The chamber's reported joints with the arm at rest, averaged over `window_s` of a 125 Hz stream (one fresh
/// reading each, as the fake controller's ticks): what ChamberRig::jointsAtRest and the in-process routines record.
JointVector averagedJointsAtRest(SimulatedChamber& chamber, double window_s);

class ChamberRig : public CalibrationRig {
 public:
  explicit ChamberRig(SimulatedChamber& chamber) : chamber_(chamber) {}
  Result<JointVector> joints() override { return chamber_.joints(); }
  Result<JointVector> jointsAtRest(double window_s) override { return averagedJointsAtRest(chamber_, window_s); }
  Status move(const std::vector<JointVector>& path) override;
  Result<cv::Mat> irImage() override { return chamber_.captureIntensity(); }
  Result<PinholeIntrinsics> irIntrinsics() override { return chamber_.kinectIntrinsics(); }
  Result<std::vector<Eigen::Vector3d>> profile() override;
  /// The chamber follows the line with its own controller profile; the rig hands back what the sensors stamped.
  Result<RecordedSweep> sweep(const CalibrationSweepMotion& motion) override;

  int moves = 0;
  int sweeps = 0;

 private:
  SimulatedChamber& chamber_;
};

/// The three driver-mode routines (runGuidedTcp with teachTcpJoints' taught poses, runGuidedHandEye,
/// runGuidedProfilometer) against the in-process chamber with `scene` plus the fixture of `routine` in it, through
/// a ChamberRig, into `out_dir`/sessions/{tcp,handeye,profilometer}; solved and reported as runSimulatedCalibration
/// does (the same files and calibration_report.json). setup.arm is required (every pose and move is checked, as in
/// the node).
Result<SimCalibrationReport> runGuidedSimulatedCalibration(const CalibrationRoutineSetup& setup, const Scene& scene,
                                                           const CalibrationRoutineFile& routine,
                                                           const std::string& out_dir);

}  // namespace leaf_probe
