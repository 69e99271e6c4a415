// The simulated growth chamber as robot hardware: a kinematic UR10 (moves exactly along the paths it is given),
// the Kinect and the profilometer rendered by ray casting the scene, mounted where the URDF says. It lets the
// whole probing job run without a robot, and knows the ground truth to score itself.
#pragma once

#include <memory>

#include "leaf_probe/probing/chamber_devices.h"
#include "leaf_probe/robot/ur_kinematics.h"
#include "leaf_probe/robot/urdf_frames.h"
#include "leaf_probe/sim/kinect_model.h"
#include "leaf_probe/sim/profilometer_model.h"
#include "leaf_probe/sim/ray_caster.h"
#include "leaf_probe/sim/scene.h"

namespace leaf_probe {

struct SimulatedChamberStats {
  size_t paths_executed = 0;
  size_t depth_frames = 0;
  size_t profile_lines = 0;
  double measure_time_s = 0.0;  ///< simulated instrument dwell time
};

class SimulatedChamber : public ChamberDevices {
 public:
  static Result<std::unique_ptr<SimulatedChamber>> create(const Scene& scene, const SensingUnitFrames& frames,
                                                          const KinectConfig& kinect,
                                                          const ProfilometerConfig& profilometer,
                                                          const JointVector& start, const JointLimits& limits);

  JointVector joints() const override { return q_; }
  Status executePath(const std::vector<JointVector>& path) override;
  Result<DepthCapture> captureDepth() override;
  Result<std::vector<ScanProfile>> sweep(const SweepMotion& motion) override;
  Status measure(const ProbeSpec& spec) override;

  const SimulatedChamberStats& stats() const { return stats_; }

 private:
  SimulatedChamber(const SensingUnitFrames& frames, const JointLimits& limits, const JointVector& start,
                   std::unique_ptr<RayCaster> caster, const KinectConfig& kinect,
                   const ProfilometerConfig& profilometer);

  UrKinematics kinematics_;
  SensingUnitFrames frames_;
  JointLimits limits_;
  JointVector q_;
  std::unique_ptr<RayCaster> caster_;
  KinectModel kinect_;
  ProfilometerModel profilometer_;
  SimulatedChamberStats stats_;
};

}  // namespace leaf_probe
