// Guided calibration routines on a robot (ROS-free): the arm is moved through a generated (hand-eye, profilometer)
// or taught (TCP) pose set through a CalibrationRig (the ROS node: ur_driver's execute_path, /joint_states and the
// sensor topics), every pose and every move checked for collisions first (the arm's self-collision and the chamber's
// fixed parts of config/robot.yaml, plus the calibration fixture's surfaces and any map points, with a clearance),
// and per sample the reported flange pose and the sensor datum are recorded into a session folder
// (calibration/calibration_session.h), which the existing solvers turn into calibration files. A calibration file
// is replaced only when the new result is better by its own residuals, or when forced.
//
// config/calibration_routine.yaml:
//   fixture:                       # where the lab put the calibration objects (base_link, metres)
//     chessboard: {inner_cols, inner_rows, square_m, origin_m, normal, x_axis}   # origin: inner corner (0, 0);
//                                  # normal: the printed side; x_axis: along the inner columns (made orthogonal)
//     plates: {size_m, centres_m: [[x, y, z], ...], normals: [[nx, ny, nz], ...]}
//     tcp_point_m: [x, y, z]       # the calibration point's tip (its post reaches down to the floor)
//   routine: {handeye_poses, ..., lines_per_plate, ..., clearance_m, settle_s, seed}   (GuidedRoutineConfig)
#pragma once

#include <functional>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>
#include <opencv2/core.hpp>

#include "leaf_probe/calibration/calibration_session.h"
#include "leaf_probe/common/camera.h"
#include "leaf_probe/common/result.h"
#include "leaf_probe/planning/arm_model.h"
#include "leaf_probe/planning/path_validator.h"
#include "leaf_probe/robot/ur_kinematics.h"
#include "leaf_probe/robot/urdf_frames.h"

namespace leaf_probe {

struct FixtureChessboard {
  ChessboardSpec spec;
  Isometry T_base_target = Isometry::Identity();  ///< inner corner (0, 0), z = the printed side's normal
};

struct FixturePlate {
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
};

struct CalibrationFixture {
  std::optional<FixtureChessboard> chessboard;
  std::vector<FixturePlate> plates;
  double plate_size_m = 0.22;
  std::optional<Eigen::Vector3d> tcp_point_m;
};

struct GuidedRoutineConfig {
  // hand-eye views of the chessboard (calibration/handeye_views.h): `handeye_candidates` candidate views (distance,
  // tilt off the board normal, turn about the optical axis; the board well inside the image), of which the
  // reachable, collision-free ones are the pool the best-conditioned `handeye_poses` are chosen from
  int handeye_poses = 15;
  int handeye_candidates = 300;
  double handeye_min_distance_m = 0.55, handeye_max_distance_m = 0.90;
  double handeye_min_tilt_deg = 5.0, handeye_max_tilt_deg = 40.0;
  double handeye_max_spin_deg = 60.0;
  // profilometer lines on every plate
  int lines_per_plate = 10;
  double scan_range_m = 0.30;
  double line_max_tilt_deg = 35.0;
  double spot_offset_m = 0.03;       ///< the line's aim point within this of the plate centre (each axis)
  double plane_tolerance_m = 0.015;  ///< points farther from the plate's nominal plane (CAD mount) are dropped
  int min_points_per_line = 100;     ///< a line with fewer points on its plate is tried again elsewhere
  // profilometer time offset: on the first time_offset_plates plates (0: none), a moving sweep there and back
  // (calibration/profilometer_time_offset.h), crossing the plate at sweep_cross_deg, the scanner at scan_range_m
  int time_offset_plates = 0;
  double sweep_length_m = 0.12;
  double sweep_speed_mps = 0.1;
  double sweep_accel_mps2 = 0.5;
  double sweep_cross_deg = 25.0;
  int sweep_line_stride = 10;  ///< every n-th line of a sweep is recorded
  int sweep_point_stride = 8;  ///< and every n-th point of it
  // TCP: taught poses are approached from this far above (base z); moves between them go 4 times as high
  double tcp_approach_m = 0.05;
  // motion
  double clearance_m = 0.02;         ///< link boxes grown by this against obstacle points
  double obstacle_spacing_m = 0.01;  ///< the fixture's surfaces are sampled this densely for the check
  int max_tries_per_pose = 50;
  double settle_s = 0.3;         ///< sensor data older than this after the arm stopped is not used
  double joint_average_s = 0.2;  ///< a sample's reported joints are averaged over this long at rest (encoder noise)
  unsigned seed = 3;
};

struct CalibrationRoutineFile {
  CalibrationFixture fixture;
  GuidedRoutineConfig routine;
};
Result<CalibrationRoutineFile> loadCalibrationRoutineFile(const std::string& path);
Result<CalibrationRoutineFile> loadCalibrationRoutineConfig(const YAML::Node& root, const std::string& file);

/// Points on the fixture's surfaces (the board, the plates, the TCP post), `spacing_m` apart, for the collision
/// check.
std::vector<Eigen::Vector3d> fixtureSurfacePoints(const CalibrationFixture& fixture, double spacing_m);

/// The tilts (deg, off the plate normal) of one plate's `lines` lines: evenly spread over [0.4, 1] x max_tilt_deg,
/// in an order shuffled by `rng`. The translation along the scanner's view direction is observed only through the
/// spread of cos(tilt) over a plate's lines (a constant range error shifts the plate's points along its normal by
/// range x cos(tilt), which the plane's offset takes up otherwise): random draws sometimes bunched them.
std::vector<double> plateLineTiltsDeg(int lines, double max_tilt_deg, std::mt19937& rng);

/// The plate's square as the world renders it (its in-plane x axis: the base x projected, as frameWithZ()).
Isometry fixturePlatePose(const FixturePlate& plate);
/// A rotation whose z axis is `z` and whose x axis is the base x (or y) projected, turned by `spin` about z.
Eigen::Matrix3d calibrationFrameWithZ(const Eigen::Vector3d& z_axis, double spin_rad);

/// A sweep across a plate for the time-offset calibration: the scanner looks at the plate along -normal from
/// `range_m`, its line across the sweep; the sweep runs along `heading_rad` in the plate (about its normal) tilted by
/// `cross_rad` towards the normal, so the two directions see the plate at different stamps, and is centred on it.
struct PlateCrossingSweep {
  Isometry T_base_scanner_start = Isometry::Identity();
  Eigen::Vector3d direction_base = Eigen::Vector3d::UnitX();
};
PlateCrossingSweep plateCrossingSweep(const Isometry& T_plate, double heading_rad, double cross_rad, double range_m,
                                      double length_m);

/// A straight flange line at a speed (the job's trapezoidal profile): the joint waypoints along it (first = the
/// current joints, on one IK branch, collision-checked) with their times from the start.
struct CalibrationSweepMotion {
  Isometry T_base_flange_start = Isometry::Identity();
  Eigen::Vector3d direction_base = Eigen::Vector3d::UnitX();
  double length_m = 0.12, speed_mps = 0.1, accel_mps2 = 0.5;
  std::vector<JointVector> path;
  std::vector<double> times_s;
};

/// What the rig recorded during a sweep: the profilometer's lines as stamped (valid points, profilometer frame)
/// and the joint states the robot reported, stamped on the same clock.
struct RecordedSweep {
  std::vector<TimedProfileLine> lines;
  std::vector<std::pair<double, JointVector>> joint_states;
};

/// What a routine needs from the robot and the sensors. Every call blocks until done or failed.
class CalibrationRig {
 public:
  virtual ~CalibrationRig() = default;
  /// The joints as the robot reports them now.
  virtual Result<JointVector> joints() = 0;
  /// The reported joints averaged over `window_s` with the arm at rest (what a sample's flange pose is computed
  /// from: one reading carries the encoders' noise, the mean of a 125 Hz stream over 0.2 s a fifth of it). A rig
  /// without a stream gives one reading.
  virtual Result<JointVector> jointsAtRest(double window_s) {
    (void)window_s;
    return joints();
  }
  /// Moves along a joint-space path (first waypoint = the current joints); returns when the arm is still.
  virtual Status move(const std::vector<JointVector>& path) = 0;
  /// A Kinect IR image taken after the arm stopped (CV_8UC1), and the IR camera's intrinsics.
  virtual Result<cv::Mat> irImage() = 0;
  virtual Result<PinholeIntrinsics> irIntrinsics() = 0;
  /// One profilometer line taken after the arm stopped: valid points in profilometer_optical_frame.
  virtual Result<std::vector<Eigen::Vector3d>> profile() = 0;
  /// Follows `motion` while recording (for the time offset); a rig that cannot says so.
  virtual Result<RecordedSweep> sweep(const CalibrationSweepMotion& motion) {
    (void)motion;
    return Error{"this rig cannot record moving sweeps (set routine.time_offset_plates: 0)"};
  }
};

/// A planner for the moves the straight ones cannot make (e.g. PRMCE against the fixture and a live map:
/// prmceCalibrationPlanner): a joint path from -> to, or why not. Its paths are checked like every other move.
using CalibrationPathPlanner =
    std::function<Result<std::vector<JointVector>>(const JointVector& from, const JointVector& to)>;

/// Collision checks of the routine's poses and moves: the arm model (self-collision, the chamber's fixed parts) and
/// obstacle points (the fixture, a map) with a clearance; a move is straight in joint space, else the flange straight
/// in Cartesian space (IK steps on the nearest branch), each checked densely by the PathValidator, else the same
/// via `home`, else refused.
class CalibrationMotionCheck {
 public:
  CalibrationMotionCheck(const ArmModel& arm, std::vector<Eigen::Vector3d> obstacles, double clearance_m);
  bool valid(const JointVector& q) const;
  /// What collides in q ("" when nothing).
  std::string why(const JointVector& q) const;
  /// Straight in joints, else the planner's path (when set), else straight in Cartesian space, else via home.
  Result<std::vector<JointVector>> path(const JointVector& from, const JointVector& to, const JointVector& home) const;
  void setPlanner(CalibrationPathPlanner planner) { planner_ = std::move(planner); }
  /// Replaces the map part of the obstacles (a live map, e.g. the Kinect's cloud in base_link); the fixture's stay.
  void setMapPoints(const std::vector<Eigen::Vector3d>& points);
  /// A straight move checked against the arm model only (the last centimetres onto the TCP point).
  bool armOnlyFree(const JointVector& from, const JointVector& to) const;
  const ArmModel& arm() const { return *arm_; }

 private:
  bool straightFree(const JointVector& from, const JointVector& to) const;
  std::optional<std::vector<JointVector>> leg(const JointVector& from, const JointVector& to) const;

  const ArmModel* arm_;
  std::vector<Eigen::Vector3d> obstacles_;  ///< the fixture's (given at construction)
  std::vector<Eigen::Vector3d> map_;        ///< setMapPoints
  CalibrationPathPlanner planner_;
  ObstaclePoints index_;
  ObstaclePoints none_;
  PathValidator validator_;
  double clearance_m_;
};

struct GuidedRoutineContext {
  CalibrationRig* rig = nullptr;
  const CalibrationMotionCheck* check = nullptr;
  SensingUnitFrames cad;  ///< what the routine aims with (the URDF's CAD mounts)
  JointVector home = JointVector::Zero();
  std::function<void(const std::string&)> progress;
};

/// Hand-eye views of the fixture's chessboard: `session_dir` gets handeye_samples.yaml and ir_NNN.png.
Status runGuidedHandEye(const GuidedRoutineContext& context, const CalibrationFixture& fixture,
                        const GuidedRoutineConfig& config, const std::string& session_dir);
/// Profilometer lines on every plate of the fixture: profilometer_samples.yaml + profilometer_points.csv; with
/// config.time_offset_plates, also sweeps there and back over those plates (the session's sweeps).
Status runGuidedProfilometer(const GuidedRoutineContext& context, const CalibrationFixture& fixture,
                             const GuidedRoutineConfig& config, const std::string& session_dir);
/// Replays taught joint configurations (each with the probe tip on the calibration point), approached from above:
/// tcp_poses.yaml with the flange pose reported at each.
Status runGuidedTcp(const GuidedRoutineContext& context, const std::vector<JointVector>& taught,
                    const GuidedRoutineConfig& config, const std::string& session_dir);

/// Taught joints file: `tcp_taught: {joints_rad: [[q1..q6], ...]}`.
Result<std::vector<JointVector>> readTaughtJoints(const std::string& path);
Status writeTaughtJoints(const std::string& path, const std::vector<JointVector>& joints);

/// Writes `path` unless a readable calibration file is there that is better by its own residuals (TCP:
/// residual_rms_mm; hand-eye: residual_mm; profilometer: residual_mm = final RMS) and `force` is false. `what`
/// says what was done, with both residuals.
struct InstallDecision {
  bool written = false;
  std::string what;
};
Result<InstallDecision> installTcpCalibration(const TcpCalibrationFile& file, const std::string& path, bool force);
Result<InstallDecision> installMountCalibration(const MountCalibrationFile& file, const std::string& section,
                                                const std::string& path, bool force);

}  // namespace leaf_probe
