// The job's ChamberHardware over the node suite (the product): joint states and motion from ur_driver (topic
// `joint_states`, action `execute_path`), Kinect views fused by kinect_mapper (service `capture_view`), sweeps as
// driver motion while sweep_assembler buffers the profilometer's lines and places them by the measured poses
// (service `assemble_sweep`), and an optional instrument trigger (std_srvs/Trigger). It works the same against
// the mock hardware of sim.launch and the real robot of bringup.launch.
#pragma once

#include <actionlib/client/simple_action_client.h>
#include <leaf_probe/ExecutePathAction.h>
#include <leaf_probe/RobotStatus.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "leaf_probe/probing/chamber_hardware.h"
#include "leaf_probe/robot/ur_kinematics.h"

namespace leaf_probe {

struct RosChamberHardwareConfig {
  std::string joint_states_topic = "joint_states";
  std::string robot_status_topic = "robot_status";  ///< ur_driver's leaf_probe/RobotStatus (10 Hz, wall timer)
  /// Wall seconds without a robot_status (once one arrived) after which the robot counts as lost: ur_driver died or
  /// hangs. 0: not watched.
  double robot_status_timeout_s = 5.0;
  std::string execute_action = "execute_path";
  std::string stop_service = "stop";
  std::string capture_service = "capture_view";
  std::string clear_map_service = "clear_map";  ///< std_srvs/Trigger: kinect_mapper starts its map anew
  std::string assemble_service = "assemble_sweep";
  /// Called at every probing pose after the dwell: leaf_probe/Measure (the reading is stored) or, for an instrument
  /// that only fires, std_srvs/Trigger (instrument_type); empty = none.
  std::string instrument_service;
  std::string instrument_type = "measure";  ///< "measure" or "trigger"
  double instrument_timeout_s = 30.0;       ///< wall: a reading that takes longer is an instrument failure
  double connect_timeout_s = 30.0;          ///< wall: for the driver's status, action server, joint states and services
  /// A path must finish within its nominal duration times this plus the slack (ROS time).
  double path_timeout_slack_s = 60.0;
  double service_timeout_s = 60.0;  ///< wall: capture_view, clear_map and assemble_sweep to appear
  double sweep_step_m = 0.005;      ///< waypoint spacing of the straight sweep sent to the driver
  /// After a sweep, wait this long (ROS time) for the profilometer's last lines to arrive before assembling.
  double sweep_settle_s = 0.3;
  double joint_state_max_age_s = 1.0;
  JointLimits limits;  ///< IK of the sweep line
};

/// The hardware settings every node driving the chamber reads the same way (probe_coordinator, accuracy_runner):
/// ~instrument_service, ~connect_timeout_s and the joint limits of <config_dir>/robot.yaml.
Result<RosChamberHardwareConfig> rosChamberHardwareConfig(const ros::NodeHandle& pnh, const std::string& config_dir);

class RosChamberHardware : public ChamberHardware {
 public:
  /// Fails (with what is missing) when the driver or a service does not appear within connect_timeout_s.
  static Result<std::unique_ptr<RosChamberHardware>> connect(ros::NodeHandle& nh,
                                                             const RosChamberHardwareConfig& config);

  JointVector joints() const override;
  Status executePath(const std::vector<JointVector>& path, PathKind kind) override;
  Status newMap() override;
  Result<MapView> captureView() override;
  Result<SweepScan> sweep(const SweepMotion& motion, const CropBox& crop) override;
  Result<InstrumentReading> measure(const ProbeSpec& spec, const ReadingRequest& request) override;
  void abort() override;
  /// ROS time in the middle of the last measurement's dwell (the arm at rest at the probing pose); zero before any.
  ros::Time lastMeasureStamp() const { return measured_at_; }

 private:
  RosChamberHardware(ros::NodeHandle& nh, const RosChamberHardwareConfig& config);
  void onJointState(const sensor_msgs::JointState::ConstPtr& msg);
  void onRobotStatus(const leaf_probe::RobotStatus::ConstPtr& msg);
  /// An error (ErrorCode::kRobotLost, "robot connection lost: ...") when ur_driver says the controller's connection
  /// or state stream is gone, or ur_driver itself went silent. Checked before and during every wait: in simulation
  /// the clock stops with the controller, and a wait in ROS time would never end.
  Status robotLink() const;
  /// ur_driver's last status says the robot is in a protective stop.
  bool inProtectiveStop() const;
  /// Waits `seconds` of ROS time (the simulation's clock in simulation) in wall-clock steps, ending early on a lost
  /// robot or a cancel.
  Status waitRosTime(double seconds);
  /// Sends the path and waits for the result; `times_s` (optional) are the waypoints' times from the start.
  Status runPath(const std::vector<JointVector>& path, const std::vector<double>& times_s, uint8_t mode);
  std::optional<JointVector> latestJoints(ros::Time* stamp = nullptr) const;

  ros::NodeHandle nh_;
  RosChamberHardwareConfig config_;
  UrKinematics kinematics_;
  ros::Subscriber joint_sub_;
  ros::Subscriber status_sub_;
  std::unique_ptr<actionlib::SimpleActionClient<leaf_probe::ExecutePathAction>> execute_;
  mutable std::mutex mutex_;
  std::optional<JointVector> joints_;
  ros::Time joints_stamp_;
  std::optional<leaf_probe::RobotStatus> robot_status_;
  ros::WallTime robot_status_received_;
  std::atomic<bool> aborted_{false};
  ros::Time measured_at_;
};

}  // namespace leaf_probe
