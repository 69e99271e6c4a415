#include "leaf_probe/ros/sim/fake_ur_controller_ros.h"

#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/JointState.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/ros/params.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {

namespace {

/// ~port_base, when set, over the file's ports: 0 = ephemeral ports for all four.
void applyPortBase(ros::NodeHandle& pnh, FakeUrControllerConfig& config) {
  int port_base = -1;
  if (!pnh.getParam("port_base", port_base)) return;
  if (port_base == 0) {
    config.urscript_port = config.realtime_port = config.rtde_port = config.dashboard_port = 0;
  } else if (port_base >= 3 && port_base <= 65532) {
    setPortBase(config, port_base);
  } else {
    throw std::runtime_error("parameter ~port_base = " + std::to_string(port_base) + " is outside {0} u [3, 65532]");
  }
}

/// ~world: a sim.yaml whose `world` section's encoder offsets and noise the controller reports with (the truth stays
/// on ~joint_states for the simulated sensors and the auditor); empty: exact encoders.
void applyWorldEncoders(ros::NodeHandle& pnh, FakeUrControllerConfig& config) {
  const std::string world_file = pnh.param<std::string>("world", "");
  if (world_file.empty()) return;
  auto sim = loadYamlFile(world_file);
  if (!sim) throw std::runtime_error(sim.error());
  auto world = loadWorldConfig((*sim)["world"], world_file);
  if (!world) throw std::runtime_error(world.error());
  config.encoder_offset_rad = world->encoder_offset_rad;
  config.encoder_noise_rad = world->encoder_noise_rad;
  config.encoder_seed = world->seed;
  ROS_INFO_STREAM("fake_ur_controller: encoders of " << world_file << ": offsets up to "
                                                     << world->encoder_offset_rad.cwiseAbs().maxCoeff()
                                                     << " rad, noise " << world->encoder_noise_rad << " rad");
}

/// The controller's configuration: ~config's fake_ur_controller section, then the ports, the UR kinematics, the
/// world's encoders and ~time_scale over it.
FakeUrControllerConfig controllerConfig(ros::NodeHandle& pnh) {
  const std::string file = configFilePath(pnh, "config", "fake_ur_controller.yaml");
  auto root = loadYamlFile(file);
  if (!root) throw std::runtime_error(root.error());
  YamlReader top(*root, file, "");
  const YAML::Node section = top.raw("fake_ur_controller");
  if (auto s = top.finish(); !s) throw std::runtime_error(s.error());
  auto config = loadFakeUrControllerConfig(section, file);
  if (!config) throw std::runtime_error(config.error());
  applyPortBase(pnh, *config);
  useUrKinematics(*config);
  applyWorldEncoders(pnh, *config);
  auto time_scale = doubleParam(pnh, "time_scale", config->time_scale, 0.01, 100.0);
  if (!time_scale) throw std::runtime_error(time_scale.error());
  config->time_scale = *time_scale;
  return std::move(*config);
}

/// The controller's log lines to rosout, errors as errors.
void logToRos(const std::string& line) {
  if (line.rfind("[error]", 0) == 0) {
    ROS_ERROR_STREAM(line);
  } else {
    ROS_INFO_STREAM(line);
  }
}

}  // namespace

FakeUrControllerRos::FakeUrControllerRos(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  FakeUrControllerConfig config = controllerConfig(pnh);
  constexpr double kDefaultJointStatesRateHz = 125.0;
  auto rate_hz = doubleParam(pnh, "joint_states_rate_hz", kDefaultJointStatesRateHz, 0.0, 1000.0);
  if (!rate_hz) throw std::runtime_error(rate_hz.error());
  bool use_sim_time = false;
  ros::param::get("/use_sim_time", use_sim_time);
  if (use_sim_time) clock_pub_ = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
  auto clock_rate_hz = doubleParam(pnh, "clock_rate_hz", 0.0, 0.0, 10000.0);
  if (!clock_rate_hz) throw std::runtime_error(clock_rate_hz.error());
  if (*clock_rate_hz > 0.0) clock_period_s_ = 1.0 / *clock_rate_hz;
  controller_period_s_ = 1.0 / config.control_rate_hz;
  if (*rate_hz > 0.0) {
    joint_states_pub_ = pnh.advertise<sensor_msgs::JointState>("joint_states", 10);
    joint_states_every_ = std::max(1, static_cast<int>(std::lround(config.control_rate_hz / *rate_hz)));
  }
  // Simulated time starts at the wall time of start-up: /clock = start + controller time.
  start_wall_s_ = ros::WallTime::now().toSec();
  use_sim_time_ = use_sim_time;
  // The controller is the clock: a driver told this parameter (ur_driver ~clock_epoch_param) stamps its states exactly.
  if (use_sim_time) pnh.setParam("clock_epoch_s", start_wall_s_);
  config.on_tick = [this](const FakeUrArmState& state) { onTick(state); };
  bool lockstep = use_sim_time;
  pnh.param("lockstep", lockstep, lockstep);
  if (lockstep && use_sim_time) {
    std::vector<std::string> names{"sim_profilometer"};
    pnh.param("lockstep_sources", names, names);
    auto lead = doubleParam(pnh, "lockstep_lead_s", lockstep_lead_s_, 0.01, 10.0);
    if (!lead) throw std::runtime_error(lead.error());
    lockstep_lead_s_ = *lead;
    auto silence = doubleParam(pnh, "lockstep_silence_s", lockstep_silence_s_, 0.1, 600.0);
    if (!silence) throw std::runtime_error(silence.error());
    lockstep_silence_s_ = *silence;
    for (const std::string& name : names) sources_[name] = Source{};
    progress_sub_ =
        nh.subscribe("/sim/progress", 100, &FakeUrControllerRos::onProgress, this, ros::TransportHints().tcpNoDelay());
    config.may_advance = [this](double next_time_s) { return mayAdvance(next_time_s); };
    constexpr double kLockstepReportS = 10.0;
    lockstep_report_timer_ =
        nh.createWallTimer(ros::WallDuration(kLockstepReportS), [this](const ros::WallTimerEvent&) {
          const uint64_t ticks = ticks_.exchange(0), held = held_ticks_.exchange(0);
          if (held == 0 || ticks == 0) return;
          std::lock_guard<std::mutex> lock(sources_mutex_);
          ROS_INFO_STREAM("fake_ur_controller: lockstep held the clock on "
                          << (100 * held / ticks) << " % of ticks, waiting for " << holding_for_
                          << " (simulated time runs slower than time_scale; no data is skipped)");
        });
    ROS_INFO_STREAM("fake_ur_controller: lockstep: the clock waits for " << names.size() << " source(s) on "
                                                                         << nh.resolveName("/sim/progress"));
  }
  config.log = logToRos;
  auto controller = FakeUrController::start(config);
  if (!controller) throw std::runtime_error(controller.error());
  controller_ = std::move(*controller);
  pnh.setParam("urscript_port", controller_->port(FakeUrPort::kUrScript));
  pnh.setParam("realtime_port", controller_->port(FakeUrPort::kRealtime));
  pnh.setParam("rtde_port", controller_->port(FakeUrPort::kRtde));
  pnh.setParam("dashboard_port", controller_->port(FakeUrPort::kDashboard));
  protective_stop_srv_ =
      pnh.advertiseService("inject_protective_stop", &FakeUrControllerRos::injectProtectiveStop, this);
  drop_srv_ = pnh.advertiseService("drop_connections", &FakeUrControllerRos::dropConnections, this);
  pause_srv_ = pnh.advertiseService("pause_state_streams", &FakeUrControllerRos::pauseStateStreams, this);
  ready_ = true;
}

FakeUrControllerRos::~FakeUrControllerRos() {
  ready_ = false;
  if (controller_) controller_->stop();
}

void FakeUrControllerRos::publishClock(double time_s) {
  clock_published_s_ = time_s;
  rosgraph_msgs::Clock clock;
  clock.clock = ros::Time(start_wall_s_ + time_s);
  clock_pub_.publish(clock);
}

void FakeUrControllerRos::onTick(const FakeUrArmState& state) {
  if (!ready_) return;  // the control thread starts before the constructor has finished
  const ros::Time sim_now(start_wall_s_ + state.time_s);
  // 1e-9: the ticks' float sum must not make a 5-tick period 6 ticks long.
  if (use_sim_time_ && state.time_s - clock_published_s_ >= clock_period_s_ - 1e-9) publishClock(state.time_s);
  if (joint_states_every_ <= 0 || ++tick_count_ % joint_states_every_ != 0) return;
  sensor_msgs::JointState msg;
  msg.header.stamp = use_sim_time_ ? sim_now : ros::Time::now();
  msg.name.assign(kJointNames.begin(), kJointNames.end());
  msg.position.assign(state.q_actual.data(), state.q_actual.data() + kNumJoints);
  msg.velocity.assign(state.qd_actual.data(), state.qd_actual.data() + kNumJoints);
  joint_states_pub_.publish(msg);
}

void FakeUrControllerRos::onProgress(const leaf_probe::SimProgress& msg) {
  std::lock_guard<std::mutex> lock(sources_mutex_);
  auto it = sources_.find(msg.source);
  if (it == sources_.end()) return;  // not one we wait for
  if (it->second.dropped) ROS_WARN_STREAM("fake_ur_controller: lockstep: " << msg.source << " reports again");
  it->second.delivered_until_s = msg.delivered_until.toSec();
  it->second.heard_wall_s = ros::WallTime::now().toSec();
  it->second.dropped = false;
}

bool FakeUrControllerRos::mayAdvance(double next_time_s) {
  ++ticks_;
  const double next_s = start_wall_s_ + next_time_s;
  const double wall_s = ros::WallTime::now().toSec();
  std::lock_guard<std::mutex> lock(sources_mutex_);
  for (auto& [name, source] : sources_) {
    // A source that never reported (not started yet) or fell silent is not waited for: a dead sensor must not
    // freeze the whole simulation (its node's death is reported by roslaunch, and its data by the pipeline).
    if (source.heard_wall_s == 0.0 || source.dropped) continue;
    if (wall_s - source.heard_wall_s > lockstep_silence_s_) {
      source.dropped = true;
      ROS_ERROR_STREAM("fake_ur_controller: lockstep: " << name << " silent for " << lockstep_silence_s_
                                                        << " s; the clock no longer waits for it");
      continue;
    }
    if (next_s > source.delivered_until_s + lockstep_lead_s_) {
      holding_for_ = name;
      ++held_ticks_;
      // The clock stands: the sources must see where it stands, or they wait for a /clock that never comes.
      const double now_s = next_time_s - controller_period_s_;
      if (ready_ && now_s > clock_published_s_) publishClock(now_s);
      return false;
    }
  }
  return true;
}

bool FakeUrControllerRos::injectProtectiveStop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  controller_->injectProtectiveStop();
  res.success = true;
  res.message = "protective stop injected";
  return true;
}

bool FakeUrControllerRos::pauseStateStreams(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res) {
  controller_->pauseStateStreams(req.data);
  res.success = true;
  res.message = req.data ? "state streams paused" : "state streams resumed";
  return true;
}

bool FakeUrControllerRos::dropConnections(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  const size_t clients = controller_->clientCount();
  controller_->dropConnections();
  res.success = true;
  res.message = "dropped " + std::to_string(clients) + " connections";
  return true;
}

}  // namespace leaf_probe
