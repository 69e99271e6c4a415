// ROS shell of the fake UR controller: loads config/fake_ur_controller.yaml, serves the UR TCP ports, writes the
// bound ports to private parameters (~urscript_port, ~realtime_port, ~rtde_port, ~dashboard_port) and offers the
// test hooks as services (~inject_protective_stop, ~drop_connections: std_srvs/Trigger; ~pause_state_streams:
// std_srvs/SetBool). It also publishes the
// simulated arm's true joint state on ~joint_states (not /joint_states, which is the driver's), e.g. to check the
// driver against it or to drive robot_state_publisher without a driver.
#pragma once

#include <leaf_probe/SimProgress.h>
#include <ros/ros.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "leaf_probe/fake_ur/fake_ur_controller.h"

namespace leaf_probe {

class FakeUrControllerRos {
 public:
  /// Parameters: ~config (config/fake_ur_controller.yaml); ~port_base (int, overrides the file; 0 = ephemeral ports
  /// for all four); ~joint_states_rate_hz (125; 0 = off); ~time_scale (1.0: simulated time advances time_scale x
  /// wall time). With /use_sim_time true it publishes /clock from the simulated time (starting at the wall time of
  /// start-up), at ~clock_rate_hz of simulated time (0 = every control tick; like Gazebo's pub_clock_frequency: every
  /// node of a simulation receives each /clock message, which at a high time_scale costs more CPU than the nodes'
  /// work). The clock is also published whenever it holds, so a source that lockstep waits for sees the last time.
  /// ~world (a sim.yaml; empty = exact encoders): the controller reports the joints with that world's encoder offsets
  /// and noise; ~joint_states stays the truth. Lockstep (with /use_sim_time): time_scale is the fastest simulated time
  /// may run. Every source named in ~lockstep_sources (default [sim_profilometer]) reports on /sim/progress how far it
  /// has delivered; the clock holds while it would get more than ~lockstep_lead_s (0.25 s) ahead of the slowest, so no
  /// line is ever skipped for lack of CPU. A source silent for ~lockstep_silence_s (5 s wall) is no longer waited for
  /// (logged as an error).
  FakeUrControllerRos(ros::NodeHandle& nh, ros::NodeHandle& pnh);
  ~FakeUrControllerRos();

 private:
  bool injectProtectiveStop(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool dropConnections(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool pauseStateStreams(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res);

  void onTick(const FakeUrArmState& state);
  void publishClock(double time_s);
  void onProgress(const leaf_probe::SimProgress& msg);
  /// The lockstep gate (FakeUrControllerConfig::may_advance).
  bool mayAdvance(double next_time_s);

  struct Source {
    double delivered_until_s = 0.0;  ///< simulated (epoch) seconds
    double heard_wall_s = 0.0;       ///< wall time of its last report
    bool dropped = false;            ///< silent too long: not waited for any more
  };

  std::unique_ptr<FakeUrController> controller_;
  ros::ServiceServer protective_stop_srv_, drop_srv_, pause_srv_;
  ros::Publisher joint_states_pub_, clock_pub_;
  std::atomic<bool> ready_{false};
  bool use_sim_time_ = false;
  double start_wall_s_ = 0.0;
  double controller_period_s_ = 0.0;  ///< simulated seconds of one control tick
  double clock_period_s_ = 0.0;       ///< simulated seconds between /clock messages (0 = every tick)
  double clock_published_s_ = -1.0;   ///< controller time of the last /clock (control thread only)
  int joint_states_every_ = 0;        // publish ~joint_states every n-th control tick
  uint64_t tick_count_ = 0;
  ros::Subscriber progress_sub_;
  std::mutex sources_mutex_;  ///< never held while taking the controller's lock
  std::map<std::string, Source> sources_;
  double lockstep_lead_s_ = 0.25;
  double lockstep_silence_s_ = 5.0;
  std::atomic<uint64_t> held_ticks_{0}, ticks_{0};
  std::string holding_for_;  ///< the source the last held tick waited for (under sources_mutex_)
  ros::WallTimer lockstep_report_timer_;
};

}  // namespace leaf_probe
