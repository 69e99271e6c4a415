#include "leaf_probe/ros/ros_chamber_hardware.h"

#include <leaf_probe/AssembleSweep.h>
#include <leaf_probe/CaptureView.h>
#include <leaf_probe/Measure.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <std_srvs/Trigger.h>

#include <chrono>
#include <cmath>
#include <future>
#include <memory>
#include <thread>

#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/ros/params.h"

namespace leaf_probe {

namespace {

constexpr double kPollS = 0.01;
constexpr double kStatusWaitS = 3.0;  // wall: for ur_driver's latched robot_status when a job connects
constexpr double kMaxSweepJointStepRad = 0.2;
constexpr double kMaxWaypointStepRad = 1.5;  // below the driver's max_waypoint_jump_rad (pi)  // a larger step between
                                             // sweep waypoints is an IK branch switch

Error cancelled() { return Error{"the job was cancelled", ErrorCode::kCancelled}; }

constexpr char kRobotLost[] = "robot connection lost";

Error robotLost(const std::string& why) {
  // ur_driver's reasons already say it; other drivers' may not.
  if (why.find(kRobotLost) != std::string::npos) return Error{why, ErrorCode::kRobotLost};
  return Error{std::string(kRobotLost) + ": " + why, ErrorCode::kRobotLost};
}

std::vector<Eigen::Vector3d> pointsOf(const sensor_msgs::PointCloud2& cloud) {
  std::vector<Eigen::Vector3d> points;
  if (cloud.width * cloud.height == 0) return points;
  points.reserve(cloud.width * cloud.height);
  for (sensor_msgs::PointCloud2ConstIterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z"); x != x.end();
       ++x, ++y, ++z) {
    if (std::isfinite(*x) && std::isfinite(*y) && std::isfinite(*z)) points.emplace_back(*x, *y, *z);
  }
  return points;
}

/// Time at which a trapezoidal (or triangular) profile of `speed` and `accel` over `length` reaches `s`.
double timeAtDisplacement(double s, double length, double speed, double accel) {
  const double ramp = speed * speed / (2.0 * accel);
  if (2.0 * ramp > length) {  // triangular: never reaches full speed
    const double half = length / 2.0;
    const double peak_t = std::sqrt(2.0 * half / accel);
    return s <= half ? std::sqrt(2.0 * s / accel) : 2.0 * peak_t - std::sqrt(2.0 * (length - s) / accel);
  }
  const double cruise_end = length - ramp;
  if (s <= ramp) return std::sqrt(2.0 * s / accel);
  if (s <= cruise_end) return speed / accel + (s - ramp) / speed;
  return speed / accel + (cruise_end - ramp) / speed + speed / accel - std::sqrt(2.0 * (length - s) / accel);
}

/// One-shot call of an idempotent service (asking twice does no harm: clearing the map, assembling a stamp range,
/// capturing one more view from where the camera stands). roscpp's one-shot calls can fail although the server
/// answered: the client sees the server close the connection before it reads the answer (ros/ros_comm#1976; seen
/// here as a failed /clear_map with kinect_mapper alive and silent, on a busy CI machine). So a failed call to a
/// service that is still there is asked once more.
template <typename Service>
Status callIdempotent(const std::string& name, Service& srv, double timeout_s) {
  if (!ros::service::waitForService(name, ros::Duration(timeout_s))) {
    return Error{"service " + name + " is not available (is its node running?)"};
  }
  if (ros::service::call(name, srv)) return Status::Ok();
  if (ros::service::exists(name, false)) {
    ROS_WARN_STREAM("service " << name << ": the call failed with the service still there; asking once more");
    if (ros::service::call(name, srv)) return Status::Ok();
  }
  return Error{"service " + name + " failed (its node died or refused the call)"};
}

/// Calls a service with a wall-clock limit: roscpp's calls have none, and an instrument that hangs must not hang the
/// job. A call still under way at the limit is left to finish in its own thread (it owns the request).
template <typename Service>
Status callWithin(const std::string& name, std::shared_ptr<Service> srv, double timeout_s) {
  if (!ros::service::waitForService(name, ros::Duration(std::min(timeout_s, 5.0)))) {
    return Error{"service " + name + " is not available (is its node running?)"};
  }
  auto done = std::make_shared<std::promise<bool>>();
  std::future<bool> answered = done->get_future();
  std::thread([name, srv, done] { done->set_value(ros::service::call(name, *srv)); }).detach();
  if (answered.wait_for(std::chrono::duration<double>(timeout_s)) != std::future_status::ready) {
    return Error{"service " + name + " gave no answer within " + std::to_string(timeout_s) + " s"};
  }
  if (!answered.get()) return Error{"service " + name + " failed (its node died or refused the call)"};
  return Status::Ok();
}

}  // namespace

Result<RosChamberHardwareConfig> rosChamberHardwareConfig(const ros::NodeHandle& pnh, const std::string& config_dir) {
  RosChamberHardwareConfig config;
  config.instrument_service = pnh.param<std::string>("instrument_service", "");
  config.instrument_type = pnh.param<std::string>("instrument_type", config.instrument_type);
  if (config.instrument_type != "measure" && config.instrument_type != "trigger") {
    return Error{pnh.resolveName("instrument_type") + " must be 'measure' (leaf_probe/Measure) or 'trigger' " +
                     "(std_srvs/Trigger), got '" + config.instrument_type + "'",
                 ErrorCode::kInvalidInput};
  }
  auto instrument_timeout = doubleParam(pnh, "instrument_timeout_s", config.instrument_timeout_s, 0.1, 3600.0);
  if (!instrument_timeout) return Error{instrument_timeout.error()};
  config.instrument_timeout_s = *instrument_timeout;
  auto connect = doubleParam(pnh, "connect_timeout_s", config.connect_timeout_s, 0.1, 3600.0);
  if (!connect) return Error{connect.error()};
  config.connect_timeout_s = *connect;
  auto service = doubleParam(pnh, "service_timeout_s", config.service_timeout_s, 0.1, 3600.0);
  if (!service) return Error{service.error()};
  config.service_timeout_s = *service;
  auto status_timeout = doubleParam(pnh, "robot_status_timeout_s", config.robot_status_timeout_s, 0.0, 3600.0);
  if (!status_timeout) return Error{status_timeout.error()};
  config.robot_status_timeout_s = *status_timeout;
  auto robot = loadRobotConfigFile(config_dir + "/robot.yaml");
  if (!robot) return Error{robot.error()};
  config.limits = robot->limits;
  return config;
}

Result<std::unique_ptr<RosChamberHardware>> RosChamberHardware::connect(ros::NodeHandle& nh,
                                                                        const RosChamberHardwareConfig& config) {
  std::unique_ptr<RosChamberHardware> hw(new RosChamberHardware(nh, config));
  // Every wait here is on the wall clock: in simulation a lost controller takes the clock with it.
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(config.connect_timeout_s);
  const auto waitUntil = [&](const ros::WallTime& until, const auto& ready) {
    while (ros::ok() && !ready() && ros::WallTime::now() < until) ros::WallDuration(kPollS).sleep();
    return ready();
  };
  // The driver's status first (latched, so it comes at once): a robot the driver cannot reach is named as such, not
  // as an action server or joint states that do not appear.
  waitUntil(std::min(deadline, ros::WallTime::now() + ros::WallDuration(kStatusWaitS)), [&] {
    std::lock_guard<std::mutex> lock(hw->mutex_);
    return hw->robot_status_.has_value();
  });
  if (auto link = hw->robotLink(); !link) return link.failure();
  if (!waitUntil(deadline, [&] { return hw->execute_->isServerConnected(); })) {
    return Error{"the driver's action " + nh.resolveName(config.execute_action) + " did not appear within " +
                 std::to_string(config.connect_timeout_s) + " s (is ur_driver running?)"};
  }
  if (!waitUntil(deadline, [&] { return hw->latestJoints().has_value(); })) {
    if (auto link = hw->robotLink(); !link) return link.failure();
    return Error{"no joint state on " + nh.resolveName(config.joint_states_topic) + " within " +
                 std::to_string(config.connect_timeout_s) + " s"};
  }
  for (const std::string& service : {config.capture_service, config.assemble_service}) {
    if (!ros::service::waitForService(nh.resolveName(service), ros::Duration(config.connect_timeout_s))) {
      return Error{"service " + nh.resolveName(service) + " did not appear within " +
                   std::to_string(config.connect_timeout_s) + " s"};
    }
  }
  return hw;
}

RosChamberHardware::RosChamberHardware(ros::NodeHandle& nh, const RosChamberHardwareConfig& config)
    : nh_(nh), config_(config) {
  joint_sub_ = nh_.subscribe(config_.joint_states_topic, 10, &RosChamberHardware::onJointState, this);
  status_sub_ = nh_.subscribe(config_.robot_status_topic, 10, &RosChamberHardware::onRobotStatus, this);
  // The client spins its own thread, so results arrive while the job's thread waits for them.
  execute_ =
      std::make_unique<actionlib::SimpleActionClient<leaf_probe::ExecutePathAction>>(nh_, config_.execute_action, true);
}

void RosChamberHardware::onJointState(const sensor_msgs::JointState::ConstPtr& msg) {
  const auto q = jointsFromRos(*msg);
  if (!q) return;  // an incomplete message is not the arm's state
  std::lock_guard<std::mutex> lock(mutex_);
  joints_ = *q;
  joints_stamp_ = msg->header.stamp;
}

void RosChamberHardware::onRobotStatus(const leaf_probe::RobotStatus::ConstPtr& msg) {
  std::lock_guard<std::mutex> lock(mutex_);
  robot_status_ = *msg;
  robot_status_received_ = ros::WallTime::now();
}

Status RosChamberHardware::robotLink() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!robot_status_) return Status::Ok();  // a driver without a status topic: its path results still tell
  if (!robot_status_->connected || robot_status_->state_stale) {
    return robotLost(robot_status_->not_ready_reason.empty() ? "ur_driver reports no state stream"
                                                             : robot_status_->not_ready_reason);
  }
  const double silent_s = (ros::WallTime::now() - robot_status_received_).toSec();
  if (config_.robot_status_timeout_s > 0.0 && silent_s > config_.robot_status_timeout_s) {
    return robotLost("no " + nh_.resolveName(config_.robot_status_topic) + " for " +
                     std::to_string(static_cast<int>(silent_s)) + " s (did ur_driver die?)");
  }
  return Status::Ok();
}

bool RosChamberHardware::inProtectiveStop() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return robot_status_ && robot_status_->safety_mode == "PROTECTIVE_STOP";
}

Status RosChamberHardware::waitRosTime(double seconds) {
  const ros::Time until = ros::Time::now() + ros::Duration(seconds);
  while (ros::ok() && ros::Time::now() < until) {
    if (aborted_) return cancelled();
    if (auto link = robotLink(); !link) return link;
    ros::WallDuration(kPollS).sleep();
  }
  return Status::Ok();
}

std::optional<JointVector> RosChamberHardware::latestJoints(ros::Time* stamp) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (stamp) *stamp = joints_stamp_;
  return joints_;
}

JointVector RosChamberHardware::joints() const {
  const auto q = latestJoints();
  return q ? *q : JointVector::Constant(std::numeric_limits<double>::quiet_NaN());
}

Status RosChamberHardware::runPath(const std::vector<JointVector>& path, const std::vector<double>& times_s,
                                   uint8_t mode) {
  if (aborted_) return cancelled();
  if (path.empty()) return Error{"empty path"};
  if (auto link = robotLink(); !link) return link;
  leaf_probe::ExecutePathGoal goal;
  goal.mode = mode;
  goal.speed_scale = 1.0;
  goal.trajectory.joint_names.assign(kJointNames.begin(), kJointNames.end());
  for (size_t i = 0; i < path.size(); ++i) {
    trajectory_msgs::JointTrajectoryPoint point;
    point.positions.assign(path[i].data(), path[i].data() + kNumJoints);
    if (!times_s.empty()) point.time_from_start = ros::Duration(times_s[i]);
    goal.trajectory.points.push_back(point);
  }
  execute_->sendGoal(goal);
  // The driver times the motion out itself; this bound only catches a driver that never answers.
  const double nominal_s = times_s.empty() ? 0.0 : times_s.back();
  const ros::Time deadline = ros::Time::now() + ros::Duration(nominal_s * 2.0 + config_.path_timeout_slack_s);
  // Polled on the wall clock: actionlib's waitForResult counts ROS time, which stops with a lost simulated robot.
  while (ros::ok() && !execute_->getState().isDone()) {
    ros::WallDuration(kPollS).sleep();
    if (aborted_) {
      execute_->cancelGoal();
      return cancelled();
    }
    if (!execute_->isServerConnected()) return robotLost("the driver's action server went away (ur_driver died?)");
    if (auto link = robotLink(); !link) {
      execute_->cancelGoal();  // the driver stops the arm if it still can (stopj)
      return link;
    }
    if (ros::Time::now() > deadline) {
      execute_->cancelGoal();
      return Error{"the driver did not finish the path within " +
                   std::to_string(nominal_s * 2.0 + config_.path_timeout_slack_s) + " s"};
    }
  }
  const auto state = execute_->getState();
  const auto result = execute_->getResult();
  if (state == actionlib::SimpleClientGoalState::SUCCEEDED && result && result->success) return Status::Ok();
  std::string why = result && !result->message.empty() ? result->message : state.toString() + " " + state.getText();
  if (result && result->code == leaf_probe::ExecutePathResult::CONNECTION_LOST) return robotLost("ur_driver: " + why);
  // A goal refused as not ready may be refused for the stop: the driver's status says.
  const bool protective_stop =
      result && (result->code == leaf_probe::ExecutePathResult::PROTECTIVE_STOP ||
                 (result->code == leaf_probe::ExecutePathResult::NOT_READY && inProtectiveStop()));
  return Error{"ur_driver: " + why, protective_stop ? ErrorCode::kProtectiveStop : ErrorCode::kFailed};
}

Status RosChamberHardware::executePath(const std::vector<JointVector>& planned, PathKind kind) {
  // Roadmap edges can turn a joint further than the driver accepts between two waypoints (a safety check against
  // garbage paths); split them on the same joint-space line, which is what the planner validated.
  std::vector<JointVector> path;
  for (size_t i = 0; i < planned.size(); ++i) {
    if (i > 0) {
      const JointVector step = planned[i] - planned[i - 1];
      const int pieces = static_cast<int>(std::ceil(step.cwiseAbs().maxCoeff() / kMaxWaypointStepRad));
      for (int k = 1; k < pieces; ++k) path.push_back(planned[i - 1] + step * (static_cast<double>(k) / pieces));
    }
    path.push_back(planned[i]);
  }
  return runPath(
      path, {},
      kind == PathKind::kDense ? leaf_probe::ExecutePathGoal::MODE_SERVOJ : leaf_probe::ExecutePathGoal::MODE_MOVEJ);
}

Status RosChamberHardware::newMap() {
  if (aborted_) return cancelled();
  std_srvs::Trigger srv;
  if (auto status = callIdempotent(nh_.resolveName(config_.clear_map_service), srv, config_.service_timeout_s);
      !status) {
    return status;
  }
  if (!srv.response.success) return Error{"kinect_mapper: " + srv.response.message};
  return Status::Ok();
}

Result<MapView> RosChamberHardware::captureView() {
  if (aborted_) return cancelled();
  leaf_probe::CaptureView srv;  // an empty imaging pose: the arm is already there
  if (auto status = callIdempotent(nh_.resolveName(config_.capture_service), srv, config_.service_timeout_s); !status) {
    return Error{status.error()};
  }
  if (!srv.response.success) return Error{"kinect_mapper: " + srv.response.message};
  MapView view;
  view.map_points = pointsOf(srv.response.cloud);
  view.view_points = srv.response.points_added;
  view.flying_pixels = srv.response.flying_pixels;
  view.self_filtered = srv.response.self_filtered;
  view.octomap_binary.assign(srv.response.octomap.begin(), srv.response.octomap.end());
  return view;
}

Result<SweepScan> RosChamberHardware::sweep(const SweepMotion& motion, const CropBox& crop) {
  if (aborted_) return cancelled();
  const auto q_start = latestJoints();
  if (!q_start) return Error{"no joint state"};
  // The straight line as dense joint waypoints on the start's IK branch, timed by the commanded speed profile.
  const Eigen::Vector3d direction = motion.direction_base.normalized();
  const int steps = std::max(2, static_cast<int>(std::ceil(motion.length_m / config_.sweep_step_m)));
  std::vector<JointVector> path{*q_start};
  std::vector<double> times{0.0};
  for (int i = 1; i <= steps; ++i) {
    const double s = motion.length_m * i / steps;
    Isometry T = motion.T_base_flange_start;
    T.pretranslate(s * direction);
    auto solutions = kinematics_.inverse(T, config_.limits);
    if (!solutions) return Error{"sweep line leaves the workspace " + std::to_string(s) + " m along"};
    // The first step continues the branch the job checked the line on (measured joints near a wrist singularity
    // could pick another one), the rest the previous waypoint.
    const JointVector& seed = i == 1 && motion.q_start ? *motion.q_start : path.back();
    const JointVector q = *nearestSolution(*solutions, seed);
    if ((q - path.back()).cwiseAbs().maxCoeff() > kMaxSweepJointStepRad) {
      return Error{"sweep line passes a singularity " + std::to_string(s) + " m along"};
    }
    path.push_back(q);
    times.push_back(timeAtDisplacement(s, motion.length_m, motion.speed_mps, motion.accel_mps2));
  }
  const ros::Time start = ros::Time::now();
  if (auto status = runPath(path, times, leaf_probe::ExecutePathGoal::MODE_SERVOJ); !status) {
    return Error{"sweep motion: " + status.error(), status.code()};
  }
  const ros::Time end = ros::Time::now();
  // The sensor's last lines are still on their way.
  if (auto waited = waitRosTime(config_.sweep_settle_s); !waited) return waited.failure();
  leaf_probe::AssembleSweep srv;
  srv.request.start_stamp = start;
  srv.request.end_stamp = end;
  srv.request.placement = "measured_poses";  // the lines where the arm really was (tf from the joint states)
  srv.request.crop_min = toRosPoint(crop.min_m);
  srv.request.crop_max = toRosPoint(crop.max_m);
  if (auto status = callIdempotent(nh_.resolveName(config_.assemble_service), srv, config_.service_timeout_s);
      !status) {
    return Error{status.error()};
  }
  SweepScan scan;
  if (!srv.response.success) {
    // A pass over a gap between leaves may see nothing inside the crop: an empty scan, not a failure.
    scan.warnings.push_back("sweep_assembler: " + srv.response.message);
    return scan;
  }
  scan.lines = srv.response.lines;
  scan.missing_lines = srv.response.missing_lines;
  scan.line_period_s = srv.response.line_period_s;
  scan.warnings = srv.response.warnings;
  if (srv.response.covered_from.size() != srv.response.covered_to.size()) {
    return Error{"sweep_assembler: malformed answer (" + std::to_string(srv.response.covered_from.size()) +
                 " coverage starts, " + std::to_string(srv.response.covered_to.size()) + " ends)"};
  }
  for (size_t i = 0; i < srv.response.covered_from.size(); ++i) {
    scan.covered.push_back({fromRos(srv.response.covered_from[i]), fromRos(srv.response.covered_to[i])});
  }
  for (const Eigen::Vector3d& p : pointsOf(srv.response.cloud)) scan.points.push_back(p.cast<float>());
  return scan;
}

Result<InstrumentReading> RosChamberHardware::measure(const ProbeSpec& spec, const ReadingRequest& request) {
  if (aborted_) return cancelled();
  measured_at_ = ros::Time::now() + ros::Duration(spec.dwell_s / 2.0);
  if (auto waited = waitRosTime(spec.dwell_s); !waited) return waited.failure();  // ROS time: the simulation's clock
  if (aborted_) return cancelled();
  InstrumentReading none;
  none.instrument = "none";
  none.stamp_unix_s = ros::WallTime::now().toSec();
  if (config_.instrument_service.empty()) return none;
  const std::string name = nh_.resolveName(config_.instrument_service);
  if (config_.instrument_type == "trigger") {
    auto srv = std::make_shared<std_srvs::Trigger>();
    if (auto status = callWithin(name, srv, config_.instrument_timeout_s); !status) return status.failure();
    if (!srv->response.success) return Error{"instrument " + name + ": " + srv->response.message};
    none.instrument = name;
    return none;
  }
  auto srv = std::make_shared<leaf_probe::Measure>();
  srv->request.probe = request.probe;
  srv->request.plant_id = request.plant_id;
  srv->request.leaf_id = request.leaf_id;
  srv->request.segment_id = request.segment_id;
  srv->request.tip_pose = toRos(request.T_base_tip);
  srv->request.target = toRosPoint(request.target_m);
  srv->request.normal = toRosVector(request.normal);
  if (auto status = callWithin(name, srv, config_.instrument_timeout_s); !status) return status.failure();
  if (!srv->response.success) return Error{"instrument " + name + ": " + srv->response.message};
  auto reading = fromRos(srv->response.measurement);
  if (!reading) return Error{"instrument " + name + ": " + reading.error()};
  if (reading->instrument.empty()) reading->instrument = name;
  return reading;
}

void RosChamberHardware::abort() {
  aborted_ = true;
  execute_->cancelAllGoals();
  std_srvs::Trigger srv;
  ros::service::call(nh_.resolveName(config_.stop_service), srv);  // stopj at once, also between goals
}

}  // namespace leaf_probe
