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
#include "leaf_probe/ros/profile_messages.h"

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

// The frame whose placement the config's T_flange_scanner describes: a profile in this frame that tf does not know is
// placed with the config's mount; any other unknown frame is refused.
const std::string kConfigScannerFrame = "profilometer_optical_frame";

// A jitter in the stamps beyond this (and two line periods) with `stamps: acquisition` says the driver stamps on
// arrival. Our simulated sensor's own jitter is 0.2 ms.
constexpr double kArrivalJitterS = 0.001;
// Lines arriving (median) more than this share of ~window_wait_s after they were taken are late: a sweep's last
// lines then keep its request waiting, and a little more delay loses them. (Our simulated profilometer's lines
// come 0.1-0.2 s late in simulated time: it renders behind the clock, in batches.)
constexpr double kLateShareOfWait = 0.25;
constexpr double kDriverWarnPeriodS = 60.0;
constexpr double kBackwardsToleranceS = 0.05;

/// The lines' timing: with arrival stamps, re-timed from the arrival order (and the scan rate set to the measured
/// period); else each line's index from its stamp. False (response.message set) when the re-timing fails.
bool timeLines(const leaf_probe::AssembleSweep::Request& request, std::vector<ScanProfile>& profiles,
               SweepAssemblerConfig& config, LineRetiming& retiming, leaf_probe::AssembleSweep::Response& response) {
  if (config.stamps == "arrival") {
    auto fit = retimeArrivalStamps(profiles);
    if (!fit) {
      response.message = "assemble_sweep: re-timing the arrival stamps: " + fit.error();
      return false;
    }
    retiming = *fit;
    // The core counts lost lines from the re-timed span at the measured period.
    if (retiming.period_s > 0.0) config.scan_rate_hz = 1.0 / retiming.period_s;
  } else {
    // Line index n - 1 of Eq. 1 from the stamp relative to the first line, so dropped lines leave gaps.
    const double period_s = 1.0 / config.scan_rate_hz;
    const double t0 = request.start_stamp.isZero() ? profiles.front().stamp_s : request.start_stamp.toSec();
    for (auto& profile : profiles) profile.line_index = std::llround((profile.stamp_s - t0) / period_s);
  }
  return true;
}

/// The request's crop box; both corners zero: none.
CropBox requestedCrop(const leaf_probe::AssembleSweep::Request& request) {
  CropBox crop;
  const Eigen::Vector3d crop_min = fromRos(request.crop_min), crop_max = fromRos(request.crop_max);
  if (!(crop_min.isZero() && crop_max.isZero())) {
    crop.min_m = crop_min;
    crop.max_m = crop_max;
  }
  return crop;
}

/// The sweep's commanded motion, for the speed-profile placement.
SweepMotion requestedMotion(const leaf_probe::AssembleSweep::Request& request) {
  SweepMotion motion;
  motion.T_base_flange_start = fromRos(request.T_base_flange_start);
  motion.direction_base = fromRos(request.direction);
  motion.length_m = request.length_m;
  motion.speed_mps = request.speed_mps;
  motion.accel_mps2 = request.accel_mps2;
  motion.decel_mps2 = request.decel_mps2;
  return motion;
}

/// The assembled sweep into the response: its warnings, cloud (header left to the caller), counts, timing and
/// covered stretches, and the summary message.
void fillAssembled(const AssembledSweep& result, const SweepAssemblerConfig& config, const LineRetiming& retiming,
                   size_t empty, leaf_probe::AssembleSweep::Response& response) {
  response.warnings.insert(response.warnings.end(), result.warnings.begin(), result.warnings.end());
  pcl::toROSMsg(*result.cloud, response.cloud);
  response.lines = static_cast<uint32_t>(result.lines_used);
  response.missing_lines = static_cast<uint32_t>(result.missing_lines);
  response.line_period_s = 1.0 / config.scan_rate_hz;
  response.stamp_jitter_s = retiming.jitter_s;
  for (const CoveredStretch& stretch : result.covered) {
    response.covered_from.push_back(toRosPoint(stretch.from_m));
    response.covered_to.push_back(toRosPoint(stretch.to_m));
  }
  response.success = true;
  response.message = std::to_string(result.lines_used) + " line(s) (" + std::to_string(empty) +
                     " with no valid point), " + std::to_string(result.raw_points) + " valid point(s) -> " +
                     std::to_string(result.cloud->size()) + " voxel(s)";
  if (config.stamps == "arrival") {
    response.message += "; re-timed at " + std::to_string(1.0 / config.scan_rate_hz) + " Hz, arrival jitter " +
                        std::to_string(retiming.jitter_s * 1e3) + " ms RMS";
  }
}

}  // namespace

SweepAssemblerNode::SweepAssemblerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh)
    : config_(loadConfig(pnh)), tf_buffer_(ros::Duration(kTfCacheS)), tf_listener_(tf_buffer_) {
  pnh.param("base_frame", base_frame_, base_frame_);
  pnh.param("flange_frame", flange_frame_, flange_frame_);
  pnh.param("use_tf_scanner_transform", use_tf_scanner_transform_, use_tf_scanner_transform_);
  pnh.param("profile_frame", profile_frame_, profile_frame_);
  std::string stamps;
  pnh.param("profile_stamps", stamps, stamps);
  if (!stamps.empty()) {
    if (stamps != "acquisition" && stamps != "arrival") {
      throw std::invalid_argument("~profile_stamps must be acquisition or arrival, not '" + stamps + "'");
    }
    config_.stamps = stamps;
  }
  if (config_.stamps == "arrival") {
    ROS_INFO_STREAM(
        "sweep_assembler: profiles are stamped on arrival; each sweep is re-timed from the arrival order "
        "and the measured line period");
  }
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
  const double stamp_s = msg->header.stamp.toSec();
  const double received_s = ros::Time::now().toSec();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // A stamp well before the latest one (a clock that jumped back, a restarted driver): never placed, counted for
    // the next sweep. Less than that is a sensor's stamp jitter, which the assembly sorts out.
    if (stamp_s < latest_stamp_s_ - kBackwardsToleranceS) {
      ++backwards_;
      return;
    }
    buffer_.push_back({msg, received_s});
    while (buffer_.size() > buffer_lines_) buffer_.pop_front();
    latest_stamp_s_ = std::max(latest_stamp_s_, stamp_s);
  }
  arrived_.notify_all();
}

void SweepAssemblerNode::checkDelivery(const std::vector<BufferedLine>& window, const LineRetiming* retiming) {
  const double now = ros::WallTime::now().toSec();
  if (window.size() < 16 || now < next_driver_warning_s_) return;
  std::vector<double> delays;
  delays.reserve(window.size());
  for (const auto& line : window) {
    delays.push_back(line.received_s - (line.msg->header.stamp.toSec() + config_.time_offset_s));
  }
  std::nth_element(delays.begin(), delays.begin() + delays.size() / 2, delays.end());
  const double late_s = delays[delays.size() / 2];
  if (late_s > kLateShareOfWait * window_wait_s_) {
    ROS_WARN_STREAM("sweep_assembler: profiles arrive " << late_s * 1e3
                                                        << " ms (median) after they were taken. A sweep waits up to "
                                                           "~window_wait_s ("
                                                        << window_wait_s_
                                                        << " s) for its last lines; check the driver's polling and "
                                                           "the PC's load, or raise window_wait_s.");
    next_driver_warning_s_ = now + kDriverWarnPeriodS;
  }
  if (config_.stamps == "acquisition") {
    std::vector<ScanProfile> stamps(window.size());
    for (size_t i = 0; i < window.size(); ++i) stamps[i].stamp_s = window[i].msg->header.stamp.toSec();
    auto fit = retimeArrivalStamps(stamps);
    if (fit && fit->period_s > 0.0 && fit->jitter_s > std::max(kArrivalJitterS, 2.0 * fit->period_s)) {
      ROS_WARN_STREAM("sweep_assembler: profile stamps scatter "
                      << fit->jitter_s * 1e3 << " ms RMS about a steady line rate of " << 1.0 / fit->period_s
                      << " Hz: the driver seems to stamp lines when they arrive, not when they are taken. Set "
                         "profile_stamps:=arrival (bringup.launch) and calibrate the profilometer's time offset "
                         "through this driver (docs/driver.md).");
      next_driver_warning_s_ = now + kDriverWarnPeriodS;
    }
  } else if (retiming && config_.time_offset_s == 0.0) {
    ROS_WARN_STREAM(
        "sweep_assembler: profiles are stamped on arrival but the profilometer has no calibrated time "
        "offset: lines are placed late by the driver's whole latency. Run the time-offset calibration "
        "through this driver (calibrate.launch profile_stamps:=arrival, docs/driver.md).");
    next_driver_warning_s_ = now + kDriverWarnPeriodS;
  } else if (retiming && config_.time_offset_s > 0.0) {
    // A line stamped when it arrived was taken before its stamp: the offset must be negative.
    ROS_WARN_STREAM("sweep_assembler: profiles are stamped on arrival, but the calibrated time offset is +"
                    << config_.time_offset_s * 1e3
                    << " ms, which only a sensor's own stamps can have: the calibration was made through another "
                       "driver. Run the time-offset calibration through this one (calibrate.launch "
                       "profile_stamps:=arrival, docs/driver.md).");
    next_driver_warning_s_ = now + kDriverWarnPeriodS;
  } else if (retiming && retiming->jitter_s > 0.5 * -config_.time_offset_s) {
    ROS_WARN_STREAM("sweep_assembler: arrival stamps scatter "
                    << retiming->jitter_s * 1e3 << " ms RMS, against a calibrated latency of "
                    << -config_.time_offset_s * 1e3
                    << " ms; lines are re-timed, but an uneven driver costs accuracy: check its polling and the load.");
    next_driver_warning_s_ = now + kDriverWarnPeriodS;
  }
}

std::vector<SweepAssemblerNode::BufferedLine> SweepAssemblerNode::takeWindow(
    const leaf_probe::AssembleSweep::Request& request, leaf_probe::AssembleSweep::Response& response) {
  std::vector<BufferedLine> window;
  size_t backwards = 0;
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
    // Lines taken in the window: a line stamped t was taken at t + time_offset_s (for arrival stamps, roughly: the
    // re-timing below moves a line by the jitter only).
    for (const auto& line : buffer_) {
      const double taken_s = line.msg->header.stamp.toSec() + config_.time_offset_s;
      const bool after_start = request.start_stamp.isZero() || taken_s >= request.start_stamp.toSec();
      const bool before_end = request.end_stamp.isZero() || taken_s <= request.end_stamp.toSec();
      if (after_start && before_end) window.push_back(line);
    }
    backwards = backwards_;
    backwards_ = 0;
  }
  if (backwards > 0) {
    response.warnings.push_back(std::to_string(backwards) +
                                " profile(s) stamped before the line received ahead of them (a clock that jumped "
                                "back, a restarted driver) were dropped, not placed");
  }
  return window;
}

bool SweepAssemblerNode::lookUpScannerMount(const std::string& scanner_frame, SweepAssemblerConfig& config,
                                            leaf_probe::AssembleSweep::Response& response) {
  try {
    config.T_flange_scanner =
        tf2::transformToEigen(tf_buffer_.lookupTransform(flange_frame_, scanner_frame, ros::Time(0)));
  } catch (const tf2::TransformException& e) {
    if (scanner_frame != kConfigScannerFrame) {
      response.message = "assemble_sweep: the profiles are in frame '" + scanner_frame + "', which tf does not know (" +
                         flange_frame_ + " -> " + scanner_frame +
                         "); none placed. Set ~profile_frame (launch arg profile_frame) to the URDF's profilometer "
                         "frame, " +
                         kConfigScannerFrame;
      ROS_WARN_STREAM(response.message);
      return false;
    }
    response.warnings.push_back("no tf " + flange_frame_ + " -> " + scanner_frame +
                                "; using T_flange_scanner from the config (" + e.what() + ")");
  }
  return true;
}

std::vector<ScanProfile> SweepAssemblerNode::decodeWindow(const std::vector<BufferedLine>& window,
                                                          const std::string& scanner_frame, size_t& empty,
                                                          leaf_probe::AssembleSweep::Response& response) const {
  std::vector<ScanProfile> profiles;
  profiles.reserve(window.size());
  size_t malformed = 0, other_frame = 0;
  std::string malformed_reason;
  for (const auto& line : window) {
    if (profile_frame_.empty() && line.msg->header.frame_id != scanner_frame) {
      ++other_frame;
      continue;
    }
    auto decoded = decodeProfile(*line.msg);
    if (!decoded) {
      if (malformed++ == 0) malformed_reason = decoded.error();
      continue;
    }
    if (decoded->points.empty()) ++empty;
    ScanProfile profile;
    profile.stamp_s = line.msg->header.stamp.toSec();
    profile.points = std::move(decoded->points);
    profiles.push_back(std::move(profile));
  }
  if (malformed > 0) {
    response.warnings.push_back(std::to_string(malformed) + " malformed profile(s) skipped (" + malformed_reason + ")");
  }
  if (other_frame > 0) {
    response.warnings.push_back(std::to_string(other_frame) + " profile(s) in another frame than '" + scanner_frame +
                                "' skipped");
  }
  return profiles;
}

std::vector<StampedPose> SweepAssemblerNode::flangePoses(const std::vector<ScanProfile>& profiles, double time_offset_s,
                                                         leaf_probe::AssembleSweep::Response& response) {
  std::vector<StampedPose> poses;
  size_t missing = 0;
  for (const auto& profile : profiles) {
    try {
      // The flange where the line was taken (its stamp + the calibrated offset).
      const double taken_s = profile.stamp_s + time_offset_s;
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
  return poses;
}

bool SweepAssemblerNode::onAssemble(leaf_probe::AssembleSweep::Request& request,
                                    leaf_probe::AssembleSweep::Response& response) {
  response.success = false;
  const std::vector<BufferedLine> window = takeWindow(request, response);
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
  // The scanner's frame: the parameter's (a driver whose frame_id is its own), else the first line's. Lines in
  // another frame are not placed.
  const std::string scanner_frame = !profile_frame_.empty() ? profile_frame_ : window.front().msg->header.frame_id;
  if (use_tf_scanner_transform_ && !scanner_frame.empty()) {
    if (!lookUpScannerMount(scanner_frame, config, response)) return true;
  }
  size_t empty = 0;
  std::vector<ScanProfile> profiles = decodeWindow(window, scanner_frame, empty, response);
  if (profiles.empty()) {
    response.message = "assemble_sweep: no readable profile in the window";
    if (!response.warnings.empty()) response.message += " (" + response.warnings.front() + ")";
    return true;
  }
  LineRetiming retiming;
  const bool arrival = config.stamps == "arrival";
  if (!timeLines(request, profiles, config, retiming, response)) return true;
  checkDelivery(window, arrival ? &retiming : nullptr);

  const SweepAssembler assembler(config);
  const CropBox crop = requestedCrop(request);
  Result<AssembledSweep> result = Error{"not run"};
  if (assembler.placement() == SweepPlacement::kSpeedProfile) {
    result = assembler.assemble(profiles, requestedMotion(request), crop);
  } else {
    const std::vector<StampedPose> poses = flangePoses(profiles, config.time_offset_s, response);
    result = assembler.assemble(profiles, poses, crop);
  }
  if (!result) {
    response.message = "assemble_sweep: " + result.error();
    ROS_WARN_STREAM(response.message);
    return true;
  }
  fillAssembled(*result, config, retiming, empty, response);
  response.cloud.header.frame_id = base_frame_;
  response.cloud.header.stamp = window.back().msg->header.stamp;
  for (const auto& w : response.warnings) ROS_WARN_STREAM("assemble_sweep: " << w);
  cloud_pub_.publish(response.cloud);
  return true;
}

}  // namespace leaf_probe
