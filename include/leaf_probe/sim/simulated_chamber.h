// The simulated growth chamber as robot hardware. It is the world, not a copy of the pipeline's beliefs:
//  - the arm stands where its joints really are: the controller servos the *reported* (encoder) joints to the
//    command, the encoders carry offsets and noise (WorldConfig), so the true flange differs from the forward
//    kinematics of what joints() reports;
//  - straight sweeps follow the controller's own motion profile (its own acceleration, speed changes blended over
//    a time: jerk limitation), tracked in joint space from the commanded start;
//  - the profilometer starts its lines a start delay after the motion begins, with jitter, and reports nominal
//    line times;
//  - the Kinect and the profilometer are mounted, and the probe tip sits, where the world says (the true mounts),
//    the Kinect's depth carries a bias;
//  - what it reports as the camera pose (DepthCapture::T_base_camera) is what a driver's tf would say: reported
//    joints and the pipeline's calibration (`belief`), never the truth.
// It knows the ground truth (true flange, true tip) to score itself.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <random>

#include <opencv2/core.hpp>

#include "leaf_probe/probing/chamber_devices.h"
#include "leaf_probe/robot/ur_kinematics.h"
#include "leaf_probe/robot/urdf_frames.h"
#include "leaf_probe/sim/kinect_model.h"
#include "leaf_probe/sim/leaf_instrument.h"
#include "leaf_probe/sim/profilometer_model.h"
#include "leaf_probe/sim/ray_caster.h"
#include "leaf_probe/sim/scene.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {

struct SimulatedChamberStats {
  size_t paths_executed = 0;
  size_t depth_frames = 0;
  size_t profile_lines = 0;
  double measure_time_s = 0.0;  ///< simulated instrument dwell time
  double motion_time_s = 0.0;   ///< simulated arm motion time
};

/// A chessboard calibration target lying in the scene (its board is part of the scene mesh under `label`):
/// inner corners at (i * square_m, j * square_m, 0) of the target frame, i < inner_cols, j < inner_rows; the square
/// diagonal outside corner (0, 0) is black, a white margin of one square surrounds the squares.
struct ChessboardTarget {
  Isometry T_base_target = Isometry::Identity();
  int inner_cols = 9;
  int inner_rows = 6;
  double square_m = 0.04;
  LabelId label = 0;
};

/// The true state of the last measure(): where the probe really was.
struct TrueMeasurement {
  Isometry T_base_flange = Isometry::Identity();
  Eigen::Vector3d tip_m = Eigen::Vector3d::Zero();
};

class SimulatedChamber : public ChamberDevices {
 public:
  /// `belief`: the pipeline's calibration, used only for what a driver would report (the camera pose from tf).
  /// `world`: the truth every datum comes from.
  static Result<std::unique_ptr<SimulatedChamber>> create(const Scene& scene, const SensingUnitFrames& belief,
                                                          const WorldConfig& world, const KinectConfig& kinect,
                                                          const ProfilometerConfig& profilometer,
                                                          const JointVector& start, const JointLimits& limits);

  /// Reported (encoder) joints: true + offset + fresh noise on every call.
  JointVector joints() const override;
  Status executePath(const std::vector<JointVector>& path) override;
  Result<DepthCapture> captureDepth() override;
  Result<std::vector<ScanProfile>> sweep(const SweepMotion& motion) override;
  /// Dwells, records where the probe really was (lastMeasurement) and, with an instrument attached, takes its
  /// reading from the true leaf under the true tip; without one, a reading with no data ("none").
  Result<InstrumentReading> measure(const ProbeSpec& spec, const ReadingRequest& request) override;
  /// The simulated instrument and each leaf's age in days (by ground-truth label name); nullptr: none.
  void setInstrument(const LeafInstrument* instrument, std::function<double(const std::string&)> leaf_age_days) {
    instrument_ = instrument;
    leaf_age_days_ = std::move(leaf_age_days);
  }
  /// Reported joints (command + encoder noise) at the driver's state rate during the last sweep.
  std::vector<StampedJoints> sweepJointStates() const override { return sweep_joint_states_; }

  // --- calibration routines (sim side of the teach pendant and of sensor triggers) ---
  /// One profilometer line with the arm at rest.
  Result<ScanProfile> profileAtRest();
  /// Jogs the arm (teach pendant, by eye) until the true probe tip touches `point_base` with the flange
  /// orientation `R_base_flange`, up to the operator's touch error.
  Status jogTipTo(const Eigen::Vector3d& point_base, const Eigen::Matrix3d& R_base_flange);
  /// Sets the chessboard the IR image shows (nullopt: none).
  void setTarget(std::optional<ChessboardTarget> target) { target_ = std::move(target); }
  /// Kinect IR (intensity) image at the current true pose, CV_8UC1, the target's squares rendered with 3x3
  /// supersampling, noise added.
  Result<cv::Mat> captureIntensity();
  PinholeIntrinsics kinectIntrinsics() const { return kinect_.intrinsics(); }

  // --- truth, for scoring only ---
  JointVector trueJoints() const { return q_cmd_ - world_.encoder_offset_rad; }
  Isometry trueFlange() const { return kinematics_.forward(trueJoints()); }
  const std::optional<TrueMeasurement>& lastMeasurement() const { return last_measurement_; }
  const WorldConfig& world() const { return world_; }
  const SimulatedChamberStats& stats() const { return stats_; }

 private:
  SimulatedChamber(const SensingUnitFrames& belief, const WorldConfig& world, const JointLimits& limits,
                   const JointVector& start, std::unique_ptr<RayCaster> caster, const KinectConfig& kinect,
                   const ProfilometerConfig& profilometer);
  ScanProfile scanAt(const Isometry& T_base_flange_true, int64_t index, double stamp_s);

  UrKinematics kinematics_;
  SensingUnitFrames belief_;
  WorldConfig world_;
  JointLimits limits_;
  JointVector q_cmd_;  ///< what the controller servoes the encoders to
  std::unique_ptr<RayCaster> caster_;
  KinectModel kinect_;
  ProfilometerModel profilometer_;
  std::optional<ChessboardTarget> target_;
  std::optional<TrueMeasurement> last_measurement_;
  const LeafInstrument* instrument_ = nullptr;
  std::function<double(const std::string&)> leaf_age_days_;
  unsigned measurements_ = 0;  ///< readings so far: their noise seed (the world's rng stays untouched)
  std::vector<StampedJoints> sweep_joint_states_;
  mutable std::mt19937 rng_;
  double clock_s_ = 0.0;
  SimulatedChamberStats stats_;
};

/// The Kinect IR (intensity) image from T_base_camera: the target's squares where the target's label is seen
/// (3x3 supersampling), the background elsewhere, noise added. CV_8UC1.
cv::Mat renderIntensity(const KinectModel& kinect, const Isometry& T_base_camera,
                        const std::optional<ChessboardTarget>& target, std::mt19937& rng);

/// The controller's displacement along a straight move of `length_m` at `speed_mps` (world profile: trapezoid
/// with `accel_mps2`, smoothed by a moving average over `blend_s`); 0 before, length after. `duration_s` is set.
double controllerDisplacement(double length_m, double speed_mps, double accel_mps2, double blend_s, double t_s,
                              double* duration_s = nullptr);

}  // namespace leaf_probe
