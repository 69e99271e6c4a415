#include "leaf_probe/ros/sim/sim_sensors.h"

#include <pcl_conversions/pcl_conversions.h>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2_eigen/tf2_eigen.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/ros/params.h"
#include "leaf_probe/sim/calibration_routines.h"
#include "leaf_probe/sim/ground_truth.h"

namespace leaf_probe {
namespace {

constexpr double kDefaultKinectRateHz = 15.0;
constexpr double kMaxKinectRateHz = 30.0;  // the Kinect V2's frame rate
constexpr double kMaxTfLatencyS = 1.0;
constexpr double kTfWaitS = 0.0;           // never block a render on tf
constexpr double kProfilerBatchS = 0.005;  // lines are rendered in batches of this span
constexpr int kProfileQueue = 4000;        // 2 s of lines

std::string stringParam(ros::NodeHandle& pnh, const std::string& key, const std::string& fallback) {
  std::string value;
  return pnh.getParam(key, value) && !value.empty() ? value : fallback;
}

/// ~fixed_pose as an Isometry (roll, pitch, yaw about fixed x, y, z), or nullopt when not set.
std::optional<Isometry> fixedPoseParam(ros::NodeHandle& pnh) {
  auto values = doubleListParam(pnh, "fixed_pose", {}, 6);
  if (!values) throw std::runtime_error(values.error());
  if (values->empty()) return std::nullopt;
  const auto& v = *values;
  Isometry T = Isometry::Identity();
  T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  T.linear() = (Eigen::AngleAxisd(v[5], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(v[4], Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(v[3], Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return T;
}

geometry_msgs::TransformStamped toTransform(const Isometry& T, const std::string& parent, const std::string& child,
                                            const ros::Time& stamp) {
  geometry_msgs::TransformStamped msg = tf2::eigenToTransform(T);
  msg.header.frame_id = parent;
  msg.child_frame_id = child;
  msg.header.stamp = stamp;
  return msg;
}

YAML::Node sensorSection(ros::NodeHandle& pnh, const std::string& section, std::string& file) {
  file = configFilePath(pnh, "config", "sim.yaml");
  auto root = loadYamlFile(file);
  if (!root) throw std::runtime_error(root.error());
  for (const auto& kv : *root) {
    const std::string key = kv.first.as<std::string>();
    if (key != "kinect" && key != "profilometer" && key != "world") {
      throw std::runtime_error(file + ": unknown key '" + key + "'");
    }
  }
  return (*root)[section];
}

constexpr double kTruthBufferS = 2.0;

/// ~pose_source: "truth" (default) or "tf".
bool useTruth(ros::NodeHandle& pnh) {
  const std::string source = stringParam(pnh, "pose_source", "truth");
  if (source != "truth" && source != "tf") {
    throw std::runtime_error(pnh.getNamespace() + "/pose_source must be 'truth' or 'tf', got '" + source + "'");
  }
  return source == "truth";
}

}  // namespace

TrueArm::TrueArm(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  std::string file;
  const YAML::Node section = sensorSection(pnh, "world", file);
  auto world = loadWorldConfig(section, file);
  if (!world) throw std::runtime_error(world.error());
  world_ = *world;
  const std::string topic = stringParam(pnh, "truth_joint_states", "/fake_ur_controller/joint_states");
  sub_ = nh.subscribe(topic, 50, &TrueArm::onJointState, this);
}

void TrueArm::onJointState(const sensor_msgs::JointState& msg) {
  const auto q = jointsFromRos(msg);
  if (!q) {
    ROS_WARN_STREAM_THROTTLE(5.0, "true " << q.error());
    return;
  }
  const ros::Time stamp = msg.header.stamp.isZero() ? ros::Time::now() : msg.header.stamp;
  std::lock_guard<std::mutex> lock(mutex_);
  if (!states_.empty() && stamp < states_.back().first) states_.clear();  // time jumped back (sim time restart)
  states_.emplace_back(stamp, *q);
  while (!states_.empty() && (stamp - states_.front().first).toSec() > kTruthBufferS) states_.pop_front();
}

std::optional<Isometry> TrueArm::flangeAt(const ros::Time& t) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (size_t i = 1; i < states_.size(); ++i) {
    if (states_[i].first < t) continue;
    if (states_[i - 1].first > t) return std::nullopt;
    const double span = (states_[i].first - states_[i - 1].first).toSec();
    const double f = span > 0.0 ? (t - states_[i - 1].first).toSec() / span : 1.0;
    return kinematics_.forward(states_[i - 1].second + f * (states_[i].second - states_[i - 1].second));
  }
  return std::nullopt;
}

bool TrueArm::knownAfter(const ros::Time& t) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !states_.empty() && states_.back().first >= t;
}

std::optional<std::pair<ros::Time, Isometry>> TrueArm::latestFlange() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (states_.empty()) return std::nullopt;
  return std::make_pair(states_.back().first, kinematics_.forward(states_.back().second));
}

sensor_msgs::Image toRosDepthImage(const cv::Mat& depth_mm, const std::string& frame, const ros::Time& stamp) {
  sensor_msgs::Image msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = frame;
  msg.height = static_cast<uint32_t>(depth_mm.rows);
  msg.width = static_cast<uint32_t>(depth_mm.cols);
  msg.encoding = sensor_msgs::image_encodings::TYPE_16UC1;
  msg.is_bigendian = 0;
  msg.step = static_cast<uint32_t>(depth_mm.cols * sizeof(uint16_t));
  msg.data.resize(static_cast<size_t>(msg.step) * msg.height);
  for (int v = 0; v < depth_mm.rows; ++v) {
    std::memcpy(msg.data.data() + static_cast<size_t>(v) * msg.step, depth_mm.ptr<uint16_t>(v), msg.step);
  }
  return msg;
}

sensor_msgs::CameraInfo toRosCameraInfo(const PinholeIntrinsics& k, const std::string& frame, const ros::Time& stamp) {
  sensor_msgs::CameraInfo info;
  info.header.stamp = stamp;
  info.header.frame_id = frame;
  info.width = static_cast<uint32_t>(k.width_px);
  info.height = static_cast<uint32_t>(k.height_px);
  info.distortion_model = "plumb_bob";
  info.D.assign(5, 0.0);  // the rectified ("_rect") image has no distortion
  info.K = {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0};
  info.R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  info.P = {k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  return info;
}

sensor_msgs::PointCloud2 toRosProfile(const ProfileLine& line, const std::string& frame, const ros::Time& stamp) {
  sensor_msgs::PointCloud2 cloud;
  cloud.header.stamp = stamp;
  cloud.header.frame_id = frame;
  sensor_msgs::PointCloud2Modifier modifier(cloud);
  modifier.setPointCloud2Fields(3, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1, sensor_msgs::PointField::FLOAT32,
                                "z", 1, sensor_msgs::PointField::FLOAT32);
  modifier.resize(line.points.size());
  cloud.height = 1;
  cloud.width = static_cast<uint32_t>(line.points.size());
  cloud.is_dense = false;
  sensor_msgs::PointCloud2Iterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
  for (const auto& p : line.points) {
    *x = p.x();
    *y = p.y();
    *z = p.z();
    ++x;
    ++y;
    ++z;
  }
  return cloud;
}

Result<std::unique_ptr<SimWorld>> SimWorld::build(const SceneConfig& config,
                                                  const std::optional<CalibrationFixture>& fixture) {
  auto scene = buildScene(config);
  if (!scene) return Error{scene.error()};
  auto world = std::make_unique<SimWorld>();
  world->scene = std::move(*scene);
  world->fixture = fixture;
  if (fixture) world->chessboard = addFixtureToScene(world->scene, *fixture);
  auto caster = RayCaster::create(world->scene.mesh);
  if (!caster) return Error{caster.error()};
  world->caster = std::move(*caster);
  return world;
}

Result<std::unique_ptr<SimWorld>> SimWorld::withBlocks(const std::vector<BlockConfig>& blocks) const {
  SceneConfig config = scene.config;
  config.blocks = blocks;
  return build(config, fixture);
}

SceneConfig sceneOnWorldDay(ros::NodeHandle& pnh, const SceneConfig& config, WorldConfig world) {
  int day = world.day;
  pnh.param("day", day, day);
  if (day < 0) throw std::runtime_error(pnh.resolveName("day") + " must be 0 or more, got " + std::to_string(day));
  world.day = day;
  if (day > 0) ROS_INFO_STREAM(pnh.getNamespace() << ": world day " << day << " (plants aged, pots moved)");
  return sceneOnDay(config, world);
}

std::unique_ptr<SimWorld> SimWorld::fromParams(ros::NodeHandle& pnh) {
  const std::string path = sceneFileParam(pnh);
  auto config = loadSceneFile(path);
  if (!config) throw std::runtime_error(config.error());
  {
    std::string file;
    auto world = loadWorldConfig(sensorSection(pnh, "world", file), file);
    if (!world) throw std::runtime_error(world.error());
    *config = sceneOnWorldDay(pnh, *config, *world);
  }
  std::optional<CalibrationFixture> fixture;
  const std::string fixture_file = stringParam(pnh, "fixture", "");
  if (!fixture_file.empty()) {
    auto file = loadCalibrationRoutineFile(fixture_file);
    if (!file) throw std::runtime_error(file.error());
    fixture = file->fixture;
  }
  auto built = build(*config, fixture);
  if (!built) throw std::runtime_error(path + ": " + built.error());
  std::unique_ptr<SimWorld> world = std::move(*built);
  if (fixture) {
    ROS_INFO_STREAM(pnh.getNamespace() << ": calibration fixture of " << fixture_file << " in the world ("
                                       << (world->chessboard ? "a chessboard, " : "") << fixture->plates.size()
                                       << " plates" << (fixture->tcp_point_m ? ", the TCP post" : "") << ")");
  }
  const std::string prefix = stringParam(pnh, "ground_truth_prefix", "");
  if (!prefix.empty()) {
    if (auto s = exportGroundTruth(world->scene, prefix); !s) throw std::runtime_error(s.error());
    ROS_INFO_STREAM(pnh.getNamespace() << ": ground truth written to " << prefix
                                       << "_{leaves,scene}.ply, _labels.yaml");
  }
  ROS_INFO_STREAM(pnh.getNamespace() << ": scene '" << world->scene.config.name << "' (" << path
                                     << "): " << world->scene.plant_count << " plants, " << world->scene.mesh.size()
                                     << " triangles");
  return world;
}

SimKinect::SimKinect(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  world_ = SimWorld::fromParams(pnh);
  std::string file;
  const YAML::Node section = sensorSection(pnh, "kinect", file);
  auto config = loadKinectConfig(section, file);
  if (!config) throw std::runtime_error(config.error());
  auto rate_hz = doubleParam(pnh, "rate_hz", kDefaultKinectRateHz, 0.1, kMaxKinectRateHz);
  if (!rate_hz) throw std::runtime_error(rate_hz.error());
  base_frame_ = stringParam(pnh, "base_frame", "base_link");
  camera_frame_ = stringParam(pnh, "camera_frame", "kinect2_ir_optical_frame");
  kinect_ = std::make_unique<KinectModel>(*config, *world_->caster);
  fixed_pose_ = fixedPoseParam(pnh);
  if (!fixed_pose_ && useTruth(pnh)) {
    arm_ = std::make_unique<TrueArm>(nh, pnh);
    kinect_->setDepthBias(arm_->world().kinect_depth_bias_m);
  }
  // Every /tf message (robot_state_publisher at each joint state) would be buffered here for nothing.
  if (!fixed_pose_ && !arm_) tf_listener_ = std::make_unique<tf2_ros::TransformListener>(tf_buffer_);
  if (fixed_pose_)
    static_broadcaster_.sendTransform(toTransform(*fixed_pose_, base_frame_, camera_frame_, ros::Time::now()));
  image_pub_ = nh.advertise<sensor_msgs::Image>("kinect2/sd/image_depth_rect", 2);
  info_pub_ = nh.advertise<sensor_msgs::CameraInfo>("kinect2/sd/camera_info", 2);
  if (world_->chessboard) ir_pub_ = nh.advertise<sensor_msgs::Image>("kinect2/sd/image_ir_rect", 2);
  timer_ = nh.createTimer(ros::Duration(1.0 / *rate_hz), &SimKinect::render, this);
  pause_srv_ = pnh.advertiseService("pause", &SimKinect::onPause, this);
  // sim_world moved a block: the next frame renders the new world (the timer runs on the same queue).
  follower_ = std::make_unique<SimWorldFollower>(nh, pnh, [this, config = *config](const std::vector<BlockConfig>& b) {
    auto next = world_->withBlocks(b);
    if (!next) return Status(Error{next.error()});
    auto kinect = std::make_unique<KinectModel>(config, *(*next)->caster);
    if (arm_) kinect->setDepthBias(arm_->world().kinect_depth_bias_m);
    kinect_ = std::move(kinect);
    world_ = std::move(*next);
    return Status::Ok();
  });
}

bool SimKinect::onPause(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res) {
  paused_ = req.data;
  res.success = true;
  res.message = req.data ? "the Kinect is silent" : "the Kinect publishes again";
  ROS_WARN_STREAM("sim_kinect: " << res.message);
  return true;
}

void SimKinect::render(const ros::TimerEvent& /*event*/) {
  if (paused_) return;
  // As kinect2_bridge: nothing is processed while no one subscribes (kinect_mapper subscribes while capturing).
  if (image_pub_.getNumSubscribers() == 0 && info_pub_.getNumSubscribers() == 0 &&
      (!ir_pub_ || ir_pub_.getNumSubscribers() == 0)) {
    return;
  }
  if (fixed_pose_) {
    const ros::Time stamp = ros::Time::now();
    image_pub_.publish(toRosDepthImage(kinect_->render(*fixed_pose_).depth_mm, camera_frame_, stamp));
    info_pub_.publish(toRosCameraInfo(kinect_->intrinsics(), camera_frame_, stamp));
    publishIr(*fixed_pose_, stamp);
    return;
  }
  if (arm_) {
    // The true camera: the arm's true joints and the world's mount, never the pipeline's tf.
    const auto flange = arm_->latestFlange();
    if (!flange) {
      ROS_WARN_STREAM_THROTTLE(5.0, "sim_kinect: no true joint states yet");
      return;
    }
    const Isometry T_base_camera = flange->second * arm_->world().T_flange_kinect;
    const DepthFrame frame = kinect_->render(T_base_camera);
    image_pub_.publish(toRosDepthImage(frame.depth_mm, camera_frame_, flange->first));
    info_pub_.publish(toRosCameraInfo(kinect_->intrinsics(), camera_frame_, flange->first));
    publishIr(T_base_camera, flange->first);
    return;
  }
  geometry_msgs::TransformStamped T;
  try {
    T = tf_buffer_.lookupTransform(base_frame_, camera_frame_, ros::Time(0), ros::Duration(kTfWaitS));
  } catch (const tf2::TransformException& e) {
    ROS_WARN_STREAM_THROTTLE(5.0, "sim_kinect: no camera pose yet (" << e.what() << ")");
    return;
  }
  const Isometry T_base_camera = tf2::transformToEigen(T);
  // Stamp with the pose's time when tf is static (stamp 0) use now: the frame shows the world at that pose.
  const ros::Time stamp = T.header.stamp.isZero() ? ros::Time::now() : T.header.stamp;
  const DepthFrame frame = kinect_->render(T_base_camera);
  image_pub_.publish(toRosDepthImage(frame.depth_mm, camera_frame_, stamp));
  info_pub_.publish(toRosCameraInfo(kinect_->intrinsics(), camera_frame_, stamp));
  publishIr(T_base_camera, stamp);
}

void SimKinect::publishIr(const Isometry& T_base_camera, const ros::Time& stamp) {
  if (!world_->chessboard || ir_pub_.getNumSubscribers() == 0) return;
  const cv::Mat ir = renderIntensity(*kinect_, T_base_camera, world_->chessboard, ir_rng_);
  sensor_msgs::Image msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = camera_frame_;
  msg.height = static_cast<uint32_t>(ir.rows);
  msg.width = static_cast<uint32_t>(ir.cols);
  msg.encoding = sensor_msgs::image_encodings::MONO8;
  msg.step = static_cast<uint32_t>(ir.cols);
  msg.data.resize(static_cast<size_t>(msg.step) * msg.height);
  for (int v = 0; v < ir.rows; ++v)
    std::memcpy(msg.data.data() + static_cast<size_t>(v) * msg.step, ir.ptr<uint8_t>(v), msg.step);
  ir_pub_.publish(msg);
}

SimProfilometer::SimProfilometer(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  world_ = SimWorld::fromParams(pnh);
  std::string file;
  const YAML::Node section = sensorSection(pnh, "profilometer", file);
  auto config = loadProfilometerConfig(section, file);
  if (!config) throw std::runtime_error(config.error());
  auto latency = doubleParam(pnh, "tf_latency_s", tf_latency_s_, 0.0, kMaxTfLatencyS);
  if (!latency) throw std::runtime_error(latency.error());
  tf_latency_s_ = *latency;
  pnh.param("always_render", always_render_, false);
  base_frame_ = stringParam(pnh, "base_frame", "base_link");
  sensor_frame_ = stringParam(pnh, "sensor_frame", "profilometer_optical_frame");
  driver_style_ = stringParam(pnh, "driver_style", "sensor");
  if (driver_style_ != "sensor" && driver_style_ != "keyence_experimental") {
    throw std::runtime_error("~driver_style must be sensor or keyence_experimental, not '" + driver_style_ + "'");
  }
  if (driver_style_ == "keyence_experimental") {
    driver_frame_ = stringParam(pnh, "driver_frame", "sensor_optical_frame");
    auto every = doubleParam(pnh, "driver_poll_every", driver_poll_every_, 1.0, 100.0);
    auto driver_latency = doubleParam(pnh, "driver_latency_s", driver_latency_s_, 0.0, 1.0);
    auto driver_jitter = doubleParam(pnh, "driver_jitter_s", driver_jitter_s_, 0.0, 1.0);
    if (!every || !driver_latency || !driver_jitter) {
      throw std::runtime_error(!every            ? every.error()
                               : !driver_latency ? driver_latency.error()
                                                 : driver_jitter.error());
    }
    driver_poll_every_ = *every;
    driver_latency_s_ = *driver_latency;
    driver_jitter_s_ = *driver_jitter;
    ROS_INFO_STREAM("sim_profilometer: publishing as keyence_experimental does: every "
                    << driver_poll_every_ << " line(s), PCL PointXYZ layout, frame " << driver_frame_
                    << ", stamped on arrival " << driver_latency_s_ * 1e3 << " +- " << driver_jitter_s_ * 1e3
                    << " ms late");
  }
  model_ = std::make_unique<ProfilometerModel>(*config, *world_->caster);
  fixed_pose_ = fixedPoseParam(pnh);
  if (!fixed_pose_ && useTruth(pnh)) {
    arm_ = std::make_unique<TrueArm>(nh, pnh);
    rng_.seed(arm_->world().seed);
  }
  // As sim_kinect: /tf only for a pose that comes from it.
  if (!fixed_pose_ && !arm_) tf_listener_ = std::make_unique<tf2_ros::TransformListener>(tf_buffer_);
  auto velocity = doubleListParam(pnh, "sweep_velocity_m_s", {0.0, 0.0, 0.0}, 3);
  if (!velocity) throw std::runtime_error(velocity.error());
  sweep_velocity_m_s_ = Eigen::Vector3d((*velocity)[0], (*velocity)[1], (*velocity)[2]);
  auto length = doubleParam(pnh, "sweep_length_m", sweep_length_m_, 0.001, 10.0);
  if (!length) throw std::runtime_error(length.error());
  sweep_length_m_ = *length;
  sweep_start_ = ros::Time::now();
  if (fixed_pose_ && sweep_velocity_m_s_.isZero()) {
    static_broadcaster_.sendTransform(toTransform(*fixed_pose_, base_frame_, sensor_frame_, sweep_start_));
  } else if (fixed_pose_) {
    constexpr double kSweepTfRateHz = 100.0;
    tf_timer_ = nh.createTimer(ros::Duration(1.0 / kSweepTfRateHz), [this](const ros::TimerEvent& e) {
      broadcaster_.sendTransform(
          toTransform(*scriptedPose(e.current_real), base_frame_, sensor_frame_, e.current_real));
    });
  }
  profile_pub_ = nh.advertise<sensor_msgs::PointCloud2>("profiles", kProfileQueue);
  // Lockstep: fake_ur_controller holds the clock until this sensor has delivered (msg/sim/SimProgress.msg).
  progress_pub_ = nh.advertise<leaf_probe::SimProgress>("/sim/progress", 10);
  progress_.source = ros::this_node::getName().substr(ros::this_node::getName().rfind('/') + 1);
  // sim_world moved a block: built aside, swapped between two batches of lines.
  follower_ = std::make_unique<SimWorldFollower>(nh, pnh, [this, config = *config](const std::vector<BlockConfig>& b) {
    auto next = world_->withBlocks(b);
    if (!next) return Status(Error{next.error()});
    auto model = std::make_unique<ProfilometerModel>(config, *(*next)->caster);
    std::lock_guard<std::mutex> lock(model_mutex_);
    model_ = std::move(model);
    world_ = std::move(*next);
    return Status::Ok();
  });
  thread_ = std::thread(&SimProfilometer::run, this);
}

SimProfilometer::~SimProfilometer() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

std::optional<Isometry> SimProfilometer::scriptedPose(const ros::Time& t) const {
  if (!fixed_pose_) return std::nullopt;
  Isometry T = *fixed_pose_;
  const double speed = sweep_velocity_m_s_.norm();
  if (speed > 0.0) {
    const double period = sweep_length_m_ / speed;
    const double elapsed = std::fmod(std::max(0.0, (t - sweep_start_).toSec()), period);
    T.translation() += sweep_velocity_m_s_ * elapsed;
  }
  return T;
}

void SimProfilometer::publishLine(const ProfileLine& line, const ros::Time& taken, const ros::Time& sensor_stamp) {
  if (driver_style_ == "sensor") {
    profile_pub_.publish(toRosProfile(line, sensor_frame_, sensor_stamp));
    return;
  }
  // keyence_experimental: it polls one profile at a time, slower than the sensor takes them, and stamps each with
  // ros::Time::now() when it arrives (in microseconds, PCL's stamp), as a pcl::PointXYZ cloud: x across the line,
  // y = 0, z = +Inf out of range.
  if (lines_seen_++ % static_cast<uint64_t>(driver_poll_every_) != 0) return;
  const double late =
      std::max(0.0005, driver_latency_s_ + driver_jitter_s_ * std::normal_distribution<double>(0.0, 1.0)(rng_));
  last_arrival_s_ = std::max(last_arrival_s_ + 1e-6, taken.toSec() + late);
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.reserve(line.points.size());
  for (const auto& p : line.points) {
    const bool valid = p.allFinite();
    cloud.push_back(pcl::PointXYZ(valid ? p.x() : 0.0f, 0.0f, valid ? p.z() : std::numeric_limits<float>::infinity()));
  }
  cloud.header.frame_id = driver_frame_;
  cloud.header.stamp = static_cast<uint64_t>(std::llround(last_arrival_s_ * 1e6));
  cloud.is_dense = false;
  sensor_msgs::PointCloud2 msg;
  pcl::toROSMsg(cloud, msg);
  profile_pub_.publish(msg);
}

void SimProfilometer::run() {
  // Under simulated time the clock is zero until the first /clock message.
  while (running_ && ros::ok() && !ros::Time::waitForValid(ros::WallDuration(0.1))) {
  }
  const double period = model_->linePeriodS();
  ros::Time next_line = ros::Time::now() - ros::Duration(tf_latency_s_);
  while (running_ && ros::ok()) {
    ros::WallDuration(kProfilerBatchS).sleep();  // pacing of the line clock, not a wait for a result
    const ros::Time horizon = ros::Time::now() - ros::Duration(tf_latency_s_);
    if (!always_render_ && profile_pub_.getNumSubscribers() == 0) {
      next_line = horizon;  // nobody listens: nothing to deliver, nothing to hold the clock for
      progress_.delivered_until = next_line;
      progress_pub_.publish(progress_);
      continue;
    }
    if (horizon - next_line > ros::Duration(1.0)) {
      ROS_WARN_STREAM_THROTTLE(5.0,
                               "sim_profilometer: falling behind real time (or no true joint states for 1 s); "
                               "skipping to now");
      next_line = horizon;
    }
    std::lock_guard<std::mutex> lock(model_mutex_);
    bool waiting_for_truth = false;
    for (; next_line <= horizon; next_line += ros::Duration(period)) {
      if (const auto scripted = scriptedPose(next_line)) {
        const ProfileLine line = model_->scan(*scripted);
        publishLine(line, next_line, ros::Time(model_->reportedStamp(next_line.toSec())));
        continue;
      }
      if (arm_) {
        // The true scanner at the line's true acquisition time; the sensor stamps it the start delay early,
        // with jitter (world truth).
        const auto flange = arm_->flangeAt(next_line);
        if (!flange) {
          // The arm's truth for this instant has not arrived yet (its joint states come late under load): render
          // the line in a later batch rather than dropping it; an instant before the buffer gives no line.
          if (!arm_->knownAfter(next_line)) {
            waiting_for_truth = true;
            break;
          }
          continue;
        }
        const WorldConfig& w = arm_->world();
        const ProfileLine line = model_->scan(*flange * w.T_flange_profilometer);
        const double jitter = w.profilometer_jitter_s * std::normal_distribution<double>(0.0, 1.0)(rng_);
        const ros::Time stamp(std::max(0.0, next_line.toSec() - w.profilometer_start_delay_s + jitter));
        publishLine(line, next_line, stamp);
        continue;
      }
      // The scanner pose at the line's true acquisition time (tf interpolates between joint states).
      geometry_msgs::TransformStamped T;
      try {
        T = tf_buffer_.lookupTransform(base_frame_, sensor_frame_, next_line);
      } catch (const tf2::TransformException&) {
        try {
          T = tf_buffer_.lookupTransform(base_frame_, sensor_frame_, ros::Time(0));
          if (!T.header.stamp.isZero()) continue;  // a moving arm without data for this instant: no line
        } catch (const tf2::TransformException& e) {
          ROS_WARN_STREAM_THROTTLE(5.0, "sim_profilometer: no scanner pose yet (" << e.what() << ")");
          break;
        }
      }
      const ProfileLine line = model_->scan(tf2::transformToEigen(T));
      publishLine(line, next_line, ros::Time(model_->reportedStamp(next_line.toSec())));
    }
    if (!waiting_for_truth && next_line < horizon) next_line = horizon;
    progress_.delivered_until = next_line;
    progress_pub_.publish(progress_);
  }
}

}  // namespace leaf_probe
