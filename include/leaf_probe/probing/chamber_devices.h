// The robot and its raw sensors as one process drives them directly: joint motion, Kinect depth frames,
// profilometer lines, the instrument. The simulated chamber (sim/simulated_chamber.h) is one; LocalChamberHardware
// turns any of them into the job's ChamberHardware with the pipeline's own depth processing and sweep assembly.
#pragma once

#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/perception/depth_image.h"
#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/probing/instrument_reading.h"
#include "leaf_probe/probing/probe_spec.h"

namespace leaf_probe {

/// A depth frame and the joint positions the arm reported when it was taken.
struct DepthCapture {
  DepthImage image;
  JointVector q = JointVector::Zero();
};

/// Joint positions as the arm reported them at a time (seconds, the profiles' clock).
struct StampedJoints {
  double stamp_s = 0.0;
  JointVector q = JointVector::Zero();
};

class ChamberDevices {
 public:
  virtual ~ChamberDevices() = default;
  /// Joint positions as the encoders report them.
  virtual JointVector joints() const = 0;
  /// Moves along the joint path (first waypoint = current joints).
  virtual Status executePath(const std::vector<JointVector>& path) = 0;
  /// One Kinect depth frame at the current pose.
  virtual Result<DepthCapture> captureDepth() = 0;
  /// Moves the flange along the straight sweep (from the current pose) while the profilometer records; returns the
  /// lines with the sensor's own stamps (seconds from the start command).
  virtual Result<std::vector<ScanProfile>> sweep(const SweepMotion& motion) = 0;
  /// The joint positions the arm reported during the last sweep, stamped on the profiles' clock (what a driver
  /// publishes as joint states); empty when the devices do not record them (then only the speed-profile placement
  /// of the lines is possible).
  virtual std::vector<StampedJoints> sweepJointStates() const { return {}; }
  /// Waits `spec.dwell_s` at the probing pose and takes the instrument's reading.
  virtual Result<InstrumentReading> measure(const ProbeSpec& spec, const ReadingRequest& request) = 0;
};

}  // namespace leaf_probe
