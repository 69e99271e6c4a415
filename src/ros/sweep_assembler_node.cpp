#include "leaf_probe/ros/sweep_assembler_node.h"

#include <pcl_conversions/pcl_conversions.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2_eigen/tf2_eigen.h>

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "leaf_probe/calibration/calibration_files.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/ros/params.h"

namespace leaf_probe {

namespace {

constexpr double kTfCacheS = 60.0;
constexpr double kMaxBufferLines = 1e6;
constexpr double kMaxWindowWaitS = 60.0;

SweepAssemblerConfig loadConfig(const ros::NodeHandle& pnh) {
  const std::string path = configFilePath(pnh, "config_file", "perception.yaml");
  auto yaml = loadYamlFile(path);
  if (!yaml) throw std::invalid_argument(yaml.error());
  auto config = loadSweepAssemblerConfig((*yaml)["sweep_assembly"], path);
  if (!config) throw std::invalid_argument(config.error());
  return *config;
}

Result<ScanProfile> toProfile(const sensor_msgs::PointCloud2& msg) {
  int found = 0;
  for (const auto& field : msg.fields) found += field.name == "x" || field.name == "y" || field.name == "z";
  if (found != 3) return Error{"profile without x/y/z fields"};
  ScanProfile profile;
  profile.stamp_s = msg.header.stamp.toSec();
  profile.points.reserve(static_cast<size_t>(msg.width) * msg.height);
  sensor_msgs::PointCloud2ConstIterator<float> x(msg, "x"), y(msg, "y"), z(msg, "z");
  for (; x != x.end(); ++x, ++y, ++z) profile.points.emplace_back(*x, *y, *z);
  return profile;
}

}  // namespace

SweepAssemblerNode::SweepAssemblerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh)
    : config_(loadConfig(pnh)), tf_buffer_(ros::Duration(kTfCacheS)), tf_listener_(tf_buffer_) {
  pnh.param("base_frame", base_frame_, base_frame_);
  pnh.param("flange_frame", flange_frame_, flange_frame_);
  pnh.param("use_tf_scanner_transform", use_tf_scanner_transform_, use_tf_scanner_transform_);
  // The profilometer's calibrated start delay (config/calibration/profilometer.yaml time_offset_s); none: 0.
  std::string calibration_dir;
  pnh.param("calibration_dir", calibration_dir, calibration_dir);
  auto offset = profilometerTimeOffset(calibration_dir);
  if (!offset) throw std::invalid_argument(offset.error());
  config_.time_offset_s = *offset;
  if (config_.time_offset_s != 0.0) {
    ROS_INFO_STREAM("sweep_assembler: profilometer time offset " << config_.time_offset_s * 1e3 << " ms ("
                                                                 << calibration_dir << ")");
  }
  auto lines = doubleParam(pnh, "buffer_lines", static_cast<double>(buffer_lines_), 1.0, kMaxBufferLines);
  if (!lines) throw std::invalid_argument(lines.error());
  buffer_lines_ = static_cast<size_t>(*lines);
  auto wait = doubleParam(pnh, "window_wait_s", window_wait_s_, 0.0, kMaxWindowWaitS);
  if (!wait) throw std::invalid_argument(wait.error());
  window_wait_s_ = *wait;
  ros::NodeHandle profile_nh(nh);
  profile_nh.setCallbackQueue(&profile_queue_);
  profiles_sub_ = profile_nh.subscribe("profiles", 4000, &SweepAssemblerNode::onProfile, this);
  profile_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &profile_queue_);
  profile_spinner_->start();
  cloud_pub_ = nh.advertise<sensor_msgs::PointCloud2>("plant_cloud", 1, true);
  service_ = nh.advertiseService("assemble_sweep", &SweepAssemblerNode::onAssemble, this);
}

SweepAssemblerNode::~SweepAssemblerNode() {
  if (profile_spinner_) profile_spinner_->stop();
}

void SweepAssemblerNode::onProfile(const sensor_msgs::PointCloud2::ConstPtr& msg) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    buffer_.push_back(msg);
    while (buffer_.size() > buffer_lines_) buffer_.pop_front();
    latest_stamp_s_ = std::max(latest_stamp_s_, msg->header.stamp.toSec());
  }
  arrived_.notify_all();
}

bool SweepAssemblerNode::onAssemble(leaf_probe::AssembleSweep::Request& request,
                                    leaf_probe::AssembleSweep::Response& response) {
  response.success = false;
  std::vector<sensor_msgs::PointCloud2::ConstPtr> window;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    // The lines up to the window's end may still be on their way (a sensor or a simulation that lags): wait until
    // one taken after the end has arrived, at most ~window_wait_s.
    // No line received at all: no stream to wait for.
    if (!request.end_stamp.isZero() && latest_stamp_s_ >= 0.0) {
      const double end_s = request.end_stamp.toSec();
      auto arrived = [&] { return latest_stamp_s_ + config_.time_offset_s >= end_s; };
      if (!arrived_.wait_for(lock, std::chrono::duration<double>(window_wait_s_), arrived)) {
        response.warnings.push_back(
            "the lines up to the end of the window had not arrived after " + std::to_string(window_wait_s_) +
            " s; the last one arrived was taken " +
            std::to_string(latest_stamp_s_ < 0.0 ? 0.0 : (end_s - latest_stamp_s_ - config_.time_offset_s) * 1e3) +
            " ms before the end");
      }
    }
    // Lines taken in the window: a line stamped t was taken at t + time_offset_s.
    for (const auto& msg : buffer_) {
      const double taken_s = msg->header.stamp.toSec() + config_.time_offset_s;
      const bool after_start = request.start_stamp.isZero() || taken_s >= request.start_stamp.toSec();
      const bool before_end = request.end_stamp.isZero() || taken_s <= request.end_stamp.toSec();
      if (after_start && before_end) window.push_back(msg);
    }
  }
  if (window.empty()) {
    response.message = "assemble_sweep: no profile buffered in the requested time window";
    return true;
  }
  SweepAssemblerConfig config = config_;
  if (!request.placement.empty()) config.placement = request.placement;
  if (config.placement != "speed_profile" && config.placement != "measured_poses") {
    response.message = "assemble_sweep: unknown placement '" + request.placement + "'";
    return true;
  }
  const std::string scanner_frame = window.front()->header.frame_id;
  if (use_tf_scanner_transform_ && !scanner_frame.empty()) {
    try {
      config.T_flange_scanner =
          tf2::transformToEigen(tf_buffer_.lookupTransform(flange_frame_, scanner_frame, ros::Time(0)));
    } catch (const tf2::TransformException& e) {
      response.warnings.push_back("no tf " + flange_frame_ + " -> " + scanner_frame +
                                  "; using T_flange_scanner from the config (" + e.what() + ")");
    }
  }
  // Line index n - 1 of Eq. 1 from the stamp relative to the first line, so dropped lines leave gaps.
  const double period_s = 1.0 / config.scan_rate_hz;
  const double t0 = request.start_stamp.isZero() ? window.front()->header.stamp.toSec() : request.start_stamp.toSec();
  std::vector<ScanProfile> profiles;
  profiles.reserve(window.size());
  size_t malformed = 0;
  for (const auto& msg : window) {
    auto profile = toProfile(*msg);
    if (!profile) {
      ++malformed;
      continue;
    }
    profile->line_index = std::llround((profile->stamp_s - t0) / period_s);
    profiles.push_back(std::move(*profile));
  }
  if (malformed > 0) response.warnings.push_back(std::to_string(malformed) + " malformed profile(s) skipped");

  CropBox crop;
  const Eigen::Vector3d crop_min = fromRos(request.crop_min), crop_max = fromRos(request.crop_max);
  if (!(crop_min.isZero() && crop_max.isZero())) {
    crop.min_m = crop_min;
    crop.max_m = crop_max;
  }
  const SweepAssembler assembler(config);
  Result<AssembledSweep> result = Error{"not run"};
  if (assembler.placement() == SweepPlacement::kSpeedProfile) {
    SweepMotion motion;
    motion.T_base_flange_start = fromRos(request.T_base_flange_start);
    motion.direction_base = fromRos(request.direction);
    motion.length_m = request.length_m;
    motion.speed_mps = request.speed_mps;
    motion.accel_mps2 = request.accel_mps2;
    motion.decel_mps2 = request.decel_mps2;
    result = assembler.assemble(profiles, motion, crop);
  } else {
    std::vector<StampedPose> poses;
    size_t missing = 0;
    for (const auto& profile : profiles) {
      try {
        // The flange where the line was taken (its stamp + the calibrated offset).
        const double taken_s = profile.stamp_s + config.time_offset_s;
        if (taken_s <= 0.0) {
          ++missing;
          continue;
        }
        const auto T = tf_buffer_.lookupTransform(base_frame_, flange_frame_, ros::Time(taken_s));
        poses.push_back({taken_s, tf2::transformToEigen(T)});
      } catch (const tf2::TransformException&) {
        ++missing;
      }
    }
    if (missing > 0) {
      response.warnings.push_back(std::to_string(missing) + " line(s) without a tf " + base_frame_ + " -> " +
                                  flange_frame_ + " at their stamp");
    }
    result = assembler.assemble(profiles, poses, crop);
  }
  if (!result) {
    response.message = "assemble_sweep: " + result.error();
    ROS_WARN_STREAM(response.message);
    return true;
  }
  response.warnings.insert(response.warnings.end(), result->warnings.begin(), result->warnings.end());
  pcl::toROSMsg(*result->cloud, response.cloud);
  response.cloud.header.frame_id = base_frame_;
  response.cloud.header.stamp = window.back()->header.stamp;
  response.lines = static_cast<uint32_t>(result->lines_used);
  response.missing_lines = static_cast<uint32_t>(result->missing_lines);
  for (const CoveredStretch& stretch : result->covered) {
    response.covered_from.push_back(toRosPoint(stretch.from_m));
    response.covered_to.push_back(toRosPoint(stretch.to_m));
  }
  response.success = true;
  response.message = std::to_string(result->lines_used) + " line(s), " + std::to_string(result->raw_points) +
                     " valid point(s) -> " + std::to_string(result->cloud->size()) + " voxel(s)";
  for (const auto& w : response.warnings) ROS_WARN_STREAM("assemble_sweep: " << w);
  cloud_pub_.publish(response.cloud);
  return true;
}

}  // namespace leaf_probe
