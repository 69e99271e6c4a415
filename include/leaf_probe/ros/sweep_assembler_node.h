// sweep_assembler node: buffers profilometer lines from `profiles` (sensor_msgs/PointCloud2, one line each, any field
// layout: ros/profile_messages.h; stamped when taken, or on arrival with `stamps: arrival`) and, on the
// `assemble_sweep` service (leaf_probe/AssembleSweep), places the lines of a time window in base_link with the core
// SweepAssembler (paper Eq. 1 + 2, or flange poses from tf at each stamp), publishes the result on `plant_cloud`
// (latched) and returns it.
#pragma once

#include <leaf_probe/AssembleSweep.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "leaf_probe/perception/profile_input.h"
#include "leaf_probe/perception/sweep_assembler.h"

namespace leaf_probe {

class SweepAssemblerNode {
 public:
  /// Parameters: ~config_file (default <package>/config/perception.yaml, section sweep_assembly), ~base_frame
  /// (base_link), ~flange_frame (flange), ~buffer_lines (40000 = 20 s at 2 kHz), ~use_tf_scanner_transform (true:
  /// T_flange_scanner from tf when available, else the config's), ~calibration_dir (the profilometer's time offset
  /// from its profilometer.yaml; empty: none), ~window_wait_s (2.0, wall: how long a request waits for the lines up
  /// to the end of its window, which are still on their way from a sensor that lags; then it assembles what came,
  /// with a warning), ~profile_frame (empty: each line's frame_id; set it for a driver that names its frame itself,
  /// e.g. keyence_experimental's sensor_optical_frame), ~profile_stamps (empty: perception.yaml's
  /// sweep_assembly.stamps; acquisition | arrival). Lines are received on their own thread, so they keep arriving
  /// while a request waits. The node warns (every 60 s at most) when lines arrive late, or when their stamps scatter
  /// like arrival stamps while `acquisition` is set.
  SweepAssemblerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh);
  ~SweepAssemblerNode();

 private:
  struct BufferedLine {
    sensor_msgs::PointCloud2::ConstPtr msg;
    double received_s = 0.0;  ///< ROS time when it arrived here
  };
  void onProfile(const sensor_msgs::PointCloud2::ConstPtr& msg);
  /// Warns when the window's lines arrived late, or unevenly for their stamping.
  void checkDelivery(const std::vector<BufferedLine>& window, const LineRetiming* retiming);
  bool onAssemble(leaf_probe::AssembleSweep::Request& request, leaf_probe::AssembleSweep::Response& response);
  /// The buffered lines taken in the request's window, once the last of them has arrived (at most ~window_wait_s);
  /// warns of lines dropped for going back in time.
  std::vector<BufferedLine> takeWindow(const leaf_probe::AssembleSweep::Request& request,
                                       leaf_probe::AssembleSweep::Response& response);
  /// T_flange_scanner from tf (else the config's, with a warning); false (message set) when tf does not know the
  /// profiles' frame and it is not the one the config describes.
  bool lookUpScannerMount(const std::string& scanner_frame, SweepAssemblerConfig& config,
                          leaf_probe::AssembleSweep::Response& response);
  /// The window's lines in the scanner's frame, decoded; `empty` counts those with no valid point.
  std::vector<ScanProfile> decodeWindow(const std::vector<BufferedLine>& window, const std::string& scanner_frame,
                                        size_t& empty, leaf_probe::AssembleSweep::Response& response) const;
  /// The flange's pose from tf where each line was taken (measured-poses placement).
  std::vector<StampedPose> flangePoses(const std::vector<ScanProfile>& profiles, double time_offset_s,
                                       leaf_probe::AssembleSweep::Response& response);

  SweepAssemblerConfig config_;
  std::string base_frame_ = "base_link";
  std::string flange_frame_ = "flange";
  size_t buffer_lines_ = 40000;
  bool use_tf_scanner_transform_ = true;
  std::string profile_frame_;
  double next_driver_warning_s_ = 0.0;

  double window_wait_s_ = 2.0;

  std::mutex mutex_;
  std::condition_variable arrived_;
  std::deque<BufferedLine> buffer_;
  double latest_stamp_s_ = -1.0;  ///< the latest line stamp received
  size_t backwards_ = 0;          ///< lines dropped since the last sweep: stamped before the line ahead of them
  ros::CallbackQueue profile_queue_;
  std::unique_ptr<ros::AsyncSpinner> profile_spinner_;

  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  ros::Subscriber profiles_sub_;
  ros::ServiceServer service_;
  ros::Publisher cloud_pub_;
};

}  // namespace leaf_probe
