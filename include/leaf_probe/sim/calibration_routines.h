// Guided calibration routines run against the simulated world: each builds its calibration scene (a calibration
// point, a chessboard, a flat plate in several poses), generates a pose set (reachable inside the joint limits,
// aimed with the CAD mounts as an operator would), moves the simulated arm through it, records the reported
// flange pose and the sensor data per sample into a session folder (calibration/calibration_session.h), which the
// calibrate_* tools then solve. The world's truth never enters the session.
#pragma once

#include <functional>
#include <string>

#include "leaf_probe/calibration/calibration_session.h"
#include "leaf_probe/calibration/guided_routine.h"
#include "leaf_probe/calibration/handeye_views.h"
#include "leaf_probe/robot/ur_kinematics.h"
#include "leaf_probe/robot/urdf_frames.h"
#include "leaf_probe/sim/kinect_model.h"
#include "leaf_probe/sim/profilometer_model.h"
#include "leaf_probe/sim/simulated_chamber.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {

struct CalibrationRoutineSetup {
  WorldConfig world;      ///< the truth the simulated arm and sensors follow
  SensingUnitFrames cad;  ///< what the operator aims with (the URDF's CAD mounts)
  KinectConfig kinect;
  ProfilometerConfig profilometer;
  JointVector start = JointVector::Zero();
  JointLimits limits;
  std::function<void(const std::string&)> progress;
  /// When set, every pose and move is collision-checked (CalibrationMotionCheck: the arm, the chamber parts and the
  /// routine's calibration object); a pose that fails is replaced by the next candidate, as on the robot.
  const ArmModel* arm = nullptr;
};

struct CalibrationRoutineConfig {
  // TCP: the probe tip on a fixed point, the probe tilted and turned (paper: 8 poses).
  Eigen::Vector3d tcp_point_m{0.70, 0.10, -0.20};
  int tcp_poses = 8;
  double tcp_min_tilt_deg = 10.0, tcp_max_tilt_deg = 35.0;
  // Hand-eye: a chessboard on a stand, seen from several directions.
  Isometry T_base_target = Isometry::Identity();  ///< set by the constructor
  ChessboardSpec target;
  // The best-conditioned `handeye_poses` of the reachable, collision-free ones among `handeye_candidates` views
  // (calibration/handeye_views.h).
  int handeye_poses = 15;
  int handeye_candidates = 300;
  HandEyeViewRanges handeye_views;
  // Profilometer: a flat plate in several poses, several non-collinear lines each (paper: 9 planes x 6 lines).
  int plates = 9;
  int lines_per_plate = 10;
  double plate_size_m = 0.40;
  Eigen::Vector3d plate_centre_m{0.80, 0.0, -0.30};
  double plate_max_tilt_deg = 30.0;
  double scan_range_m = 0.30;
  double line_max_tilt_deg = 35.0;
  // Profilometer time offset: on the first plates, a sweep there and back (the job's speed), crossing the plate at
  // sweep_cross_deg (towards / away from it), every line_stride-th line and point_stride-th point recorded.
  int time_offset_plates = 4;
  double sweep_length_m = 0.12;
  double sweep_speed_mps = 0.1;
  double sweep_accel_mps2 = 0.5;
  double sweep_cross_deg = 25.0;
  int sweep_line_stride = 10;
  int sweep_point_stride = 8;
  // Each sample's reported joints are averaged over this long at rest (the encoders' noise; GuidedRoutineConfig's).
  double joint_average_s = 0.2;
  unsigned seed = 3;

  CalibrationRoutineConfig();
};

/// Puts a calibration fixture (calibration/guided_routine.h) into a scene as the world's truth: the chessboard on
/// its own label (returned, for the IR image), the plates and the TCP post as walls. The ROS simulation
/// (sim_kinect, sim_profilometer ~fixture) renders it; the guided routine only knows the fixture file.
std::optional<ChessboardTarget> addFixtureToScene(Scene& scene, const CalibrationFixture& fixture);

/// Joint configurations with the TRUE probe tip on `point_m` (the operator's eye on a teach pendant), `count` of
/// them tilted 10-35 deg and turned as runTcpRoutine's, as the controller reports them while the operator records
/// them (true + the world's encoder offset + noise, as the fake controller does): the taught file for the guided
/// TCP routine through ur_driver in simulation. Needs setup.arm (the poses are free of self-collision).
Result<std::vector<JointVector>> teachTcpJoints(const CalibrationRoutineSetup& setup, const Eigen::Vector3d& point_m,
                                                int count, unsigned seed);

/// The true pose of plate k (its z axis the normal), for tests and the report.
Isometry platePose(const CalibrationRoutineConfig& config, int k);

Status runTcpRoutine(const CalibrationRoutineSetup& setup, const CalibrationRoutineConfig& config,
                     const std::string& session_dir);
Status runHandEyeRoutine(const CalibrationRoutineSetup& setup, const CalibrationRoutineConfig& config,
                         const std::string& session_dir);
Status runProfilometerRoutine(const CalibrationRoutineSetup& setup, const CalibrationRoutineConfig& config,
                              const std::string& session_dir);

/// All three routines into `out_dir`/sessions/{tcp,handeye,profilometer}, solved into `out_dir`/{tcp,kinect_handeye,
/// profilometer}.yaml, profilometer_convergence.{txt,png}, compared with the world truth (and the CAD values) and
/// reported in `out_dir`/calibration_report.json. `table` is the printed comparison.
struct SimCalibrationReport {
  TcpSolution tcp;
  HandEyeSolution handeye;
  ProfilometerSolution profilometer;
  double tcp_error_mm = 0.0, tcp_cad_error_mm = 0.0;
  double handeye_error_mm = 0.0, handeye_error_deg = 0.0;
  double profilometer_error_mm = 0.0, profilometer_error_deg = 0.0;
  double time_offset_error_s = 0.0;  ///< calibrated start delay minus the world's
  std::string table;
};
Result<SimCalibrationReport> runSimulatedCalibration(const CalibrationRoutineSetup& setup,
                                                     const CalibrationRoutineConfig& config,
                                                     const std::string& out_dir);
/// The second half of runSimulatedCalibration: solves the sessions already in `out_dir`/sessions/{tcp,handeye,
/// profilometer}, writes the files (their `source`: `source` + the session) and the report against setup.world.
Result<SimCalibrationReport> solveSimulatedSessions(const CalibrationRoutineSetup& setup, const std::string& out_dir,
                                                    const std::string& source);

}  // namespace leaf_probe
