#include "leaf_probe/ros/results_viewer_node.h"

#include <ros/package.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <std_msgs/String.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/probing/job_markers.h"
#include "leaf_probe/probing/probe_job.h"
#include "leaf_probe/probing/results_folder.h"
#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/robot/urdf_frames.h"
#include "leaf_probe/ros/marker_conversions.h"

namespace leaf_probe {

namespace {

std::string readText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

sensor_msgs::PointCloud2 toCloud(const std::vector<Eigen::Vector3f>& points, const std::string& frame_id) {
  sensor_msgs::PointCloud2 cloud;
  cloud.header.frame_id = frame_id;
  cloud.header.stamp = ros::Time::now();
  sensor_msgs::PointCloud2Modifier modifier(cloud);
  modifier.setPointCloud2FieldsByString(1, "xyz");
  modifier.resize(points.size());
  sensor_msgs::PointCloud2Iterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
  for (const Eigen::Vector3f& p : points) {
    *x = p.x();
    *y = p.y();
    *z = p.z();
    ++x;
    ++y;
    ++z;
  }
  return cloud;
}

}  // namespace

ResultsViewerNode::ResultsViewerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  const std::string dir = pnh.param<std::string>("dir", "");
  if (dir.empty()) throw std::invalid_argument("~dir must name a results folder (view_results.launch dir:=DIR)");
  const std::string config_dir = pnh.param<std::string>("config_dir", ros::package::getPath("leaf_probe") + "/config");
  const std::string frame_id = pnh.param<std::string>("frame_id", "base_link");
  const double rate_hz = pnh.param("joint_states_rate_hz", 10.0);

  auto robot = loadRobotConfigFile(config_dir + "/robot.yaml");
  if (!robot) throw std::invalid_argument(robot.error());
  home_ = robot->home_rad;
  JobMarkerConfig config;
  if (auto frames = sensingUnitFromUrdf(readText(robot->urdf_path))) {
    config.tip_in_flange_m = frames->tip_in_flange_m;
  } else {
    ROS_WARN_STREAM("results_viewer: " << robot->urdf_path << ": " << frames.error()
                                       << "; probing poses drawn to the flange");
  }
  if (auto yaml = loadYamlFile(config_dir + "/job.yaml")) {
    if (auto job = loadProbeJobConfig(*yaml, config_dir + "/job.yaml")) {
      config.approach_distance_m = job->pose_search.approach_distance_m;
    }
  }

  auto folder = readResultsFolder(dir);
  if (!folder) throw std::invalid_argument(folder.error());
  for (const std::string& w : folder->warnings) ROS_WARN_STREAM("results_viewer: " << w);

  JobMarkers markers(config);
  markers.setPlants(folder->plantBoxes());
  size_t candidates = 0;
  for (const auto& [id, plant] : folder->plants) {
    markers.setSegmentation(id, plant.points, plant.labels, plant.candidates);
    candidates += plant.candidates.size();
  }
  for (const ProbeAttempt& a : folder->attempts) markers.addAttempt(a);

  markers_pub_ = nh.advertise<visualization_msgs::MarkerArray>("job_markers", 1, true);
  cloud_pub_ = nh.advertise<sensor_msgs::PointCloud2>("chamber_cloud", 1, true);
  summary_pub_ = pnh.advertise<std_msgs::String>("summary", 1, true);
  markers_pub_.publish(toRos(markers.markers(), frame_id, ros::Time::now()));
  if (!folder->chamber_map.empty()) cloud_pub_.publish(toCloud(folder->chamber_map, frame_id));

  std::ostringstream summary;
  summary << dir << ": " << folder->plants.size() << " plants, " << candidates << " candidates, "
          << folder->attempts.size() << " attempts, " << folder->chamber_map.size() << " map points, "
          << folder->warnings.size() << " warnings";
  for (const std::string& w : folder->warnings) summary << "\n" << w;
  std_msgs::String msg;
  msg.data = summary.str();
  summary_pub_.publish(msg);
  ROS_INFO_STREAM("results_viewer: " << msg.data.substr(0, msg.data.find('\n')));

  if (rate_hz > 0.0) {
    joints_pub_ = nh.advertise<sensor_msgs::JointState>("joint_states", 10);
    joints_timer_ = nh.createWallTimer(ros::WallDuration(1.0 / rate_hz), &ResultsViewerNode::publishJoints, this);
  }
}

void ResultsViewerNode::publishJoints(const ros::WallTimerEvent& /*event*/) {
  sensor_msgs::JointState msg;
  msg.header.stamp = ros::Time::now();
  msg.name.assign(kJointNames.begin(), kJointNames.end());
  msg.position.assign(home_.data(), home_.data() + kNumJoints);
  joints_pub_.publish(msg);
}

}  // namespace leaf_probe
