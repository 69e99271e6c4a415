// results_viewer node: shows a finished (or interrupted) job's results folder in rviz (launch/view_results.launch).
// Reads the folder once (probing/results_folder.h; a missing or truncated file or a bad row is one warning each,
// the rest is shown) and publishes, latched:
//   job_markers      visualization_msgs/MarkerArray, the same namespaces probe_coordinator publishes during a job
//                    (probing/job_markers.h), outcomes from probe_attempts.csv
//   chamber_cloud    sensor_msgs/PointCloud2, chamber_map.pcd (base_link)
//   ~summary         std_msgs/String: what was read, one line, then every warning, one per line
// and joint_states with the robot at home (robot.yaml home_rad), for robot_state_publisher.
// Parameters: ~dir (required), ~config_dir (default <package>/config: robot.yaml, job.yaml, the URDF's probe tip),
// ~frame_id (base_link), ~joint_states_rate_hz (10; 0 = no joint_states).
#pragma once

#include <ros/ros.h>

#include <string>

#include "leaf_probe/common/types.h"

namespace leaf_probe {

class ResultsViewerNode {
 public:
  ResultsViewerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh);

 private:
  void publishJoints(const ros::WallTimerEvent& event);

  ros::Publisher markers_pub_;
  ros::Publisher cloud_pub_;
  ros::Publisher summary_pub_;
  ros::Publisher joints_pub_;
  ros::WallTimer joints_timer_;
  JointVector home_ = JointVector::Zero();
};

}  // namespace leaf_probe
