// ur_driver: the ROS face of UrClient. Publishes joint_states (controller rate, controller timestamps mapped to
// ROS time), robot_status and /diagnostics; runs execute_path goals as one URScript program each; offers stop and
// the dashboard as services. docs/driver.md.
#pragma once

#include <actionlib/server/action_server.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <leaf_probe/DashboardCommand.h>
#include <leaf_probe/ExecutePathAction.h>
#include <leaf_probe/LoadProgram.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "leaf_probe/driver/controller_clock.h"
#include "leaf_probe/driver/ur_client.h"
#include "leaf_probe/driver/ur_driver_config.h"

namespace leaf_probe {

/// The six movable joints of a URDF in chain order (root to tip); fails unless there are exactly six.
Result<std::vector<std::string>> armJointNamesFromUrdf(const std::string& urdf_xml);

class UrDriverNode {
 public:
  /// Parameters: ~config (config/ur_driver.yaml); overrides ~robot_ip, ~urscript_port, ~realtime_port,
  /// ~rtde_port, ~dashboard_port, ~state_interface, ~stale_after_s, ~joint_speed_rad_s,
  /// ~joint_acceleration_rad_s2, ~blend_radius_m; joint names from /robot_description or ~urdf (default
  /// config/urdf/ur10_leaf_probe.urdf).
  UrDriverNode(ros::NodeHandle& nh, ros::NodeHandle& pnh);
  ~UrDriverNode();

 private:
  using Server = actionlib::ActionServer<leaf_probe::ExecutePathAction>;
  using GoalHandle = Server::GoalHandle;

  void onState(const ur::RobotState& state, std::chrono::steady_clock::time_point received);
  void publishStatus(const ros::WallTimerEvent& event);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat);
  /// Empty when motion may be sent now, else why not.
  std::string notReadyReason(const UrClientStatus& status) const;

  void onGoal(GoalHandle goal);
  void onCancel(GoalHandle goal);
  void execute(GoalHandle goal);
  /// Follows a sent path on the state stream until it ends (reached, cancelled, stopped, lost, failed or timed out)
  /// and finishes the goal; `status` is the one the path was checked against.
  void monitorPath(GoalHandle& goal, const std::vector<JointVector>& path, UrClientStatus status, double timeout_s,
                   const ros::Time& start);
  void finish(GoalHandle& goal, uint8_t code, const std::string& message, double error_rad, double duration_s);

  bool stop(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool dashboardTrigger(const std::string& command, const std::string& expected, std_srvs::Trigger::Response& res);
  bool dashboardCommand(leaf_probe::DashboardCommand::Request& req, leaf_probe::DashboardCommand::Response& res);
  bool loadProgram(leaf_probe::LoadProgram::Request& req, leaf_probe::LoadProgram::Response& res);
  Status sendStop();

  UrDriverConfig config_;
  std::vector<std::string> joint_names_;
  std::unique_ptr<UrClient> client_;

  ros::Publisher joint_states_pub_, status_pub_;
  ros::WallTimer status_timer_;
  diagnostic_updater::Updater updater_;
  std::vector<ros::ServiceServer> services_;

  // Motion: its own callback queue and spinner, so a slow dashboard call never delays a cancel or a stop.
  ros::CallbackQueue motion_queue_;
  std::unique_ptr<ros::AsyncSpinner> motion_spinner_;
  std::unique_ptr<Server> server_;
  std::mutex goal_mutex_;
  std::thread worker_;
  std::atomic<bool> goal_active_{false};
  std::atomic<bool> cancel_requested_{false};
  std::atomic<bool> stop_requested_{false};

  ControllerClock clock_;  // controller time -> ROS time (state thread only)
  size_t clock_jumps_seen_ = 0;
  std::optional<double> last_controller_time_s_;  ///< of the last state published (held states are not)
  std::string clock_epoch_param_;      // sim only: parameter holding the controller's clock epoch ("" : estimate)
  double clock_epoch_next_try_s_ = 0;  // wall time of the next look-up while it is missing
};

}  // namespace leaf_probe
