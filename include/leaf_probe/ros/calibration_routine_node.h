// calibration_routine: the guided calibration routines as ROS services, on the robot (or the fake controller and
// the simulated sensors) through ur_driver (calibration/guided_routine.h). The in-process simulated routine (~run_all)
// and the comparison with a simulated world's truth are the simulation's: sim_calibration_routine
// (ros/sim/sim_calibration_routine.h), which runs this class with the truth.
//
// Services (std_srvs/Trigger):
//   ~run_handeye       views of the fixture's chessboard in the Kinect IR image  -> kinect_handeye.yaml
//   ~run_profilometer  lines on the fixture's plates                             -> profilometer.yaml
//   ~record_tcp_pose   appends the current joints to ~tcp_taught_file (the operator jogged the tip onto the point)
//   ~run_tcp           replays ~tcp_taught_file (approached from above), records the reported poses -> tcp.yaml
// Each records ~out_dir/sessions/<name>, solves it with the calibrate_* solvers and installs the file into
// ~install_dir only when it is better by its own residual than the file there (or ~force). Every pose and move is
// collision-checked against config/robot.yaml's arm and chamber parts and the fixture (with its clearance).
// Parameters: ~out_dir (required), ~routine_config (config/calibration_routine.yaml), ~robot (config/robot.yaml),
// ~install_dir (config/calibration), ~force (false), ~tcp_taught_file (~out_dir/tcp_taught_joints.yaml),
// ~handeye_poses / ~lines_per_plate (> 0: override the file), ~execute_action (execute_path), ~joint_states
// (joint_states), ~ir_image (kinect2/sd/image_ir_rect), ~camera_info (kinect2/sd/camera_info), ~profiles
// (profiles), ~wait_s (30: longest wait for a sensor datum or the driver, wall seconds).
#pragma once

#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include <map>
#include <memory>
#include <mutex>
#include <optional>

#include "leaf_probe/calibration/guided_routine.h"
#include "leaf_probe/common/json.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/robot/urdf_frames.h"

namespace leaf_probe {

class RosCalibrationRig;

/// The true mounts a simulated world has, to compare the results with (calibration_report.json); a robot has none.
struct CalibrationTruth {
  Eigen::Vector3d tip_in_flange_m = Eigen::Vector3d::Zero();
  Isometry T_flange_kinect = Isometry::Identity();
  Isometry T_flange_profilometer = Isometry::Identity();
  double profilometer_start_delay_s = 0.0;
};

class CalibrationRoutineNode {
 public:
  CalibrationRoutineNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) : CalibrationRoutineNode(nh, pnh, std::nullopt) {}
  /// `truth`: the results are also compared with it, in the answers and in ~out_dir/calibration_report.json.
  CalibrationRoutineNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, std::optional<CalibrationTruth> truth);
  ~CalibrationRoutineNode();

 private:
  bool runHandEye(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool runProfilometer(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool runTcp(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool recordTcpPose(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  /// One guided routine: record (`record`), solve and install; the answer's text.
  Result<std::string> guided(const std::string& name, const std::function<Status(const std::string&)>& record);
  void writeTruthReport(const std::string& key, const Json& section);

  std::string out_dir_;
  std::unique_ptr<RosCalibrationRig> rig_;
  std::unique_ptr<CollisionModelArm> arm_;
  std::unique_ptr<CalibrationMotionCheck> check_;
  CalibrationRoutineFile routine_;
  SensingUnitFrames cad_;
  JointVector home_ = JointVector::Zero();
  std::string install_dir_, tcp_taught_file_;
  bool force_ = false;
  std::optional<CalibrationTruth> truth_;
  bool arrival_stamps_ = false;               ///< ~profile_stamps arrival: the offset is the driver's latency
  std::map<std::string, Json> truth_report_;  ///< calibration_report.json's sections
  std::mutex busy_;
  std::vector<ros::ServiceServer> services_;
};

}  // namespace leaf_probe
