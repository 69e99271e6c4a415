#include "leaf_probe/ros/kinect_mapper_node.h"

#include <ros/package.h>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2_eigen/tf2_eigen.h>
#include <visualization_msgs/MarkerArray.h>
#include <boost/bind/bind.hpp>

#include <chrono>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "leaf_probe/common/byte_order.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/probing/probe_job.h"
#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/ros/marker_conversions.h"
#include "leaf_probe/ros/params.h"

namespace leaf_probe {

namespace {

constexpr int kSyncQueue = 10;
constexpr int kJointStateQueue = 10;
constexpr double kMaxTimeoutS = 60.0;
constexpr float kPlantBoxAlpha = 0.3f;
constexpr double kLabelHeightM = 0.04;
constexpr double kMetresPerMillimetre = 1e-3;

std::string stamped(const ros::Time& t) {
  std::ostringstream os;
  os << t.sec << "." << std::setw(9) << std::setfill('0') << t.nsec;
  return os.str();
}

std::string seconds(double s) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(2) << s;
  return os.str();
}

std_msgs::ColorRGBA colour(float r, float g, float b, float a) {
  std_msgs::ColorRGBA c;
  c.r = r;
  c.g = g;
  c.b = b;
  c.a = a;
  return c;
}

bool boolParam(const ros::NodeHandle& pnh, const std::string& key, bool fallback) {
  bool value = fallback;
  if (pnh.hasParam(key) && !pnh.getParam(key, value)) {
    throw std::runtime_error("parameter " + pnh.resolveName(key) + " must be true or false");
  }
  return value;
}

double checkedDouble(const ros::NodeHandle& pnh, const std::string& key, double fallback, double min, double max) {
  auto value = doubleParam(pnh, key, fallback, min, max);
  if (!value) throw std::runtime_error(value.error());
  return *value;
}

}  // namespace

Result<DepthImage> depthImageFromRos(const sensor_msgs::Image& image, const sensor_msgs::CameraInfo& info) {
  namespace enc = sensor_msgs::image_encodings;
  const bool millimetres = image.encoding == enc::TYPE_16UC1 || image.encoding == enc::MONO16;
  const bool metres = image.encoding == enc::TYPE_32FC1;
  if (!millimetres && !metres) {
    return Error{"depth image encoding '" + image.encoding + "' is not supported (16UC1 millimetres or 32FC1 metres)"};
  }
  // A depth image registered to another camera than its camera_info describes (iai_kinect2's sd images are in the
  // IR frame, qhd and hd in the colour frame) would be back-projected with the wrong intrinsics.
  if (!info.header.frame_id.empty() && image.header.frame_id != info.header.frame_id) {
    return Error{"depth image in frame '" + image.header.frame_id + "' but its camera_info in '" +
                 info.header.frame_id + "': subscribe the camera_info of the same resolution (sd, qhd or hd)"};
  }
  if (image.width != info.width || image.height != info.height) {
    return Error{"depth image is " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                 " but camera_info says " + std::to_string(info.width) + "x" + std::to_string(info.height)};
  }
  const size_t bytes_per_pixel = millimetres ? 2 : 4;
  if (image.step < image.width * bytes_per_pixel ||
      image.data.size() < static_cast<size_t>(image.step) * image.height) {
    return Error{"depth image data is too short for " + std::to_string(image.width) + "x" +
                 std::to_string(image.height) + " pixels (step " + std::to_string(image.step) + ", " +
                 std::to_string(image.data.size()) + " bytes)"};
  }
  DepthImage out;
  out.intrinsics = PinholeIntrinsics{
      static_cast<int>(image.width), static_cast<int>(image.height), info.K[0], info.K[4], info.K[2], info.K[5]};
  out.depth_mm.resize(static_cast<size_t>(image.width) * image.height);
  const bool swap = (image.is_bigendian != 0) != hostBigEndian();
  for (uint32_t v = 0; v < image.height; ++v) {
    const uint8_t* row = image.data.data() + static_cast<size_t>(v) * image.step;
    for (uint32_t u = 0; u < image.width; ++u) {
      uint16_t& d = out.depth_mm[static_cast<size_t>(v) * image.width + u];
      if (millimetres) {
        uint8_t b[2] = {row[2 * u], row[2 * u + 1]};
        if (swap) std::swap(b[0], b[1]);
        std::memcpy(&d, b, 2);
      } else {
        uint8_t b[4] = {row[4 * u], row[4 * u + 1], row[4 * u + 2], row[4 * u + 3]};
        if (swap) std::swap(b[0], b[3]), std::swap(b[1], b[2]);
        float m = 0.0f;
        std::memcpy(&m, b, 4);
        const double mm = m / kMetresPerMillimetre;
        d = std::isfinite(mm) && mm > 0.0 && mm < 65535.0 ? static_cast<uint16_t>(std::lround(mm)) : 0;
      }
    }
  }
  return out;
}

sensor_msgs::PointCloud2 toRosCloud(const std::vector<Eigen::Vector3f>& points, const std::string& frame,
                                    const ros::Time& stamp) {
  sensor_msgs::PointCloud2 cloud;
  cloud.header.frame_id = frame;
  cloud.header.stamp = stamp;
  sensor_msgs::PointCloud2Modifier modifier(cloud);
  modifier.setPointCloud2Fields(3, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1, sensor_msgs::PointField::FLOAT32,
                                "z", 1, sensor_msgs::PointField::FLOAT32);
  modifier.resize(points.size());
  cloud.height = 1;
  cloud.width = static_cast<uint32_t>(points.size());
  cloud.is_dense = true;
  if (!points.empty()) std::memcpy(cloud.data.data(), points.data(), points.size() * sizeof(Eigen::Vector3f));
  return cloud;
}

KinectMapperNode::KinectMapperNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) : tf_listener_(tf_buffer_) {
  std::string config_dir;
  if (!pnh.getParam("config_dir", config_dir) || config_dir.empty()) {
    config_dir = ros::package::getPath("leaf_probe") + "/config";
  }
  const std::string job_file = config_dir + "/job.yaml";
  auto yaml = loadYamlFile(job_file);
  if (!yaml) throw std::runtime_error(yaml.error());
  auto mapper_config = loadChamberMapperConfig(*yaml, job_file);
  if (!mapper_config) throw std::runtime_error(mapper_config.error());
  auto job_config = loadProbeJobConfig(*yaml, job_file);
  if (!job_config) throw std::runtime_error(job_config.error());
  plants_config_ = job_config->plants;
  default_num_plants_ = job_config->num_plants;
  mapper_ = std::make_unique<ChamberMapper>(*mapper_config);

  pnh.param<std::string>("base_frame", base_frame_, "base_link");
  capture_timeout_s_ = checkedDouble(pnh, "capture_timeout_s", capture_timeout_s_, 0.01, kMaxTimeoutS);
  tf_timeout_s_ = checkedDouble(pnh, "tf_timeout_s", tf_timeout_s_, 0.0, kMaxTimeoutS);
  joint_state_max_age_s_ = checkedDouble(pnh, "joint_state_max_age_s", joint_state_max_age_s_, 0.0, kMaxTimeoutS);
  still_translation_m_ = checkedDouble(pnh, "still_translation_m", still_translation_m_, 1e-5, 1.0);
  still_rotation_deg_ = checkedDouble(pnh, "still_rotation_deg", still_rotation_deg_, 1e-4, 90.0);
  self_filter_ = boolParam(pnh, "self_filter", true);
  if (self_filter_) {
    auto arm = CollisionModelArm::fromRobotConfigFile(config_dir + "/robot.yaml");
    if (!arm) throw std::runtime_error(arm.error());
    arm_ = std::move(*arm);
  }

  cloud_pub_ = nh.advertise<sensor_msgs::PointCloud2>("chamber_cloud", 1, true);
  cells_pub_ = pnh.advertise<visualization_msgs::MarkerArray>("map_cells", 1, true);
  plants_pub_ = pnh.advertise<visualization_msgs::MarkerArray>("plant_markers", 1, true);

  // Subscribed only while a capture waits for its frame (Listening): kinect2_bridge, like the simulated Kinect,
  // processes depth only while someone subscribes, and joint_states arrives at the driver's 125 Hz (1,000 messages
  // a wall second at time scale 8) that no one here reads between captures.
  sensor_nh_ = ros::NodeHandle(nh);
  sensor_nh_.setCallbackQueue(&sensor_queue_);
  image_topic_ = sensor_nh_.resolveName("kinect2/sd/image_depth_rect");
  info_topic_ = sensor_nh_.resolveName("kinect2/sd/camera_info");
  joint_topic_ = sensor_nh_.resolveName("joint_states");
  image_sub_ = std::make_unique<message_filters::Subscriber<sensor_msgs::Image>>();
  info_sub_ = std::make_unique<message_filters::Subscriber<sensor_msgs::CameraInfo>>();
  image_sub_->registerCallback(
      boost::function<void(const sensor_msgs::ImageConstPtr&)>([this](const sensor_msgs::ImageConstPtr&) {
        std::lock_guard<std::mutex> lock(frame_mutex_);
        last_image_wall_ = ros::WallTime::now();
      }));
  info_sub_->registerCallback(
      boost::function<void(const sensor_msgs::CameraInfoConstPtr&)>([this](const sensor_msgs::CameraInfoConstPtr&) {
        std::lock_guard<std::mutex> lock(frame_mutex_);
        last_info_wall_ = ros::WallTime::now();
      }));
  sync_ = std::make_unique<message_filters::Synchronizer<SyncPolicy>>(SyncPolicy(kSyncQueue), *image_sub_, *info_sub_);
  sync_->registerCallback(
      boost::bind(&KinectMapperNode::onFrame, this, boost::placeholders::_1, boost::placeholders::_2));
  sensor_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &sensor_queue_);
  sensor_spinner_->start();

  capture_srv_ = nh.advertiseService("capture_view", &KinectMapperNode::onCaptureView, this);
  clear_srv_ = nh.advertiseService("clear_map", &KinectMapperNode::onClearMap, this);
  segment_srv_ = nh.advertiseService("segment_plants", &KinectMapperNode::onSegmentPlants, this);
  publishMap(ros::Time::now());
  ROS_INFO_STREAM("kinect_mapper: " << job_file << ", OctoMap " << mapper_config->octomap.resolution_m
                                    << " m, map voxel " << mapper_config->map_voxel_size_m << " m, self-filter "
                                    << (self_filter_ ? "on" : "off") << ", depth on " << image_topic_
                                    << " (subscribed while capturing)");
}

KinectMapperNode::~KinectMapperNode() {
  if (sensor_spinner_) sensor_spinner_->stop();
}

KinectMapperNode::Listening::Listening(KinectMapperNode& node) : node_(node) {
  {
    std::lock_guard<std::mutex> lock(node_.frame_mutex_);
    node_.latest_frame_.reset();
    node_.latest_joints_.reset();
    node_.last_image_wall_ = node_.last_info_wall_ = ros::WallTime();
    node_.listening_since_ = ros::WallTime::now();
  }
  node_.image_sub_->subscribe(node_.sensor_nh_, node_.image_topic_, 2);
  node_.info_sub_->subscribe(node_.sensor_nh_, node_.info_topic_, 2);
  if (node_.self_filter_) {
    node_.joint_sub_ =
        node_.sensor_nh_.subscribe(node_.joint_topic_, kJointStateQueue, &KinectMapperNode::onJointState, &node_);
  }
}

KinectMapperNode::Listening::~Listening() {
  node_.image_sub_->unsubscribe();
  node_.info_sub_->unsubscribe();
  node_.joint_sub_.shutdown();
}

void KinectMapperNode::onFrame(const sensor_msgs::ImageConstPtr& image, const sensor_msgs::CameraInfoConstPtr& info) {
  {
    std::lock_guard<std::mutex> lock(frame_mutex_);
    latest_frame_ = Frame{image, info};
  }
  frame_arrived_.notify_all();
}

void KinectMapperNode::onJointState(const sensor_msgs::JointStateConstPtr& msg) {
  std::lock_guard<std::mutex> lock(frame_mutex_);
  latest_joints_ = *msg;
}

Result<KinectMapperNode::Frame> KinectMapperNode::waitForFrameAfter(const ros::Time& call_time) {
  std::unique_lock<std::mutex> lock(frame_mutex_);
  const bool arrived = frame_arrived_.wait_for(lock, std::chrono::duration<double>(capture_timeout_s_), [&] {
    return !ros::ok() || (latest_frame_ && latest_frame_->image->header.stamp > call_time);
  });
  if (arrived && latest_frame_ && latest_frame_->image->header.stamp > call_time) return *latest_frame_;
  const std::string& topic = image_topic_;
  std::string why;
  const ros::WallTime now = ros::WallTime::now();
  if (last_image_wall_.isZero()) {
    why = "no image has arrived in the " + seconds((now - listening_since_).toSec()) + " s since subscribing";
  } else if (last_info_wall_.isZero()) {
    why = "images arrive, but no camera_info on " + info_topic_;
  } else {
    why = "the last image arrived " + seconds((now - last_image_wall_).toSec()) + " s ago, the last camera_info " +
          seconds((now - last_info_wall_).toSec()) + " s ago";
    if (latest_frame_) why += ", stamped " + stamped(latest_frame_->image->header.stamp);
  }
  return Error{"no Kinect frame on " + topic + " within " + seconds(capture_timeout_s_) + " s (" + why + ")"};
}

Result<Isometry> KinectMapperNode::cameraPose(const std::string& camera_frame, const ros::Time& stamp) {
  if (camera_frame.empty()) return Error{"the depth image has no frame_id"};
  // The wait runs on the wall clock: tf2's own timeout is in ROS time, which a simulation at time scale 8 runs
  // through 8 times faster (0.5 s was 62 ms of wall time, too short for robot_state_publisher on a busy PC).
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(tf_timeout_s_);
  std::string why;
  while (!tf_buffer_.canTransform(base_frame_, camera_frame, stamp, ros::Duration(0), &why)) {
    if (ros::WallTime::now() >= deadline) {
      return Error{"no transform " + base_frame_ + " <- " + camera_frame + " at the image stamp " + stamped(stamp) +
                   " within " + seconds(tf_timeout_s_) + " s (wall): " + why};
    }
    ros::WallDuration(0.005).sleep();
  }
  try {
    return tf2::transformToEigen(tf_buffer_.lookupTransform(base_frame_, camera_frame, stamp));
  } catch (const tf2::TransformException& e) {
    return Error{"no transform " + base_frame_ + " <- " + camera_frame + " at the image stamp " + stamped(stamp) +
                 ": " + e.what()};
  }
}

Result<std::vector<Obb>> KinectMapperNode::knownBoxes(const ros::Time& stamp) {
  if (!self_filter_) return std::vector<Obb>{};
  std::optional<sensor_msgs::JointState> joints;
  // Right after start-up the first joint state may still be on its way: wait for it as long as for a frame.
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(capture_timeout_s_);
  while (true) {
    {
      std::lock_guard<std::mutex> lock(frame_mutex_);
      joints = latest_joints_;
    }
    if (joints || !ros::ok() || ros::WallTime::now() >= deadline) break;
    ros::WallDuration(0.01).sleep();
  }
  const std::string& topic = joint_topic_;
  if (!joints) {
    return Error{"self-filter: no joint state received on " + topic + " within " + seconds(capture_timeout_s_) +
                 " s (the robot's boxes need the joints; set ~self_filter false to map without it)"};
  }
  if (!joints->header.stamp.isZero() && (stamp - joints->header.stamp).toSec() > joint_state_max_age_s_) {
    return Error{"self-filter: the last joint state on " + topic + " is " +
                 seconds((stamp - joints->header.stamp).toSec()) + " s older than the image (more than " +
                 seconds(joint_state_max_age_s_) + " s)"};
  }
  auto q = jointsFromRos(*joints);
  if (!q) return Error{"self-filter: " + q.error()};
  std::vector<Obb> boxes = arm_->fixedBoxes();
  std::vector<Obb> moving;
  arm_->boxesInBase(*q, moving);
  boxes.insert(boxes.end(), moving.begin(), moving.end());
  return boxes;
}

bool KinectMapperNode::onCaptureView(leaf_probe::CaptureView::Request& request,
                                     leaf_probe::CaptureView::Response& response) {
  const Status status = [&]() -> Status {
    if (!request.imaging_pose.positions.empty()) {
      return Error{
          "imaging_pose is not supported: kinect_mapper does not move the arm; move it to the imaging pose "
          "first (through the driver) and call capture_view with an empty imaging_pose"};
    }
    return capture(response);
  }();
  response.success = status.ok();
  if (!status.ok()) {
    response.message = "capture_view: " + status.error();
    ROS_WARN_STREAM(response.message);
  }
  return true;
}

Status KinectMapperNode::capture(leaf_probe::CaptureView::Response& response) {
  // The first frame stamped after the call whose camera pose (tf at the stamp) is where the camera is now: a
  // frame whose pose at its stamp differs was taken while the arm moved, or the image and joint-state clocks
  // disagree; either way its points would land in the wrong place (walls not filtered, phantom plants).
  const ros::WallTime give_up = ros::WallTime::now() + ros::WallDuration(capture_timeout_s_);
  ros::Time after = ros::Time::now();
  const Listening listening(*this);
  std::optional<Frame> frame;
  Result<Isometry> T_base_camera = Error{"no frame"};
  for (;;) {
    auto next = waitForFrameAfter(after);
    if (!next) return Error{next.error()};
    T_base_camera = cameraPose(next->image->header.frame_id, next->image->header.stamp);
    if (!T_base_camera) return Error{T_base_camera.error()};
    auto T_latest = cameraPose(next->image->header.frame_id, ros::Time(0));
    if (!T_latest) return Error{T_latest.error()};
    const double moved_m = (T_latest->translation() - T_base_camera->translation()).norm();
    const double turned_deg =
        Eigen::AngleAxisd(T_latest->linear().transpose() * T_base_camera->linear()).angle() * 180.0 / M_PI;
    if (moved_m <= still_translation_m_ && turned_deg <= still_rotation_deg_) {
      frame = *next;
      break;
    }
    if (ros::WallTime::now() > give_up) {
      return Error{"the camera was not at rest: at the last frame's stamp " + stamped(next->image->header.stamp) +
                   " tf puts it " + seconds(moved_m * 1e3) + " mm and " + seconds(turned_deg) +
                   " deg from where it is now (is the arm still moving, or do the image and joint-state clocks "
                   "disagree?)"};
    }
    after = next->image->header.stamp;
  }
  const ros::Time stamp = frame->image->header.stamp;
  auto image = depthImageFromRos(*frame->image, *frame->info);
  if (!image) return Error{image.error()};
  auto boxes = knownBoxes(stamp);
  if (!boxes) return Error{boxes.error()};
  auto update = mapper_->addView(*image, *T_base_camera, *boxes);
  if (!update) return Error{"image stamped " + stamped(stamp) + ": " + update.error()};

  response.points_added = static_cast<uint32_t>(update->inserted);
  response.total_points = static_cast<uint32_t>(update->map_points);
  response.flying_pixels = static_cast<uint32_t>(update->flying_pixels);
  response.self_filtered = static_cast<uint32_t>(update->self_filtered);
  response.cleared = static_cast<uint32_t>(update->cleared);
  response.camera_pose = toRos(*T_base_camera);
  response.stamp = stamp;
  response.cloud = toRosCloud(mapper_->pointsFloat(), base_frame_, stamp);
  const std::string octomap = mapper_->octomapBinary();
  response.octomap.assign(octomap.begin(), octomap.end());
  std::ostringstream message;
  message << "view " << mapper_->stats().views << ": " << update->pixels_valid << " points, " << update->flying_pixels
          << " flying pixels removed, " << update->self_filtered << " self-filtered, " << update->cleared
          << " cleared; map " << update->map_points << " points, " << update->occupied_cells << " occupied cells ("
          << seconds(update->total_ms) << " ms)";
  response.message = message.str();
  ROS_INFO_STREAM("capture_view: " << response.message);
  cloud_pub_.publish(response.cloud);
  publishCells(stamp);
  return Status::Ok();
}

void KinectMapperNode::publishMap(const ros::Time& stamp) {
  cloud_pub_.publish(toRosCloud(mapper_->pointsFloat(), base_frame_, stamp));
  publishCells(stamp);
}

void KinectMapperNode::publishCells(const ros::Time& stamp) {
  visualization_msgs::MarkerArray array;
  visualization_msgs::Marker clear;
  clear.action = visualization_msgs::Marker::DELETEALL;
  array.markers.push_back(clear);
  std::vector<double> sizes;
  const std::vector<Eigen::Vector3d> cells = mapper_->occupiedCells(&sizes);
  std::map<double, size_t> marker_of_size;
  for (size_t i = 0; i < cells.size(); ++i) {
    auto it = marker_of_size.find(sizes[i]);
    if (it == marker_of_size.end()) {
      visualization_msgs::Marker m;
      m.header.frame_id = base_frame_;
      m.header.stamp = stamp;
      m.ns = "occupied_cells";
      m.id = static_cast<int>(marker_of_size.size());
      m.type = visualization_msgs::Marker::CUBE_LIST;
      m.pose.orientation.w = 1.0;
      m.scale.x = m.scale.y = m.scale.z = sizes[i];
      m.color = colour(0.2f, 0.6f, 1.0f, 0.8f);
      it = marker_of_size.emplace(sizes[i], array.markers.size()).first;
      array.markers.push_back(m);
    }
    array.markers[it->second].points.push_back(toRosPoint(cells[i]));
  }
  cells_pub_.publish(array);
}

bool KinectMapperNode::onClearMap(std_srvs::Trigger::Request& /*request*/, std_srvs::Trigger::Response& response) {
  const size_t views = mapper_->stats().views, points = mapper_->size();
  mapper_->clear();
  publishMap(ros::Time::now());
  response.success = true;
  response.message = "cleared the map (" + std::to_string(views) + " views, " + std::to_string(points) + " points)";
  ROS_INFO_STREAM("clear_map: " << response.message);
  return true;
}

bool KinectMapperNode::onSegmentPlants(leaf_probe::SegmentPlants::Request& request,
                                       leaf_probe::SegmentPlants::Response& response) {
  const auto start = std::chrono::steady_clock::now();
  const int k = request.num_plants == 0 ? default_num_plants_ : static_cast<int>(request.num_plants);
  response.map_points = static_cast<uint32_t>(mapper_->size());
  if (mapper_->empty()) {
    response.success = false;
    response.message = "segment_plants: the chamber map is empty (" + std::to_string(mapper_->stats().views) +
                       " views since the last clear): call capture_view first";
    ROS_WARN_STREAM(response.message);
    return true;
  }
  auto boxes = clusterPlants(mapper_->pointsFloat(), k, plants_config_);
  response.runtime_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  if (!boxes) {
    response.success = false;
    response.message = "segment_plants: " + boxes.error();
    ROS_WARN_STREAM(response.message);
    return true;
  }
  visualization_msgs::MarkerArray array;
  visualization_msgs::Marker clear;
  clear.action = visualization_msgs::Marker::DELETEALL;
  array.markers.push_back(clear);
  const ros::Time now = ros::Time::now();
  for (const PlantBox& b : *boxes) {
    leaf_probe::PlantRegion region;
    region.id = static_cast<uint32_t>(b.id);
    region.min_corner = toRosPoint(b.min_m);
    region.max_corner = toRosPoint(b.max_m);
    region.centroid = toRosPoint(b.centroid_m);
    region.points = static_cast<uint32_t>(b.points);
    response.plants.push_back(region);

    visualization_msgs::Marker box;
    box.header.frame_id = base_frame_;
    box.header.stamp = now;
    box.ns = "plant_boxes";
    box.id = b.id;
    box.type = visualization_msgs::Marker::CUBE;
    box.pose.position = toRosPoint((b.min_m + b.max_m) / 2.0);
    box.pose.orientation.w = 1.0;
    const Eigen::Vector3d size = b.max_m - b.min_m;
    box.scale.x = size.x();
    box.scale.y = size.y();
    box.scale.z = size.z();
    box.color = toRos(distinctColour(b.id));  // the shared palette: plant k as in job_markers
    box.color.a = kPlantBoxAlpha;
    array.markers.push_back(box);
    visualization_msgs::Marker label = box;
    label.ns = "plant_labels";
    label.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
    label.pose.position.z = b.max_m.z() + kLabelHeightM;
    label.scale.x = label.scale.y = 0.0;
    label.scale.z = kLabelHeightM;
    label.color = colour(1.0f, 1.0f, 1.0f, 1.0f);
    label.text = "plant " + std::to_string(b.id);
    array.markers.push_back(label);
  }
  plants_pub_.publish(array);
  response.success = true;
  response.message = std::to_string(boxes->size()) + " plants from " + std::to_string(mapper_->size()) +
                     " map points in " + seconds(response.runtime_ms) + " ms";
  ROS_INFO_STREAM("segment_plants: " << response.message);
  return true;
}

}  // namespace leaf_probe
