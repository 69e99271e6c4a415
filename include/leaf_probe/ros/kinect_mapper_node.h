// kinect_mapper node (paper, "3D mapping in a growth chamber"): fuses Kinect V2 views (iai_kinect2 topics) into
// the chamber map with the core ChamberMapper (flying-pixel filter, back-projection, self-filter, OctoMap), publishes
// `chamber_cloud` (the planner's obstacle input) and the occupied cells, and separates the plants by k-means.
//
// Threads: the depth/camera_info/joint_states callbacks run on their own queue and spinner, so capture_view (on the
// global queue) can wait for a frame; the mapper itself is used only from the global queue's service callbacks.
// The three topics are subscribed only while capture_view waits for its frame.
#pragma once

#include <leaf_probe/CaptureView.h>
#include <leaf_probe/SegmentPlants.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/synchronizer.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/perception/chamber_mapper.h"
#include "leaf_probe/perception/plant_clustering.h"
#include "leaf_probe/planning/collision_model_arm.h"

namespace leaf_probe {

/// A depth image (16UC1 millimetres, or 32FC1 metres: NaN = no return) with the intrinsics of its camera_info.
/// Fails with the reason for another encoding, a size that disagrees with camera_info or a short data buffer.
Result<DepthImage> depthImageFromRos(const sensor_msgs::Image& image, const sensor_msgs::CameraInfo& info);

/// x, y, z float32 cloud (height 1, dense).
sensor_msgs::PointCloud2 toRosCloud(const std::vector<Eigen::Vector3f>& points, const std::string& frame,
                                    const ros::Time& stamp);

/// The six UR joints by name from a joint state; fails naming a missing joint or a non-finite position.
Result<JointVector> jointsFromRos(const sensor_msgs::JointState& msg);

class KinectMapperNode {
 public:
  /// Parameters: ~config_dir (<package>/config: job.yaml sections job.mapping and job.plant_separation, robot.yaml),
  /// ~base_frame (base_link), ~capture_timeout_s (3.0), ~tf_timeout_s (0.5), ~self_filter (true: drop points on the
  /// robot at the joints of `joint_states` and on the fixed chamber parts), ~joint_state_max_age_s (1.0).
  /// Throws std::runtime_error (reported by runNode) for a bad configuration.
  KinectMapperNode(ros::NodeHandle& nh, ros::NodeHandle& pnh);
  ~KinectMapperNode();

 private:
  struct Frame {
    sensor_msgs::ImageConstPtr image;
    sensor_msgs::CameraInfoConstPtr info;
  };

  void onFrame(const sensor_msgs::ImageConstPtr& image, const sensor_msgs::CameraInfoConstPtr& info);
  void onJointState(const sensor_msgs::JointStateConstPtr& msg);
  bool onCaptureView(leaf_probe::CaptureView::Request& request, leaf_probe::CaptureView::Response& response);
  bool onClearMap(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);
  bool onSegmentPlants(leaf_probe::SegmentPlants::Request& request, leaf_probe::SegmentPlants::Response& response);

  /// Subscribes the depth image, camera_info and (with the self-filter) joint_states for its lifetime, forgetting
  /// what arrived before.
  class Listening {
   public:
    explicit Listening(KinectMapperNode& node);
    ~Listening();
    Listening(const Listening&) = delete;
    Listening& operator=(const Listening&) = delete;

   private:
    KinectMapperNode& node_;
  };

  Result<Frame> waitForFrameAfter(const ros::Time& call_time);
  Result<Isometry> cameraPose(const std::string& camera_frame, const ros::Time& stamp);
  Result<std::vector<Obb>> knownBoxes(const ros::Time& stamp);
  Status capture(leaf_probe::CaptureView::Response& response);
  void publishMap(const ros::Time& stamp);    // chamber_cloud and the occupied cells
  void publishCells(const ros::Time& stamp);  // the occupied cells only

  std::string base_frame_ = "base_link";
  double capture_timeout_s_ = 3.0;
  double tf_timeout_s_ = 0.5;
  bool self_filter_ = true;
  double joint_state_max_age_s_ = 1.0;
  /// A frame counts as taken at rest when the camera's tf at its stamp and the latest tf agree this closely.
  double still_translation_m_ = 0.002;
  double still_rotation_deg_ = 0.2;
  int default_num_plants_ = 4;
  PlantClusteringConfig plants_config_;
  std::unique_ptr<ChamberMapper> mapper_;
  std::unique_ptr<CollisionModelArm> arm_;

  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;

  // Sensor side: own queue and spinner (see the file comment).
  ros::CallbackQueue sensor_queue_;
  ros::NodeHandle sensor_nh_;  // on sensor_queue_
  std::string image_topic_, info_topic_, joint_topic_;
  using SyncPolicy = message_filters::sync_policies::ApproximateTime<sensor_msgs::Image, sensor_msgs::CameraInfo>;
  std::unique_ptr<message_filters::Subscriber<sensor_msgs::Image>> image_sub_;
  std::unique_ptr<message_filters::Subscriber<sensor_msgs::CameraInfo>> info_sub_;
  std::unique_ptr<message_filters::Synchronizer<SyncPolicy>> sync_;
  ros::Subscriber joint_sub_;
  std::unique_ptr<ros::AsyncSpinner> sensor_spinner_;

  std::mutex frame_mutex_;
  std::condition_variable frame_arrived_;
  std::optional<Frame> latest_frame_;
  ros::WallTime last_image_wall_, last_info_wall_;  // zero until the first message (per topic, unsynchronised)
  ros::WallTime listening_since_;                   // the current (or last) capture's subscription
  std::optional<sensor_msgs::JointState> latest_joints_;

  ros::ServiceServer capture_srv_, clear_srv_, segment_srv_;
  ros::Publisher cloud_pub_, cells_pub_, plants_pub_;
};

}  // namespace leaf_probe
