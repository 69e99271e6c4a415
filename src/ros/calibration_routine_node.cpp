#include "leaf_probe/ros/calibration_routine_node.h"

#include <actionlib/client/simple_action_client.h>
#include <leaf_probe/ExecutePathAction.h>
#include <ros/callback_queue.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include <cmath>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/geometry/pose.h"
#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/ros/params.h"
#include "leaf_probe/ros/profile_messages.h"

namespace leaf_probe {

namespace {

constexpr double kPollS = 0.01;
constexpr double kMaxWaypointStepRad = 1.5;  // below the driver's max_waypoint_jump_rad (pi)
constexpr double kStaleJointsS = 1.0;
constexpr double kJointsWaitS = 5.0;  // wall time for a (fresh) joint state before giving up
constexpr int kSensorSpinnerThreads = 2;

std::string stringParam(ros::NodeHandle& pnh, const std::string& key, const std::string& fallback) {
  std::string value;
  return pnh.getParam(key, value) && !value.empty() ? value : fallback;
}

SensingUnitFrames cadFromRobot(const RobotConfig& robot) {
  std::ifstream in(robot.urdf_path);
  std::stringstream urdf;
  urdf << in.rdbuf();
  auto cad = sensingUnitFromUrdf(urdf.str());
  if (!cad) throw std::runtime_error(robot.urdf_path + ": " + cad.error());
  return *cad;
}

}  // namespace

/// The robot through ur_driver (execute_path, joint_states) and the sensors' topics. Sensor callbacks run on their
/// own queue and spinner, so a routine can wait for data inside a service call.
class RosCalibrationRig : public CalibrationRig {
 public:
  RosCalibrationRig(ros::NodeHandle& nh, ros::NodeHandle& pnh, double settle_s) : settle_s_(settle_s) {
    auto wait = doubleParam(pnh, "wait_s", 30.0, 0.1, 3600.0);
    if (!wait) throw std::runtime_error(wait.error());
    wait_s_ = *wait;
    sensors_ = ros::NodeHandle(nh);
    sensors_.setCallbackQueue(&queue_);
    joint_sub_ =
        sensors_.subscribe(stringParam(pnh, "joint_states", "joint_states"), 20, &RosCalibrationRig::onJoints, this);
    // The images and profiles are subscribed only while a sample waits for one: a simulated sensor renders only
    // for subscribers, and the profilometer's 2000 lines/s are not needed between samples.
    ir_topic_ = nh.resolveName(stringParam(pnh, "ir_image", "kinect2/sd/image_ir_rect"));
    info_topic_ = nh.resolveName(stringParam(pnh, "camera_info", "kinect2/sd/camera_info"));
    profile_topic_ = nh.resolveName(stringParam(pnh, "profiles", "profiles"));
    // A driver that stamps lines on arrival (keyence_experimental): each sweep is re-timed as sweep_assembler does,
    // so the time offset measured here is the one the job's placement needs.
    const std::string stamps = stringParam(pnh, "profile_stamps", "acquisition");
    if (stamps != "acquisition" && stamps != "arrival") {
      throw std::invalid_argument("~profile_stamps must be acquisition or arrival, not '" + stamps + "'");
    }
    arrival_stamps_ = stamps == "arrival";
    spinner_ = std::make_unique<ros::AsyncSpinner>(kSensorSpinnerThreads, &queue_);
    spinner_->start();
    action_name_ = nh.resolveName(stringParam(pnh, "execute_action", "execute_path"));
    execute_ = std::make_unique<actionlib::SimpleActionClient<leaf_probe::ExecutePathAction>>(nh, action_name_, true);
  }
  ~RosCalibrationRig() override { spinner_->stop(); }

  Result<JointVector> joints() override {
    // Just after start-up, or with the PC loaded, the driver's stream can lag: wait a little for a fresh state.
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(kJointsWaitS);
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (joints_ && (ros::Time::now() - joints_stamp_).toSec() <= kStaleJointsS) return *joints_;
        if (ros::WallTime::now() > deadline) {
          if (!joints_) return Error{"no joint state on " + joint_sub_.getTopic() + " (is ur_driver running?)"};
          return Error{"the joint states on " + joint_sub_.getTopic() + " are stale"};
        }
      }
      ros::WallDuration(kPollS).sleep();
    }
  }

  /// The mean of the joint states stamped in [now, now + window_s] (the arm at rest): waits for the window to pass.
  Result<JointVector> jointsAtRest(double window_s) override {
    if (window_s <= 0.0) return joints();
    const ros::Time from = ros::Time::now(), to = from + ros::Duration(window_s);
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(kJointsWaitS + window_s);
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (joints_ && joints_stamp_ >= to) {
          JointVector sum = JointVector::Zero();
          int count = 0;
          for (const auto& [stamp, q] : history_) {
            if (stamp >= from && stamp <= to) sum += q, ++count;
          }
          if (count > 0) return JointVector(sum / count);
          return *joints_;
        }
        if (ros::WallTime::now() > deadline) {
          if (!joints_) return Error{"no joint state on " + joint_sub_.getTopic() + " (is ur_driver running?)"};
          return Error{"the joint states on " + joint_sub_.getTopic() + " are stale"};
        }
      }
      ros::WallDuration(kPollS).sleep();
    }
  }

  Status move(const std::vector<JointVector>& planned) override {
    if (!execute_->waitForServer(ros::Duration(wait_s_))) {
      return Error{"the driver's action " + action_name_ + " is not available (is ur_driver running?)"};
    }
    leaf_probe::ExecutePathGoal goal;
    goal.mode = leaf_probe::ExecutePathGoal::MODE_MOVEJ;
    goal.speed_scale = 1.0;
    goal.trajectory.joint_names.assign(kJointNames.begin(), kJointNames.end());
    for (size_t i = 0; i < planned.size(); ++i) {
      // Split long joint-space steps on the same straight line (what the check validated).
      if (i > 0) {
        const JointVector step = planned[i] - planned[i - 1];
        const int pieces = static_cast<int>(std::ceil(step.cwiseAbs().maxCoeff() / kMaxWaypointStepRad));
        for (int k = 1; k < pieces; ++k) addPoint(goal, planned[i - 1] + step * (static_cast<double>(k) / pieces));
      }
      addPoint(goal, planned[i]);
    }
    execute_->sendGoal(goal);
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(10.0 * wait_s_);
    while (!execute_->waitForResult(ros::Duration(0.1))) {
      if (!ros::ok()) return Error{"shutting down"};
      if (ros::WallTime::now() > deadline) {
        execute_->cancelGoal();
        return Error{"ur_driver did not finish the move in time"};
      }
    }
    const auto state = execute_->getState();
    const auto result = execute_->getResult();
    if (state != actionlib::SimpleClientGoalState::SUCCEEDED || !result || !result->success) {
      return Error{"ur_driver: " + (result && !result->message.empty() ? result->message : state.toString())};
    }
    stopped_at_ = ros::Time::now();
    return Status::Ok();
  }

  Result<cv::Mat> irImage() override {
    auto msg = waitFor<sensor_msgs::Image>(ir_topic_, ir_, &RosCalibrationRig::onIr, 2);
    if (!msg) return Error{msg.error()};
    const sensor_msgs::Image& m = **msg;
    if (m.encoding != sensor_msgs::image_encodings::MONO8 && m.encoding != sensor_msgs::image_encodings::MONO16) {
      return Error{ir_topic_ + ": encoding " + m.encoding + ", expected mono8 or mono16"};
    }
    cv::Mat image(static_cast<int>(m.height), static_cast<int>(m.width), CV_8UC1);
    for (int v = 0; v < image.rows; ++v) {
      const uint8_t* row = m.data.data() + static_cast<size_t>(v) * m.step;
      for (int u = 0; u < image.cols; ++u) {
        if (m.encoding == sensor_msgs::image_encodings::MONO8) {
          image.at<uint8_t>(v, u) = row[u];
        } else {  // the Kinect V2's IR is 16 bit; scale like iai_kinect2's viewer
          uint16_t value;
          std::memcpy(&value, row + 2 * u, sizeof(value));
          image.at<uint8_t>(v, u) = cv::saturate_cast<uint8_t>(value / 256.0);
        }
      }
    }
    return image;
  }

  Result<PinholeIntrinsics> irIntrinsics() override {
    ros::Subscriber sub = sensors_.subscribe(info_topic_, 2, &RosCalibrationRig::onInfo, this);
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(wait_s_);
    while (ros::ok() && ros::WallTime::now() < deadline) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (info_) {
          PinholeIntrinsics k;
          k.width_px = static_cast<int>(info_->width);
          k.height_px = static_cast<int>(info_->height);
          k.fx = info_->K[0];
          k.cx = info_->K[2];
          k.fy = info_->K[4];
          k.cy = info_->K[5];
          return k;
        }
      }
      ros::WallDuration(kPollS).sleep();
    }
    return Error{"no camera_info on " + info_topic_ + " within " + std::to_string(wait_s_) + " s"};
  }

  Result<std::vector<Eigen::Vector3d>> profile() override {
    auto msg = waitFor<sensor_msgs::PointCloud2>(profile_topic_, profile_, &RosCalibrationRig::onProfile, 200);
    if (!msg) return Error{msg.error()};
    std::vector<Eigen::Vector3d> points;
    auto decoded = decodeProfile(**msg);
    if (!decoded) return Error{profile_topic_ + ": " + decoded.error()};
    for (const auto& p : decoded->points) points.push_back(p.cast<double>());
    return points;
  }

  /// The straight line as a timed servoj path through ur_driver, the profiles and joint states recorded meanwhile
  /// (from the first line after subscribing until settle_s after the driver reported the end).
  Result<RecordedSweep> sweep(const CalibrationSweepMotion& motion) override {
    if (!execute_->waitForServer(ros::Duration(wait_s_))) {
      return Error{"the driver's action " + action_name_ + " is not available (is ur_driver running?)"};
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      recorded_ = RecordedSweep();
      recording_ = true;
    }
    ros::Subscriber sub = sensors_.subscribe(profile_topic_, kSweepQueue, &RosCalibrationRig::onSweepProfile, this);
    const auto stop = [this]() {
      std::lock_guard<std::mutex> lock(mutex_);
      recording_ = false;
    };
    const ros::WallTime first_deadline = ros::WallTime::now() + ros::WallDuration(wait_s_);
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!recorded_.lines.empty()) break;
      }
      if (!ros::ok() || ros::WallTime::now() > first_deadline) {
        stop();
        return Error{"no profile on " + profile_topic_ + " within " + std::to_string(wait_s_) + " s"};
      }
      ros::WallDuration(kPollS).sleep();
    }
    leaf_probe::ExecutePathGoal goal;
    goal.mode = leaf_probe::ExecutePathGoal::MODE_SERVOJ;
    goal.speed_scale = 1.0;
    goal.trajectory.joint_names.assign(kJointNames.begin(), kJointNames.end());
    for (size_t i = 0; i < motion.path.size(); ++i) {
      addPoint(goal, motion.path[i]);
      if (i < motion.times_s.size()) goal.trajectory.points.back().time_from_start = ros::Duration(motion.times_s[i]);
    }
    execute_->sendGoal(goal);
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(10.0 * wait_s_);
    while (!execute_->waitForResult(ros::Duration(0.1))) {
      if (!ros::ok() || ros::WallTime::now() > deadline) {
        execute_->cancelGoal();
        stop();
        return Error{"ur_driver did not finish the sweep in time"};
      }
    }
    const auto state = execute_->getState();
    const auto result = execute_->getResult();
    if (state != actionlib::SimpleClientGoalState::SUCCEEDED || !result || !result->success) {
      stop();
      return Error{"ur_driver: " + (result && !result->message.empty() ? result->message : state.toString())};
    }
    ros::Duration(settle_s_).sleep();  // the last lines are still on their way
    stop();
    stopped_at_ = ros::Time::now();
    std::lock_guard<std::mutex> lock(mutex_);
    if (arrival_stamps_) {
      std::vector<ScanProfile> stamps(recorded_.lines.size());
      for (size_t i = 0; i < stamps.size(); ++i) stamps[i].stamp_s = recorded_.lines[i].stamp_s;
      auto retimed = retimeArrivalStamps(stamps);
      if (!retimed) return Error{"re-timing the sweep's arrival stamps: " + retimed.error()};
      for (size_t i = 0; i < stamps.size(); ++i) recorded_.lines[i].stamp_s = stamps[i].stamp_s;
    }
    return recorded_;
  }

 private:
  static constexpr uint32_t kSweepQueue = 4000;
  static constexpr double kHistoryS = 2.0;

  void onSweepProfile(const sensor_msgs::PointCloud2::ConstPtr& msg) {
    TimedProfileLine line;
    line.stamp_s = msg->header.stamp.toSec();
    auto decoded = decodeProfile(*msg);
    if (!decoded) {
      ROS_WARN_STREAM_THROTTLE(5.0, "calibration_routine: " << profile_topic_ << ": " << decoded.error());
      return;
    }
    for (const auto& p : decoded->points) line.points.push_back(p.cast<double>());
    std::lock_guard<std::mutex> lock(mutex_);
    if (recording_) recorded_.lines.push_back(std::move(line));
  }

  static void addPoint(leaf_probe::ExecutePathGoal& goal, const JointVector& q) {
    trajectory_msgs::JointTrajectoryPoint point;
    point.positions.assign(q.data(), q.data() + kNumJoints);
    goal.trajectory.points.push_back(point);
  }

  /// Subscribes to `topic` until a message stamped at least settle_s after the arm stopped arrives in `slot`.
  template <typename Msg>
  Result<boost::shared_ptr<const Msg>> waitFor(const std::string& topic, boost::shared_ptr<const Msg>& slot,
                                               void (RosCalibrationRig::*callback)(const boost::shared_ptr<const Msg>&),
                                               uint32_t queue) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      slot.reset();
    }
    ros::Subscriber sub = sensors_.subscribe(topic, queue, callback, this);
    const ros::Time after = stopped_at_ + ros::Duration(settle_s_);
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(wait_s_);
    while (ros::ok() && ros::WallTime::now() < deadline) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (slot && slot->header.stamp >= after) return slot;
      }
      ros::WallDuration(kPollS).sleep();
    }
    return Error{"nothing on " + topic + " within " + std::to_string(wait_s_) + " s after the arm stopped" +
                 (sub.getNumPublishers() == 0 ? " (no publisher: is the sensor driver running?)" : "")};
  }

  void onJoints(const sensor_msgs::JointState::ConstPtr& msg) {
    const auto q = jointsFromRos(*msg);
    if (!q) return;  // an incomplete message is not the arm's state
    std::lock_guard<std::mutex> lock(mutex_);
    joints_ = *q;
    joints_stamp_ = msg->header.stamp.isZero() ? ros::Time::now() : msg->header.stamp;
    history_.emplace_back(joints_stamp_, *q);
    while (!history_.empty() && (joints_stamp_ - history_.front().first).toSec() > kHistoryS) history_.pop_front();
    if (recording_) recorded_.joint_states.emplace_back(joints_stamp_.toSec(), *q);
  }
  void onIr(const sensor_msgs::Image::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    ir_ = msg;
  }
  void onInfo(const sensor_msgs::CameraInfo::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    info_ = msg;
  }
  void onProfile(const sensor_msgs::PointCloud2::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    profile_ = msg;
  }

  double settle_s_;
  bool arrival_stamps_ = false;
  double wait_s_ = 30.0;
  std::string action_name_;
  ros::CallbackQueue queue_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  ros::NodeHandle sensors_;
  ros::Subscriber joint_sub_;
  std::string ir_topic_, info_topic_, profile_topic_;
  std::unique_ptr<actionlib::SimpleActionClient<leaf_probe::ExecutePathAction>> execute_;
  std::mutex mutex_;
  std::optional<JointVector> joints_;
  ros::Time joints_stamp_;
  std::deque<std::pair<ros::Time, JointVector>> history_;  ///< the last kHistoryS of joint states (jointsAtRest)
  sensor_msgs::Image::ConstPtr ir_;
  sensor_msgs::CameraInfo::ConstPtr info_;
  bool recording_ = false;  // a sweep is being recorded (profiles and joint states)
  RecordedSweep recorded_;
  sensor_msgs::PointCloud2::ConstPtr profile_;
  ros::Time stopped_at_;
};

CalibrationRoutineNode::CalibrationRoutineNode(ros::NodeHandle& nh, ros::NodeHandle& pnh,
                                               std::optional<CalibrationTruth> truth)
    : truth_(std::move(truth)) {
  if (!pnh.getParam("out_dir", out_dir_) || out_dir_.empty()) {
    throw std::runtime_error(pnh.getNamespace() + "/out_dir is required (where sessions and results go)");
  }
  const std::string mode = stringParam(pnh, "mode", "driver");
  if (mode != "driver") {
    throw std::runtime_error(pnh.getNamespace() + "/mode '" + mode +
                             "': calibration_routine runs through ur_driver only; the in-process simulated routine "
                             "is sim_calibration_routine (~mode simulated_world)");
  }
  RobotConfig robot;
  auto arm = CollisionModelArm::fromRobotConfigFile(configFilePath(pnh, "robot", "robot.yaml"), &robot);
  if (!arm) throw std::runtime_error(arm.error());
  arm_ = std::move(*arm);
  cad_ = cadFromRobot(robot);
  home_ = robot.home_rad;
  auto routine = loadCalibrationRoutineFile(configFilePath(pnh, "routine_config", "calibration_routine.yaml"));
  if (!routine) throw std::runtime_error(routine.error());
  routine_ = *routine;
  int n = 0;
  if (pnh.getParam("handeye_poses", n) && n > 0) routine_.routine.handeye_poses = n;
  if (pnh.getParam("lines_per_plate", n) && n > 0) routine_.routine.lines_per_plate = n;
  if (pnh.getParam("time_offset_plates", n) && n >= 0) routine_.routine.time_offset_plates = n;
  install_dir_ = stringParam(pnh, "install_dir", configDir() + "/calibration");
  tcp_taught_file_ = stringParam(pnh, "tcp_taught_file", out_dir_ + "/tcp_taught_joints.yaml");
  pnh.param("force", force_, false);
  arrival_stamps_ = stringParam(pnh, "profile_stamps", "acquisition") == "arrival";
  check_ = std::make_unique<CalibrationMotionCheck>(
      *arm_, fixtureSurfacePoints(routine_.fixture, routine_.routine.obstacle_spacing_m), routine_.routine.clearance_m);
  rig_ = std::make_unique<RosCalibrationRig>(nh, pnh, routine_.routine.settle_s);
  services_.push_back(pnh.advertiseService("run_handeye", &CalibrationRoutineNode::runHandEye, this));
  services_.push_back(pnh.advertiseService("run_profilometer", &CalibrationRoutineNode::runProfilometer, this));
  services_.push_back(pnh.advertiseService("run_tcp", &CalibrationRoutineNode::runTcp, this));
  services_.push_back(pnh.advertiseService("record_tcp_pose", &CalibrationRoutineNode::recordTcpPose, this));
  ROS_INFO_STREAM("calibration_routine: through ur_driver; fixture: "
                  << (routine_.fixture.chessboard ? "a chessboard, " : "") << routine_.fixture.plates.size()
                  << " plates; calibration files go to " << install_dir_ << (force_ ? " (forced)" : ""));
}

CalibrationRoutineNode::~CalibrationRoutineNode() = default;

Result<std::string> CalibrationRoutineNode::guided(const std::string& name,
                                                   const std::function<Status(const std::string&)>& record) {
  std::unique_lock<std::mutex> lock(busy_, std::try_to_lock);
  if (!lock.owns_lock()) return Error{"another routine is running"};
  const std::string session = out_dir_ + "/sessions/" + name;
  std::error_code ec;
  std::filesystem::remove_all(session, ec);
  if (auto s = record(session); !s) return Error{s.error()};
  const std::string source = "guided routine through ur_driver, session " + session;
  std::ostringstream text;
  Json json;
  std::optional<InstallDecision> decision;
  if (name == "tcp") {
    auto tcp = solveTcpSession(session);
    if (!tcp) return Error{tcp.error()};
    tcp->file.source = source;
    auto d = installTcpCalibration(tcp->file, install_dir_ + "/" + kTcpCalibrationFile, force_);
    if (!d) return Error{d.error()};
    decision = *d;
    const Eigen::Vector3d& p = tcp->result.tip_in_flange_m;
    text << "tip in flange [" << p.x() << ", " << p.y() << ", " << p.z() << "] m, residual "
         << tcp->file.residual_rms_mm << " mm, standard errors " << tcp->file.standard_error_mm.transpose() << " mm";
    json["residual_mm"] = tcp->file.residual_rms_mm;
    json["poses"] = tcp->file.poses;
    if (truth_) {
      const double e = (p - truth_->tip_in_flange_m).norm() * 1e3;
      text << "; against the world truth " << e << " mm";
      json["error_mm"] = e;
    }
  } else if (name == "handeye") {
    auto he = solveHandEyeSession(session);
    if (!he) return Error{he.error()};
    he->file.source = source;
    for (const std::string& w : he->result.warnings) text << "warning: " << w << "\n";
    if (!he->missed.empty()) text << he->missed.size() << " images without the target\n";
    for (const std::string& r : he->rejected) text << "view left out: " << r << "\n";
    auto d = installMountCalibration(he->file, "kinect_handeye", install_dir_ + "/" + kKinectCalibrationFile, force_);
    if (!d) return Error{d.error()};
    decision = *d;
    text << he->result.samples << " poses, residual " << he->result.residual_mm << " mm / " << he->result.residual_deg
         << " deg, reprojection " << he->reprojection_rms_px << " px";
    json["residual_mm"] = he->result.residual_mm;
    json["residual_deg"] = he->result.residual_deg;
    json["poses"] = he->result.samples;
    if (truth_) {
      const double mm = translationError(he->result.T_flange_camera, truth_->T_flange_kinect) * 1e3;
      const double deg = rotationErrorDeg(he->result.T_flange_camera, truth_->T_flange_kinect);
      const double cad_mm = translationError(cad_.T_flange_kinect, truth_->T_flange_kinect) * 1e3;
      text << "; against the world truth " << mm << " mm, " << deg << " deg (CAD: " << cad_mm << " mm)";
      json["error_mm"] = mm;
      json["error_deg"] = deg;
      json["cad_error_mm"] = cad_mm;
    }
  } else {
    auto prof = solveProfilometerSession(session);
    if (!prof) return Error{prof.error()};
    prof->file.source = source;
    for (const std::string& w : prof->result.warnings) text << "warning: " << w << "\n";
    std::ofstream(out_dir_ + "/profilometer_convergence.txt") << formatConvergenceTable(prof->result);
    if (auto s = writeConvergencePlot(prof->result, out_dir_ + "/profilometer_convergence.png"); !s) {
      return Error{s.error()};
    }
    auto d =
        installMountCalibration(prof->file, "profilometer", install_dir_ + "/" + kProfilometerCalibrationFile, force_);
    if (!d) return Error{d.error()};
    decision = *d;
    const double rms_mm = prof->result.iterations.back().rms_m * 1e3;
    text << prof->result.planes << " plates, " << prof->result.lines << " lines, " << prof->result.solver_iterations
         << " iterations, RMS " << rms_mm << " mm";
    json["iterations"] = prof->result.solver_iterations;
    json["rms_mm"] = rms_mm;
    json["planes"] = prof->result.planes;
    json["lines"] = prof->result.lines;
    if (prof->time_offset) {
      text << "; time offset " << prof->time_offset->time_offset_s * 1e3 << " ms (SE "
           << prof->time_offset->standard_error_s * 1e3 << " ms, " << prof->time_offset->sweeps << " sweeps)";
      json["time_offset_s"] = prof->time_offset->time_offset_s;
      json["sweeps"] = prof->time_offset->sweeps;
      // The world's truth is the sensor's start delay; arrival stamps carry the driver's latency instead, which the
      // world does not define (it is the driver's), so there is nothing to score the offset against.
      if (truth_ && !arrival_stamps_) {
        json["time_offset_error_s"] = prof->time_offset->time_offset_s - truth_->profilometer_start_delay_s;
      }
    }
    if (truth_) {
      const Isometry& X = prof->result.T_flange_scanner;
      const double mm = translationError(X, truth_->T_flange_profilometer) * 1e3;
      const double deg = rotationErrorDeg(X, truth_->T_flange_profilometer);
      const double cad_mm = translationError(cad_.T_flange_profilometer, truth_->T_flange_profilometer) * 1e3;
      text << "; against the world truth " << mm << " mm, " << deg << " deg (CAD: " << cad_mm << " mm)";
      json["error_mm"] = mm;
      json["error_deg"] = deg;
      json["cad_error_mm"] = cad_mm;
    }
  }
  json["installed"] = decision->written;
  writeTruthReport(name, json);
  text << "\n" << decision->what;
  return text.str();
}

void CalibrationRoutineNode::writeTruthReport(const std::string& key, const Json& section) {
  truth_report_[key] = section;
  Json report = Json::object();
  for (const auto& [k, v] : truth_report_) report[k] = v;  // sorted by name, as the map keeps them
  if (auto s = writeJsonFile(out_dir_ + "/calibration_report.json", report); !s) {
    ROS_WARN_STREAM("calibration_routine: " << s.error());
  }
}

namespace {
bool answer(const Result<std::string>& r, std_srvs::Trigger::Response& res, const std::string& what) {
  res.success = r.ok();
  res.message = r ? *r : r.error();
  if (r) {
    ROS_INFO_STREAM("calibration_routine: " << what << ": " << *r);
  } else {
    ROS_ERROR_STREAM("calibration_routine: " << what << ": " << r.error());
  }
  return true;
}
}  // namespace

bool CalibrationRoutineNode::runHandEye(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  GuidedRoutineContext c{rig_.get(), check_.get(), cad_, home_,
                         [](const std::string& s) { ROS_INFO_STREAM("calibration_routine: " << s); }};
  return answer(
      guided("handeye",
             [&](const std::string& dir) { return runGuidedHandEye(c, routine_.fixture, routine_.routine, dir); }),
      res, "hand-eye");
}

bool CalibrationRoutineNode::runProfilometer(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  GuidedRoutineContext c{rig_.get(), check_.get(), cad_, home_,
                         [](const std::string& s) { ROS_INFO_STREAM("calibration_routine: " << s); }};
  return answer(
      guided("profilometer",
             [&](const std::string& dir) { return runGuidedProfilometer(c, routine_.fixture, routine_.routine, dir); }),
      res, "profilometer");
}

bool CalibrationRoutineNode::runTcp(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  GuidedRoutineContext c{rig_.get(), check_.get(), cad_, home_,
                         [](const std::string& s) { ROS_INFO_STREAM("calibration_routine: " << s); }};
  auto taught = readTaughtJoints(tcp_taught_file_);
  if (!taught) return answer(Error{taught.error()}, res, "tcp");
  return answer(guided("tcp", [&](const std::string& dir) { return runGuidedTcp(c, *taught, routine_.routine, dir); }),
                res, "tcp");
}

bool CalibrationRoutineNode::recordTcpPose(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  auto q = rig_->joints();
  if (!q) return answer(Error{q.error()}, res, "record_tcp_pose");
  std::vector<JointVector> taught;
  if (std::filesystem::exists(tcp_taught_file_)) {
    auto old = readTaughtJoints(tcp_taught_file_);
    if (!old) return answer(Error{old.error()}, res, "record_tcp_pose");
    taught = *old;
  }
  taught.push_back(*q);
  if (auto s = writeTaughtJoints(tcp_taught_file_, taught); !s) return answer(Error{s.error()}, res, "record_tcp_pose");
  return answer(std::to_string(taught.size()) + " taught poses in " + tcp_taught_file_, res, "record_tcp_pose");
}

}  // namespace leaf_probe
