#include "leaf_probe/ros/ur_driver_node.h"

#include <sensor_msgs/JointState.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>

#include <leaf_probe/RobotStatus.h>

#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/ros/params.h"

namespace leaf_probe {
namespace {

using Clock = std::chrono::steady_clock;
using Result_ = leaf_probe::ExecutePathResult;

constexpr double kFeedbackPeriodS = 0.04;      // 25 Hz feedback
constexpr double kStateWaitS = 0.01;           // monitor loop: wait for a new state at most this long
constexpr double kOffsetDriftPerS = 1e-4;      // controller / PC clock drift the time mapping follows upward
constexpr double kCancelSettleTimeoutS = 2.0;  // after stopj: wait this long for the arm to be still

double ageOf(const UrClientStatus& s) {
  if (!s.state) return -1.0;
  return std::chrono::duration<double>(Clock::now() - s.received).count();
}

void collectMovable(const urdf::ModelInterface& model, const urdf::LinkConstSharedPtr& link,
                    std::vector<std::string>& names) {
  for (const auto& joint : link->child_joints) {
    if (joint->type != urdf::Joint::FIXED && joint->type != urdf::Joint::FLOATING &&
        joint->type != urdf::Joint::PLANAR) {
      names.push_back(joint->name);
    }
    collectMovable(model, model.getLink(joint->child_link_name), names);
  }
}

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// A goal's waypoints in the UR's joint order, and each one's time after the one before (the first: 0).
struct GoalPath {
  std::vector<JointVector> path;
  std::vector<double> times;
};

/// The goal's trajectory as a path; the error is the rejection's message.
Result<GoalPath> goalPath(const trajectory_msgs::JointTrajectory& traj, const std::vector<std::string>& joint_names) {
  // Joint order: the goal's names (any order, the URDF names) or empty = the URDF / UR order.
  std::vector<int> index(kNumJoints);
  if (traj.joint_names.empty()) {
    for (int j = 0; j < kNumJoints; ++j) index[j] = j;
  } else {
    if (traj.joint_names.size() != static_cast<size_t>(kNumJoints)) {
      return Error{"rejected: " + std::to_string(traj.joint_names.size()) + " joint names, the UR10 has 6"};
    }
    for (int j = 0; j < kNumJoints; ++j) {
      auto it = std::find(traj.joint_names.begin(), traj.joint_names.end(), joint_names[j]);
      if (it == traj.joint_names.end())
        return Error{"rejected: joint '" + joint_names[j] + "' missing from joint_names"};
      index[j] = static_cast<int>(it - traj.joint_names.begin());
    }
  }
  GoalPath out;
  for (size_t i = 0; i < traj.points.size(); ++i) {
    const auto& p = traj.points[i];
    if (p.positions.size() != static_cast<size_t>(kNumJoints)) {
      return Error{"rejected: waypoint " + std::to_string(i) + " has " + std::to_string(p.positions.size()) +
                   " joint positions, the UR10 has 6"};
    }
    JointVector q;
    for (int j = 0; j < kNumJoints; ++j) q[j] = p.positions[index[j]];
    out.path.push_back(q);
    const double t = p.time_from_start.toSec();
    out.times.push_back(i == 0 ? 0.0 : t - traj.points[i - 1].time_from_start.toSec());
  }
  return out;
}

/// The URScript program for a path, what kind it is, and a generous bound of how long it runs.
struct UrProgram {
  std::string script;
  const char* kind = "";
  double expected_s = 0.0;
};

UrProgram urProgram(const GoalPath& goal_path, const ur::MotionParameters& motion, double scale, bool linear,
                    bool servo) {
  const std::vector<JointVector>& path = goal_path.path;
  UrProgram program;
  if (linear) {
    program.kind = "movel";
    program.script = ur::movelProgram(path, motion, scale);
    // Tool travel per joint radian is below ~1.3 m on a UR10: a generous bound of the straight-line time.
    for (size_t i = 1; i < path.size(); ++i) {
      program.expected_s += 1.3 * (path[i] - path[i - 1]).cwiseAbs().maxCoeff() / (motion.tool_speed_m_s * scale) +
                            motion.tool_speed_m_s / motion.tool_acceleration_m_s2;
    }
  } else if (servo) {
    program.kind = "servoj";
    program.script = ur::servojProgram(path, goal_path.times, motion, scale);
    for (double t : ur::servoStepTimes(path, goal_path.times, motion, scale)) program.expected_s += t;
  } else {
    program.kind = "movej";
    program.script = ur::movejProgram(path, motion, scale);
    program.expected_s = ur::estimateMovejDuration(path, motion, scale);
  }
  return program;
}

/// A safety or robot mode that ends the path: the result's code and message.
struct PathFailure {
  uint8_t code;
  std::string message;
};

std::optional<PathFailure> modeFailure(const ur::RobotState& st, size_t nearest) {
  if (st.safety_mode == ur::SafetyMode::kProtectiveStop) {
    return PathFailure{Result_::PROTECTIVE_STOP, "protective stop at waypoint " + std::to_string(nearest)};
  }
  if (ur::isEmergencyStop(st.safety_mode))
    return PathFailure{Result_::EMERGENCY_STOP, ur::safetyModeName(st.safety_mode)};
  if (st.safety_mode != ur::SafetyMode::kNormal && st.safety_mode != ur::SafetyMode::kReduced &&
      st.safety_mode != ur::SafetyMode::kUnknown) {
    return PathFailure{Result_::PROTECTIVE_STOP, "safety mode " + ur::safetyModeName(st.safety_mode)};
  }
  if (st.robot_mode != ur::RobotMode::kRunning && st.robot_mode != ur::RobotMode::kUnknown) {
    return PathFailure{Result_::PROGRAM_FAILED, "robot mode became " + ur::robotModeName(st.robot_mode)};
  }
  return std::nullopt;
}

/// Nearest waypoint, searched forward from the last one so the index never runs back along a looping path.
size_t nearestWaypoint(const std::vector<JointVector>& path, const JointVector& q, size_t from) {
  size_t nearest = from;
  double best = (q - path[nearest]).cwiseAbs().maxCoeff();
  for (size_t i = nearest + 1; i < path.size(); ++i) {
    const double d = (q - path[i]).cwiseAbs().maxCoeff();
    if (d <= best) {
      best = d;
      nearest = i;
    }
  }
  return nearest;
}

template <typename T>
void overrideParam(const ros::NodeHandle& pnh, const std::string& key, T& value) {
  T v;
  if (pnh.getParam(key, v)) value = v;
}

/// ur_driver.yaml (~config) with the node's parameter overrides, checked; throws on a bad value.
UrDriverConfig loadDriverConfig(const ros::NodeHandle& pnh) {
  const std::string file = configFilePath(pnh, "config", "ur_driver.yaml");
  auto root = loadYamlFile(file);
  if (!root) throw std::runtime_error(root.error());
  YamlReader top(*root, file, "");
  const YAML::Node section = top.raw("ur_driver");
  if (auto s = top.finish(); !s) throw std::runtime_error(s.error());
  auto config = loadUrDriverConfig(section, file);
  if (!config) throw std::runtime_error(config.error());
  UrDriverConfig driver = *config;
  UrClientConfig& c = driver.client;
  overrideParam(pnh, "robot_ip", c.robot_ip);
  overrideParam(pnh, "urscript_port", c.urscript_port);
  overrideParam(pnh, "realtime_port", c.realtime_port);
  overrideParam(pnh, "rtde_port", c.rtde_port);
  overrideParam(pnh, "dashboard_port", c.dashboard_port);
  std::string interface;
  if (pnh.getParam("state_interface", interface)) {
    auto parsed = parseStateInterface(interface);
    if (!parsed) throw std::runtime_error("~state_interface: " + parsed.error());
    c.state_interface = *parsed;
  }
  for (int port : {c.urscript_port, c.realtime_port, c.rtde_port, c.dashboard_port}) {
    if (port < 1 || port > 65535) throw std::runtime_error("port " + std::to_string(port) + " is not a TCP port");
  }
  overrideParam(pnh, "stale_after_s", driver.stale_after_s);
  overrideParam(pnh, "receive_timeout_s", c.receive_timeout_s);
  if (!(c.receive_timeout_s > 0.0)) throw std::runtime_error("~receive_timeout_s must be positive");
  overrideParam(pnh, "joint_speed_rad_s", driver.motion.joint_speed_rad_s);
  overrideParam(pnh, "joint_acceleration_rad_s2", driver.motion.joint_acceleration_rad_s2);
  overrideParam(pnh, "blend_radius_m", driver.motion.blend_radius_m);
  if (!(driver.stale_after_s > 0.0) || !(driver.motion.joint_speed_rad_s > 0.0) ||
      !(driver.motion.joint_acceleration_rad_s2 > 0.0) || !(driver.motion.blend_radius_m >= 0.0)) {
    throw std::runtime_error(
        "~stale_after_s, ~joint_speed_rad_s and ~joint_acceleration_rad_s2 must be positive, "
        "~blend_radius_m non-negative");
  }
  return driver;
}

/// The URDF: /robot_description, else the file ~urdf (default config/urdf/ur10_leaf_probe.urdf).
std::string robotDescription(const ros::NodeHandle& nh, const ros::NodeHandle& pnh) {
  std::string urdf_xml;
  if (!nh.getParam("robot_description", urdf_xml)) {
    std::string urdf_path = packageDir() + "/config/urdf/ur10_leaf_probe.urdf";
    pnh.getParam("urdf", urdf_path);
    urdf_xml = readFile(urdf_path);
    if (urdf_xml.empty()) throw std::runtime_error("cannot read the URDF " + urdf_path);
  }
  return urdf_xml;
}

/// The client's log lines, at their level, on rosout.
void logToRos(const std::string& level, const std::string& message) {
  if (level == "error") {
    ROS_ERROR_STREAM("ur_driver: " << message);
  } else if (level == "warn") {
    ROS_WARN_STREAM("ur_driver: " << message);
  } else {
    ROS_INFO_STREAM("ur_driver: " << message);
  }
}

}  // namespace

Result<std::vector<std::string>> armJointNamesFromUrdf(const std::string& urdf_xml) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(urdf_xml);
  if (!model) return Error{"the URDF does not parse"};
  std::vector<std::string> names;
  collectMovable(*model, model->getRoot(), names);
  if (names.size() != static_cast<size_t>(kNumJoints)) {
    return Error{"the URDF has " + std::to_string(names.size()) + " movable joints, the UR10 six"};
  }
  return names;
}

UrDriverNode::UrDriverNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) : updater_(nh, pnh) {
  config_ = loadDriverConfig(pnh);
  UrClientConfig& c = config_.client;
  pnh.param<std::string>("clock_epoch_param", clock_epoch_param_, "");
  const std::string urdf_xml = robotDescription(nh, pnh);
  auto names = armJointNamesFromUrdf(urdf_xml);
  if (!names) throw std::runtime_error("joint names: " + names.error());
  joint_names_ = *names;

  c.log = &logToRos;
  joint_states_pub_ = nh.advertise<sensor_msgs::JointState>("joint_states", 50);
  status_pub_ = nh.advertise<leaf_probe::RobotStatus>("robot_status", 10, true);
  updater_.setHardwareID("ur10@" + c.robot_ip);
  updater_.add("ur_driver", this, &UrDriverNode::diagnose);

  client_ = std::make_unique<UrClient>(c);
  client_->setStateCallback([this](const ur::RobotState& s, Clock::time_point t) { onState(s, t); });
  client_->start();

  ros::NodeHandle motion_nh;
  motion_nh.setCallbackQueue(&motion_queue_);
  server_ =
      std::make_unique<Server>(motion_nh, "execute_path", std::bind(&UrDriverNode::onGoal, this, std::placeholders::_1),
                               std::bind(&UrDriverNode::onCancel, this, std::placeholders::_1), false);
  services_.push_back(motion_nh.advertiseService("stop", &UrDriverNode::stop, this));
  server_->start();
  motion_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &motion_queue_);
  motion_spinner_->start();

  auto trigger = [this, &nh](const std::string& name, const std::string& command, const std::string& expected) {
    services_.push_back(nh.advertiseService<std_srvs::Trigger::Request, std_srvs::Trigger::Response>(
        name, [this, command, expected](std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
          return dashboardTrigger(command, expected, res);
        }));
  };
  trigger("power_on", "power on", "Powering on");
  trigger("power_off", "power off", "Powering off");
  trigger("brake_release", "brake release", "Brake releasing");
  trigger("unlock_protective_stop", "unlock protective stop", "Protective stop releasing");
  trigger("close_popup", "close popup", "closing popup");
  trigger("play", "play", "Starting program");
  trigger("pause", "pause", "Pausing program");
  trigger("stop_program", "stop", "Stopped");
  services_.push_back(nh.advertiseService("dashboard_command", &UrDriverNode::dashboardCommand, this));
  services_.push_back(nh.advertiseService("load_program", &UrDriverNode::loadProgram, this));

  status_timer_ =
      nh.createWallTimer(ros::WallDuration(1.0 / config_.status_rate_hz), &UrDriverNode::publishStatus, this);
  ROS_INFO_STREAM("ur_driver: controller "
                  << c.robot_ip << " (URScript " << c.urscript_port << ", state "
                  << (c.state_interface == UrStateInterface::kRtde ? "RTDE " : "real-time ")
                  << (c.state_interface == UrStateInterface::kRtde ? c.rtde_port : c.realtime_port) << ", dashboard "
                  << c.dashboard_port << ")");
}

UrDriverNode::~UrDriverNode() {
  cancel_requested_ = true;
  if (worker_.joinable()) worker_.join();
  if (motion_spinner_) motion_spinner_->stop();
  client_->stop();
}

void UrDriverNode::onState(const ur::RobotState& state, Clock::time_point /*received*/) {
  const ros::Time now = ros::Time::now();
  if (now.isZero()) return;  // sim time before the first /clock
  // A state at the same controller time as the last (a simulator holding its clock repeats it) says nothing new:
  // joint_states and tf get each instant once. (An earlier time is a restarted controller: taken.)
  if (last_controller_time_s_ && state.controller_time_s == *last_controller_time_s_) return;
  last_controller_time_s_ = state.controller_time_s;
  clock_.setLocalClockFromController(ros::Time::isSimTime());
  if (ros::Time::isSimTime() && !clock_epoch_param_.empty() && !clock_.epochDeclared() &&
      ros::WallTime::now().toSec() >= clock_epoch_next_try_s_) {
    double epoch = 0.0;
    if (ros::param::get(clock_epoch_param_, epoch)) {
      clock_.setDeclaredEpoch(epoch);
      ROS_INFO_STREAM("ur_driver: simulated clock = controller time + " << std::fixed << epoch << " s (from "
                                                                        << clock_epoch_param_ << ")");
    } else {
      clock_epoch_next_try_s_ = ros::WallTime::now().toSec() + 1.0;
      ROS_WARN_STREAM_THROTTLE(5.0, "ur_driver: no " << clock_epoch_param_ << " yet; estimating the clock offset");
    }
  }
  const double stamp = clock_.map(state.controller_time_s, now.toSec());
  if (clock_.offsetJumps() != clock_jumps_seen_) {
    clock_jumps_seen_ = clock_.offsetJumps();
    ROS_WARN_STREAM(
        "ur_driver: controller clock offset re-learnt (controller restarted or its clock moved); "
        "joint_states stamps now controller time + "
        << clock_.offset_s() << " s");
  } else if (std::abs(clock_.disagreement_s()) > 0.02) {
    ROS_WARN_STREAM_THROTTLE(5.0, "ur_driver: recent state packets disagree with the stamp offset by "
                                      << 1e3 * clock_.disagreement_s()
                                      << " ms (a backlog of state packets or of /clock); stamps keep the offset");
  }
  sensor_msgs::JointState msg;
  msg.header.stamp = ros::Time(std::max(0.0, stamp));
  msg.name = joint_names_;
  msg.position.assign(state.q_actual.data(), state.q_actual.data() + kNumJoints);
  msg.velocity.assign(state.qd_actual.data(), state.qd_actual.data() + kNumJoints);
  joint_states_pub_.publish(msg);
}

std::string UrDriverNode::notReadyReason(const UrClientStatus& s) const {
  if (!s.connected) return "robot connection lost: not connected to " + config_.client.robot_ip + ": " + s.reason;
  if (!s.state) return "connected, no state received yet";
  const double age = ageOf(s);
  if (age > config_.stale_after_s) {
    return "robot connection lost: state stale: last state " + std::to_string(age) + " s old (limit " +
           std::to_string(config_.stale_after_s) + " s)";
  }
  if (s.state->robot_mode != ur::RobotMode::kRunning && s.state->robot_mode != ur::RobotMode::kUnknown) {
    return "robot mode is " + ur::robotModeName(s.state->robot_mode) +
           " (power on and release the brakes: services power_on, brake_release)";
  }
  if (s.state->safety_mode == ur::SafetyMode::kProtectiveStop) {
    return "protective stop (service unlock_protective_stop once the cause is cleared)";
  }
  if (ur::isEmergencyStop(s.state->safety_mode)) return "emergency stop pressed";
  if (s.state->safety_mode != ur::SafetyMode::kNormal && s.state->safety_mode != ur::SafetyMode::kReduced &&
      s.state->safety_mode != ur::SafetyMode::kUnknown) {
    return "safety mode is " + ur::safetyModeName(s.state->safety_mode);
  }
  return "";
}

void UrDriverNode::publishStatus(const ros::WallTimerEvent&) {
  const UrClientStatus s = client_->status();
  leaf_probe::RobotStatus msg;
  msg.header.stamp = ros::Time::now();
  msg.connected = s.connected;
  msg.state_stale = s.connected && s.state && ageOf(s) > config_.stale_after_s;
  msg.not_ready_reason = notReadyReason(s);
  msg.ready = msg.not_ready_reason.empty();
  msg.robot_mode = s.state ? ur::robotModeName(s.state->robot_mode) : "UNKNOWN";
  msg.safety_mode = s.state ? ur::safetyModeName(s.state->safety_mode) : "UNKNOWN";
  msg.program_state_known = s.state && s.state->program_running.has_value();
  msg.program_running = msg.program_state_known && *s.state->program_running;
  msg.state_age_s = ageOf(s);
  msg.state_interface = config_.client.state_interface == UrStateInterface::kRtde ? "rtde" : "realtime";
  msg.packet_layout = s.state ? s.state->layout : "";
  msg.rejected_packets = s.rejected_packets;
  msg.connections = s.connections;
  msg.goal_active = goal_active_;
  status_pub_.publish(msg);
  updater_.update();
}

void UrDriverNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
  const UrClientStatus s = client_->status();
  const std::string reason = notReadyReason(s);
  if (!s.connected) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::ERROR, reason);
  } else if (!reason.empty()) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, reason);
  } else {
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "ready");
  }
  stat.add("robot_ip", config_.client.robot_ip);
  stat.add("state age s", ageOf(s));
  stat.add("robot mode", s.state ? ur::robotModeName(s.state->robot_mode) : "UNKNOWN");
  stat.add("safety mode", s.state ? ur::safetyModeName(s.state->safety_mode) : "UNKNOWN");
  stat.add("packet layout", s.state ? s.state->layout : "");
  stat.add("rejected packets", s.rejected_packets);
  stat.add("connections", s.connections);
}

// ---------------------------------------------------------------------------------------------------------------
void UrDriverNode::onGoal(GoalHandle goal) {
  std::lock_guard<std::mutex> lock(goal_mutex_);
  if (goal_active_) {
    Result_ result;
    result.code = Result_::REJECTED;
    result.success = false;
    result.message = "another execute_path goal is running; cancel it first (a second goal is rejected)";
    ROS_ERROR_STREAM("ur_driver: " << result.message);
    goal.setRejected(result, result.message);
    return;
  }
  if (worker_.joinable()) worker_.join();
  goal_active_ = true;
  cancel_requested_ = false;
  stop_requested_ = false;
  goal.setAccepted();
  worker_ = std::thread(&UrDriverNode::execute, this, goal);
}

void UrDriverNode::onCancel(GoalHandle goal) {
  cancel_requested_ = true;
  if (auto s = sendStop(); !s) ROS_ERROR_STREAM("ur_driver: cancel: stopj not sent: " << s.error());
}

Status UrDriverNode::sendStop() {
  return client_->sendScript(ur::stopjProgram(config_.motion.stop_acceleration_rad_s2));
}

void UrDriverNode::finish(GoalHandle& goal, uint8_t code, const std::string& message, double error_rad,
                          double duration_s) {
  Result_ result;
  result.code = code;
  result.success = code == Result_::SUCCESS;
  result.message = message;
  result.final_joint_error_rad = error_rad;
  result.duration_s = duration_s;
  // Free the slot before the result goes out: a client may send its next goal the moment it sees the result.
  goal_active_ = false;
  if (result.success) {
    ROS_INFO_STREAM("ur_driver: path done: " << message);
    goal.setSucceeded(result, message);
  } else if (code == Result_::CANCELLED) {
    ROS_WARN_STREAM("ur_driver: path cancelled: " << message);
    goal.setCanceled(result, message);
  } else {
    ROS_ERROR_STREAM("ur_driver: path failed (code " << int(code) << "): " << message);
    goal.setAborted(result, message);
  }
}

void UrDriverNode::execute(GoalHandle goal) {
  const auto g = goal.getGoal();
  const ros::Time start = ros::Time::now();
  const auto elapsed = [&] { return (ros::Time::now() - start).toSec(); };
  auto goal_path = goalPath(g->trajectory, joint_names_);
  if (!goal_path) return finish(goal, Result_::REJECTED, goal_path.error(), -1, 0);
  const std::vector<JointVector>& path = goal_path->path;
  UrClientStatus status = client_->status();
  if (const std::string why = notReadyReason(status); !why.empty()) {
    return finish(goal, Result_::NOT_READY, "not ready, nothing sent: " + why, -1, 0);
  }
  if (auto s = ur::checkPath(path, status.state->q_actual, config_.limits); !s) {
    return finish(goal, Result_::REJECTED, "rejected, nothing sent: " + s.error(), -1, 0);
  }
  const double scale = (g->speed_scale > 0.0 && g->speed_scale <= 1.0) ? g->speed_scale : 1.0;
  bool servo = g->mode == leaf_probe::ExecutePathGoal::MODE_SERVOJ;
  if (g->mode == leaf_probe::ExecutePathGoal::MODE_AUTO) {
    servo = path.size() >= static_cast<size_t>(config_.dense_min_waypoints) &&
            ur::largestStep(path) <= config_.dense_step_rad;
  } else if (g->mode > leaf_probe::ExecutePathGoal::MODE_MOVEL) {
    return finish(goal, Result_::REJECTED, "rejected: unknown mode " + std::to_string(g->mode), -1, 0);
  }
  const bool linear = g->mode == leaf_probe::ExecutePathGoal::MODE_MOVEL;
  const UrProgram program = urProgram(*goal_path, config_.motion, scale, linear, servo);
  const double timeout_s = config_.timeout_factor * program.expected_s + config_.timeout_margin_s;
  if (cancel_requested_) return finish(goal, Result_::CANCELLED, "cancelled before sending", -1, 0);
  if (auto s = client_->sendScript(program.script); !s) {
    return finish(goal, Result_::CONNECTION_LOST, "robot connection lost: program not sent: " + s.error(), -1,
                  elapsed());
  }
  ROS_INFO_STREAM("ur_driver: sent " << program.kind << " program, " << path.size() << " waypoints, expected "
                                     << program.expected_s << " s, timeout " << timeout_s << " s");
  monitorPath(goal, path, status, timeout_s, start);
}

void UrDriverNode::monitorPath(GoalHandle& goal, const std::vector<JointVector>& path, UrClientStatus status,
                               double timeout_s, const ros::Time& start) {
  const auto elapsed = [&] { return (ros::Time::now() - start).toSec(); };
  const JointVector& last = path.back();
  leaf_probe::ExecutePathFeedback feedback;
  feedback.waypoints = static_cast<uint32_t>(path.size());
  size_t nearest = 0;
  int settled = 0;
  bool seen_running = false;
  uint64_t sequence = status.sequence;
  const uint64_t connections = status.connections;
  double error = (status.state->q_actual - last).cwiseAbs().maxCoeff();
  ros::WallTime last_feedback;
  const ros::WallTime sent_wall = ros::WallTime::now();
  while (ros::ok()) {
    client_->waitForState(sequence, kStateWaitS);
    status = client_->status();
    sequence = status.sequence;
    if (cancel_requested_ || stop_requested_) {
      // stopj went out from the cancel callback / stop service; report once the arm is still.
      const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(kCancelSettleTimeoutS);
      while (ros::WallTime::now() < until) {
        client_->waitForState(sequence, kStateWaitS);
        status = client_->status();
        sequence = status.sequence;
        if (!status.state || status.state->qd_actual.cwiseAbs().maxCoeff() < config_.still_speed_rad_s) break;
      }
      if (status.state) error = (status.state->q_actual - last).cwiseAbs().maxCoeff();
      return finish(goal, Result_::CANCELLED,
                    stop_requested_ ? "stopped by the stop service" : "cancelled; the arm was stopped (stopj)", error,
                    elapsed());
    }
    const double age = ageOf(status);
    if (!status.connected || status.connections != connections || age > config_.stale_after_s) {
      const std::string why = !status.connected                   ? status.reason
                              : status.connections != connections ? "the state stream reconnected mid-path"
                                                                  : "state stale (" + std::to_string(age) + " s old)";
      const Status stopped = sendStop();  // best effort: the URScript port may still be reachable
      return finish(goal, Result_::CONNECTION_LOST,
                    "robot connection lost mid-path: " + why + (stopped.ok() ? "; stopj sent" : "; stopj not sent"),
                    error, elapsed());
    }
    const ur::RobotState& st = *status.state;
    error = (st.q_actual - last).cwiseAbs().maxCoeff();
    if (auto failure = modeFailure(st, nearest)) return finish(goal, failure->code, failure->message, error, elapsed());
    nearest = nearestWaypoint(path, st.q_actual, nearest);
    const bool still = st.qd_actual.cwiseAbs().maxCoeff() < config_.still_speed_rad_s;
    settled = (error <= config_.goal_tolerance_rad && still) ? settled + 1 : 0;
    if (settled >= config_.settle_samples) {
      return finish(goal, Result_::SUCCESS, "reached the last of " + std::to_string(path.size()) + " waypoints", error,
                    elapsed());
    }
    if (st.program_running) {
      if (*st.program_running) seen_running = true;
      const double since_sent = (ros::WallTime::now() - sent_wall).toSec();
      if (!seen_running && since_sent > config_.program_start_timeout_s && !still) seen_running = true;
      if (!seen_running && since_sent > config_.program_start_timeout_s) {
        return finish(goal, Result_::PROGRAM_FAILED,
                      "the controller did not run the program within " +
                          std::to_string(config_.program_start_timeout_s) + " s (script rejected?)",
                      error, elapsed());
      }
      if (seen_running && !*st.program_running && still && error > config_.goal_tolerance_rad) {
        return finish(goal, Result_::PROGRAM_FAILED,
                      "the program stopped " + std::to_string(error) + " rad short of the last waypoint", error,
                      elapsed());
      }
    }
    if (elapsed() > timeout_s) {
      sendStop();
      return finish(goal, Result_::TIMEOUT,
                    "not converged within " + std::to_string(timeout_s) + " s (error " + std::to_string(error) +
                        " rad); stopj sent",
                    error, elapsed());
    }
    if ((ros::WallTime::now() - last_feedback).toSec() >= kFeedbackPeriodS) {
      feedback.waypoint_index = static_cast<uint32_t>(nearest);
      feedback.joint_error_rad = error;
      goal.publishFeedback(feedback);
      last_feedback = ros::WallTime::now();
    }
  }
  finish(goal, Result_::CANCELLED, "node shutting down", error, elapsed());
}

// ---------------------------------------------------------------------------------------------------------------
bool UrDriverNode::stop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  const Status s = sendStop();
  if (goal_active_) stop_requested_ = true;
  res.success = s.ok();
  res.message = s.ok() ? "stopj sent" : s.error();
  if (!s.ok()) ROS_ERROR_STREAM("ur_driver: stop: " << s.error());
  return true;
}

bool UrDriverNode::dashboardTrigger(const std::string& command, const std::string& expected,
                                    std_srvs::Trigger::Response& res) {
  auto reply = client_->dashboard(command);
  if (!reply) {
    res.success = false;
    res.message = reply.error();
  } else {
    res.success = reply->rfind(expected, 0) == 0;
    res.message = *reply;
  }
  if (!res.success) ROS_ERROR_STREAM("ur_driver: dashboard '" << command << "': " << res.message);
  return true;
}

bool UrDriverNode::dashboardCommand(leaf_probe::DashboardCommand::Request& req,
                                    leaf_probe::DashboardCommand::Response& res) {
  if (req.command.empty() || req.command.find('\n') != std::string::npos) {
    res.success = false;
    res.reply = "the command must be one non-empty line";
    return true;
  }
  auto reply = client_->dashboard(req.command);
  res.success = reply.ok();
  res.reply = reply ? *reply : reply.error();
  return true;
}

bool UrDriverNode::loadProgram(leaf_probe::LoadProgram::Request& req, leaf_probe::LoadProgram::Response& res) {
  if (req.program.empty() || req.program.find('\n') != std::string::npos) {
    res.success = false;
    res.message = "the program name must be one non-empty line";
    return true;
  }
  auto reply = client_->dashboard("load " + req.program);
  res.success = reply && reply->rfind("Loading program", 0) == 0;
  res.message = reply ? *reply : reply.error();
  return true;
}

}  // namespace leaf_probe
