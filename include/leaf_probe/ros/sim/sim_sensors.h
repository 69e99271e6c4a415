// ROS shells of the simulated chamber's sensors: sim_kinect renders Kinect V2 depth frames (published as
// iai_kinect2 does), sim_profilometer one PointCloud2 profile per laser line, interpolated at each line's
// acquisition time, so it follows the arm as it moves. Where they render (~pose_source):
//  - "truth" (default): the simulated arm's true joints (the fake controller's ~joint_states) and the world's true
//    mounts (config/sim.yaml, section world), with the world's Kinect depth bias and profilometer start delay and
//    jitter; the pipeline's tf (robot_state_publisher + URDF/calibration) is its belief and is not used;
//  - "tf": the pose tf gives (replaying a real robot, or a test that moves a frame itself).
// Both follow ros::Time, so they run on sim time (/use_sim_time with a /clock).
#pragma once

#include <leaf_probe/SimProgress.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/SetBool.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <atomic>
#include <memory>
#include <optional>
#include <thread>

#include <sensor_msgs/JointState.h>

#include <deque>
#include <mutex>
#include <random>

#include "leaf_probe/robot/ur_kinematics.h"
#include "leaf_probe/ros/sim/sim_world.h"
#include "leaf_probe/sim/calibration_routines.h"
#include "leaf_probe/sim/kinect_model.h"
#include "leaf_probe/sim/profilometer_model.h"
#include "leaf_probe/sim/scene.h"
#include "leaf_probe/sim/simulated_chamber.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {

sensor_msgs::Image toRosDepthImage(const cv::Mat& depth_mm, const std::string& frame, const ros::Time& stamp);
sensor_msgs::CameraInfo toRosCameraInfo(const PinholeIntrinsics& k, const std::string& frame, const ros::Time& stamp);
/// One profile as an unorganised x, y, z float32 cloud (height 1, width = points), not dense: invalid are +Inf.
sensor_msgs::PointCloud2 toRosProfile(const ProfileLine& line, const std::string& frame, const ros::Time& stamp);

/// The scene on the simulated world's day: ~day (default: `world.day`) applied to `world`, then sceneOnDay (plants
/// aged, pots turned and moved). Every sim node builds its scene this way, so they all see the same day.
SceneConfig sceneOnWorldDay(ros::NodeHandle& pnh, const SceneConfig& config, WorldConfig world);

/// Loads the scene named by ~scene (a name under config/scenes or a path to a YAML file) and builds its ray caster.
/// Optionally writes the ground truth (~ground_truth_prefix). ~fixture (a config/calibration_routine.yaml path):
/// its calibration fixture (chessboard, plates, TCP post) is put into the world. Throws std::runtime_error with the
/// reason on failure.
struct SimWorld {
  Scene scene;
  std::optional<CalibrationFixture> fixture;   ///< ~fixture's, put into the scene
  std::optional<ChessboardTarget> chessboard;  ///< the fixture's board, seen in the IR image
  std::unique_ptr<RayCaster> caster;
  static std::unique_ptr<SimWorld> fromParams(ros::NodeHandle& pnh);
  /// The same world with its blocks replaced by `blocks` (sim_world moved one, ros/sim_world.h): scene, fixture
  /// and ray caster built anew; this one is unchanged.
  Result<std::unique_ptr<SimWorld>> withBlocks(const std::vector<BlockConfig>& blocks) const;
  /// Builds scene + fixture + ray caster from a scene configuration.
  static Result<std::unique_ptr<SimWorld>> build(const SceneConfig& config,
                                                 const std::optional<CalibrationFixture>& fixture);
};

/// The simulated arm's true joint states (~truth_joint_states, default /fake_ur_controller/joint_states), buffered
/// for 2 s, and the world's truth: the true flange pose at any recent time (linear interpolation).
class TrueArm {
 public:
  TrueArm(ros::NodeHandle& nh, ros::NodeHandle& pnh);
  /// T_base_flange at `t`; nullopt when no joint state brackets t (or, with latest, none at all).
  std::optional<Isometry> flangeAt(const ros::Time& t) const;
  std::optional<std::pair<ros::Time, Isometry>> latestFlange() const;
  /// Whether a true joint state at or after `t` has arrived (false: the truth for `t` may still come).
  bool knownAfter(const ros::Time& t) const;
  const WorldConfig& world() const { return world_; }

 private:
  void onJointState(const sensor_msgs::JointState& msg);

  WorldConfig world_;
  UrKinematics kinematics_;
  ros::Subscriber sub_;
  mutable std::mutex mutex_;
  std::deque<std::pair<ros::Time, JointVector>> states_;
};

class SimKinect {
 public:
  /// Parameters: ~scene (mockup_four_plants), ~config (config/sim.yaml, section kinect), ~rate_hz (15),
  /// ~base_frame (base_link), ~camera_frame (kinect2_ir_optical_frame), ~ground_truth_prefix ("" = none),
  /// ~fixed_pose ([x, y, z, roll, pitch, yaw] m/rad; set: used and broadcast as static tf), ~pose_source (truth |
  /// tf), ~truth_joint_states, ~fixture (a calibration fixture in the world; with a chessboard the IR image
  /// kinect2/sd/image_ir_rect, mono8, is published too, while someone subscribes). Service ~pause
  /// (std_srvs/SetBool): true silences the camera (a fault to test with), false lets it publish again.
  /// ~world_topic (/sim_world/blocks): the blocks sim_world places (ros/sim_world.h); "" keeps the start-up scene.
  SimKinect(ros::NodeHandle& nh, ros::NodeHandle& pnh);

 private:
  void render(const ros::TimerEvent& event);
  bool onPause(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res);
  void publishIr(const Isometry& T_base_camera, const ros::Time& stamp);

  std::unique_ptr<SimWorld> world_;
  std::unique_ptr<KinectModel> kinect_;
  std::string base_frame_, camera_frame_;
  std::optional<Isometry> fixed_pose_;
  std::unique_ptr<TrueArm> arm_;  ///< set when ~pose_source is truth
  tf2_ros::StaticTransformBroadcaster static_broadcaster_;
  tf2_ros::Buffer tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;  ///< only with ~pose_source tf (truth needs no /tf)
  ros::Publisher image_pub_, info_pub_, ir_pub_;
  std::mt19937 ir_rng_{7};
  ros::Timer timer_;
  ros::ServiceServer pause_srv_;
  std::atomic<bool> paused_{false};
  std::unique_ptr<SimWorldFollower> follower_;  ///< sim_world's blocks (the timer and it share one queue)
};

class SimProfilometer {
 public:
  /// Parameters: ~scene, ~config (section profilometer), ~base_frame (base_link), ~sensor_frame
  /// (profilometer_optical_frame), ~tf_latency_s (0.03: lines are rendered this far behind now, so the arm's tf
  /// is known at their time), ~always_render (false: only while someone subscribes), ~fixed_pose (as sim_kinect),
  /// ~sweep_velocity_m_s ([vx, vy, vz]; with ~fixed_pose the scanner moves from it at this velocity and starts over
  /// every ~sweep_length_m, broadcasting its pose on tf at 100 Hz: a stand-alone sweep without an arm),
  /// ~pose_source (truth | tf), ~truth_joint_states, ~world_topic (as sim_kinect), ~driver_style (sensor: lines
  /// stamped when taken, our layout; keyence_experimental: as that ROS driver publishes, every ~driver_poll_every
  /// (2) line, pcl::PointXYZ layout, frame ~driver_frame (sensor_optical_frame), stamped on arrival ~driver_latency_s
  /// (0.008) +- ~driver_jitter_s (0.003, normal) after the line was taken, in order).
  SimProfilometer(ros::NodeHandle& nh, ros::NodeHandle& pnh);
  ~SimProfilometer();

 private:
  void run();
  /// Publishes a line taken at `taken` as the configured driver does (sensor style: stamped `sensor_stamp`).
  void publishLine(const ProfileLine& line, const ros::Time& taken, const ros::Time& sensor_stamp);
  /// The scanner pose at time t from the parameters, or nullopt to use tf.
  std::optional<Isometry> scriptedPose(const ros::Time& t) const;

  std::unique_ptr<SimWorld> world_;
  std::unique_ptr<ProfilometerModel> model_;
  std::string base_frame_, sensor_frame_;
  double tf_latency_s_ = 0.1;
  bool always_render_ = false;
  std::string driver_style_ = "sensor";
  std::string driver_frame_;
  double driver_poll_every_ = 2.0;
  double driver_latency_s_ = 0.008;
  double driver_jitter_s_ = 0.003;
  uint64_t lines_seen_ = 0;
  double last_arrival_s_ = 0.0;
  std::optional<Isometry> fixed_pose_;
  std::unique_ptr<TrueArm> arm_;  ///< set when ~pose_source is truth
  std::mt19937 rng_{1};
  Eigen::Vector3d sweep_velocity_m_s_ = Eigen::Vector3d::Zero();
  double sweep_length_m_ = 0.3;
  ros::Time sweep_start_;
  tf2_ros::StaticTransformBroadcaster static_broadcaster_;
  tf2_ros::TransformBroadcaster broadcaster_;
  ros::Timer tf_timer_;
  tf2_ros::Buffer tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;  ///< only with ~pose_source tf (truth needs no /tf)
  ros::Publisher profile_pub_, progress_pub_;
  leaf_probe::SimProgress progress_;
  std::atomic<bool> running_{true};
  std::mutex model_mutex_;  ///< the line thread renders with model_ while sim_world's blocks may replace it
  std::unique_ptr<SimWorldFollower> follower_;
  std::thread thread_;
};

}  // namespace leaf_probe
