// prmce_planner node: holds the PRMCE planner (core), fills its occupancy from obstacle clouds or from a client's
// points (add_obstacle_points, acknowledged with a revision), serves plan_path and clear_occupancy, and publishes rviz
// markers (roadmap, blocked edges, occupied cells, last path).
#pragma once

#include <leaf_probe/AddObstaclePoints.h>
#include <leaf_probe/PlanPath.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Empty.h>

#include <memory>
#include <string>
#include <vector>

#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/planning/planner_config.h"
#include "leaf_probe/planning/prmce_planner.h"

namespace leaf_probe {

class PrmcePlannerNode {
 public:
  /// Parameters: ~planner_config (default <pkg>/config/planner.yaml), ~robot_config (<pkg>/config/robot.yaml),
  /// ~roadmap_file (overrides the config's), ~build_missing_roadmap (bool, default false: a missing or refused
  /// file is an error; true builds and saves it first), ~roadmap_nodes (0 = the config's N; else N and the file
  /// <roadmap_file>.n<N>, as the job's prepareJob), ~cloud_topics (list, default [chamber_cloud]; [] when a job sets
  /// the occupancy through add_obstacle_points), ~frame_id (default base_link). Every change of the occupancy (cloud,
  /// clear_occupancy, add_obstacle_points) raises its revision; plan_path requests naming another revision are refused
  /// as stale. Throws std::runtime_error (reported by runNode) when the configuration or the roadmap is refused.
  /// ~blocked_edges (bool, default false: the blocked_edges marker is empty; thousands of lines hide the scene),
  /// ~blocked_edge_width_m (default 0.001), ~calibration_dir (default calibration/ beside ~robot_config; "cad" =
  /// the URDF's mounts): the arm is the job's (pipelineArmModel), so the roadmap hashes agree.
  PrmcePlannerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh);

 private:
  void onCloud(const sensor_msgs::PointCloud2ConstPtr& msg);
  bool onPlan(leaf_probe::PlanPath::Request& req, leaf_probe::PlanPath::Response& res);
  bool onClear(std_srvs::Empty::Request& req, std_srvs::Empty::Response& res);
  bool onAddPoints(leaf_probe::AddObstaclePoints::Request& req, leaf_probe::AddObstaclePoints::Response& res);
  void publishRoadmap();
  void publishOccupancy();
  void publishPath(const std::vector<JointVector>& path);

  std::string frame_id_ = "base_link";
  bool blocked_edges_ = false;
  double blocked_edge_width_m_ = 0.001;
  PlannerConfig config_;
  std::unique_ptr<CollisionModelArm> arm_;
  std::unique_ptr<PrmcePlanner> planner_;
  std::vector<ros::Subscriber> cloud_subs_;
  ros::ServiceServer plan_srv_, clear_srv_, add_srv_;
  uint64_t occupancy_revision_ = 1;
  ros::Publisher roadmap_pub_, markers_pub_, path_pub_;
  std::vector<Eigen::Vector3d> node_flange_;  // flange position of every roadmap node, for markers
};

}  // namespace leaf_probe
