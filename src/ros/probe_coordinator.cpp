#include "leaf_probe/ros/probe_coordinator.h"

#include <malloc.h>
#include <ros/package.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/probing/job_setup.h"
#include "leaf_probe/robot/urdf_frames.h"
#include "leaf_probe/ros/marker_conversions.h"
#include "leaf_probe/ros/params.h"

namespace leaf_probe {

namespace {

uint8_t toRos(JobStageEvent::Stage stage) {
  using S = JobStageEvent::Stage;
  using F = leaf_probe::RunJobFeedback;
  switch (stage) {
    case S::kMapping:
      return F::STAGE_MAPPING;
    case S::kSeparating:
      return F::STAGE_SEPARATING;
    case S::kScanning:
      return F::STAGE_SCANNING;
    case S::kSegmenting:
      return F::STAGE_SEGMENTING;
    case S::kProbing:
      return F::STAGE_PROBING;
    case S::kFinishing:
      return F::STAGE_FINISHING;
  }
  return F::STAGE_STARTING;
}

/// What the operator must do after a fault the job cannot clear itself (appended to the job's error), or "".
std::string remedyFor(const Error& error) {
  if (error.code == ErrorCode::kRobotLost) {
    return "; check the robot's power, its emergency stop and the network cable to the controller; once ur_driver's "
           "robot_status says ready again, send the goal again with resume: true";
  }
  if (error.code == ErrorCode::kProtectiveStop) {
    return "; clear the cause, unlock the stop (service unlock_protective_stop of ur_driver), then send the goal "
           "again with resume: true";
  }
  return "";
}

std::string readTextFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

ProbeCoordinator::ProbeCoordinator(ros::NodeHandle& nh, ros::NodeHandle& pnh,
                                   std::unique_ptr<CoordinatorSimulation> simulation)
    : nh_(nh), simulation_(std::move(simulation)), server_(nh, "run_job", false) {
  hardware_mode_ = pnh.param<std::string>("hardware", hardware_mode_);
  if (hardware_mode_ != "ros" && hardware_mode_ != "in_process") {
    throw std::invalid_argument("~hardware '" + hardware_mode_ + "' is neither 'ros' nor 'in_process'");
  }
  if (hardware_mode_ == "in_process" && !simulation_) {
    throw std::invalid_argument(
        "~hardware in_process is a simulated chamber in this process: run sim_coordinator for it (probe_coordinator "
        "drives the node suite only)");
  }
  world_ = pnh.param<std::string>("world", hardware_mode_ == "ros" ? "robot" : simulation_->world());
  chamber_ = pnh.param<std::string>("chamber", world_);
  config_dir_ = pnh.param<std::string>("config_dir", ros::package::getPath("leaf_probe") + "/config");
  // The calibration files the job believes; empty: config_dir's calibration/ (the launch gives the same folder to
  // the URDF, sweep_assembler and prmce_planner).
  calibration_dir_ = pnh.param<std::string>("calibration_dir", "");
  pnh.param("roadmap_nodes", roadmap_nodes_, 0);
  pnh.param("max_candidates_per_segment", max_candidates_per_segment_, 0);
  pnh.param("report", report_, true);
  if (roadmap_nodes_ < 0 || max_candidates_per_segment_ < 0) {
    throw std::invalid_argument("~roadmap_nodes and ~max_candidates_per_segment must not be negative");
  }
  auto hardware_config = rosChamberHardwareConfig(pnh, config_dir_);
  if (!hardware_config) throw std::invalid_argument(hardware_config.error());
  ros_config_ = *hardware_config;
  planning_mode_ = pnh.param<std::string>("planning", planning_mode_);
  segmentation_mode_ = pnh.param<std::string>("segmentation", segmentation_mode_);
  for (const std::string* mode : {&planning_mode_, &segmentation_mode_}) {
    if (*mode != "service" && *mode != "in_process") {
      throw std::invalid_argument("~planning and ~segmentation are 'service' or 'in_process' (got '" + *mode + "')");
    }
  }
  auto services_timeout = doubleParam(pnh, "services_timeout_s", services_config_.connect_timeout_s, 0.1, 3600.0);
  if (!services_timeout) throw std::invalid_argument(services_timeout.error());
  services_config_.connect_timeout_s = *services_timeout;
  auto robot = loadRobotConfigFile(config_dir_ + "/robot.yaml");
  if (!robot) throw std::invalid_argument(robot.error());
  progress_pub_ = pnh.advertise<leaf_probe::JobProgress>("progress", 100);
  markers_pub_ = nh.advertise<visualization_msgs::MarkerArray>("job_markers", 1, true);
  pnh.param("markers_period_s", markers_period_s_, markers_period_s_);
  if (auto cad = sensingUnitFromUrdf(readTextFile(robot->urdf_path))) cad_tip_in_flange_m_ = cad->tip_in_flange_m;
  markers_timer_ = nh.createWallTimer(ros::WallDuration(std::max(0.05, markers_period_s_)),
                                      [this](const ros::WallTimerEvent&) { publishMarkers(false); });
  server_.registerGoalCallback([this](Server::GoalHandle g) { onGoal(g); });
  server_.registerCancelCallback([this](Server::GoalHandle g) { onCancel(g); });
  server_.start();
  ROS_INFO_STREAM("probe_coordinator: ready (hardware " << hardware_mode_ << ", world '" << world_ << "', planning "
                                                        << planning_mode_ << ", segmentation " << segmentation_mode_
                                                        << ")");
}

ProbeCoordinator::~ProbeCoordinator() {
  {
    std::lock_guard<std::mutex> lock(hardware_mutex_);
    cancel_requested_ = true;
    if (hardware_) hardware_->abort();
  }
  if (worker_.joinable()) worker_.join();
}

void ProbeCoordinator::onGoal(Server::GoalHandle goal) {
  leaf_probe::RunJobResult refused;
  refused.success = false;
  if (running_.exchange(true)) {
    refused.message = "a job is already running; cancel it first";
    goal.setRejected(refused, refused.message);
    return;
  }
  const auto& g = *goal.getGoal();
  if (g.results_dir.empty()) {
    refused.message = "results_dir must be set (a job never writes into a folder it was not given)";
    running_ = false;
    goal.setRejected(refused, refused.message);
    return;
  }
  if (!g.order.empty() && g.order != "paper" && g.order != "shortest") {
    refused.message = "unknown visit order '" + g.order + "' (paper or shortest)";
    running_ = false;
    goal.setRejected(refused, refused.message);
    return;
  }
  if (worker_.joinable()) worker_.join();
  goal.setAccepted();
  cancel_requested_ = false;
  worker_ = std::thread([this, goal]() mutable { run(goal); });
}

void ProbeCoordinator::onCancel(Server::GoalHandle /*goal*/) {
  std::lock_guard<std::mutex> lock(hardware_mutex_);
  cancel_requested_ = true;
  ROS_WARN("probe_coordinator: job cancelled; stopping the arm");
  if (hardware_) hardware_->abort();
}

void ProbeCoordinator::progress(const std::string& text) {
  leaf_probe::JobProgress msg;
  msg.stage = text.substr(0, text.find(':'));
  msg.done = ++steps_;
  // Probing lines say "probing: segment k/N ...": progress in segments.
  unsigned k = 0, n = 0;
  if (msg.stage == "probing" && std::sscanf(text.c_str(), "probing: segment %u/%u", &k, &n) == 2) {
    msg.done = k;
    msg.total = n;
  }
  msg.message = text;
  if (msg.stage == "probing" && text.rfind("probing: segment ", 0) == 0) last_outcome_ = text.substr(9);
  progress_pub_.publish(msg);
  ROS_INFO_STREAM("probe_coordinator: " << text);
}

void ProbeCoordinator::stageEvent(const JobStageEvent& e, Server::GoalHandle& handle) {
  last_event_ = e;
  leaf_probe::RunJobFeedback feedback;
  feedback.stage = toRos(e.stage);
  feedback.plant = static_cast<uint32_t>(e.plant);
  feedback.plants = static_cast<uint32_t>(e.plants);
  feedback.target = static_cast<uint32_t>(e.target);
  feedback.targets = static_cast<uint32_t>(e.targets);
  feedback.attempted = static_cast<uint32_t>(e.attempted);
  feedback.probed = static_cast<uint32_t>(e.probed);
  feedback.plant_id = e.plant_id;
  feedback.segment_id = e.segment_id;
  feedback.segments_done = static_cast<uint32_t>(e.segments_done);
  feedback.segments_total = static_cast<uint32_t>(e.segments_total);
  feedback.last_outcome = last_outcome_;
  feedback.elapsed_s = (ros::WallTime::now() - started_).toSec();
  feedback.remaining_s = -1.0;
  if (e.stage == JobStageEvent::Stage::kProbing && e.segments_total > 0) {
    if (!probing_seen_) probing_started_ = ros::WallTime::now();
    probing_seen_ = true;
    // Extrapolated from the segments finished so far.
    const double done = static_cast<double>(e.segments_done) / e.segments_total;
    if (done > 0.0) feedback.remaining_s = (ros::WallTime::now() - probing_started_).toSec() * (1.0 - done) / done;
  }
  feedback.text = e.stage == JobStageEvent::Stage::kProbing
                      ? "plant " + std::to_string(e.plant) + "/" + std::to_string(e.plants) + ", segment " +
                            std::to_string(e.target) + "/" + std::to_string(e.targets)
                      : "";
  handle.publishFeedback(feedback);
}

void ProbeCoordinator::fillOptions(const leaf_probe::RunJobGoal& goal, JobSetupOptions& options) {
  options.config_dir = config_dir_;
  options.calibration_dir = calibration_dir_;
  options.out = goal.results_dir;
  options.resume = goal.resume;
  options.study = goal.study;
  options.chamber = chamber_;
  options.revisit = goal.revisit;
  options.probe = goal.probe;
  options.order = goal.order;
  options.report = report_;
  if (goal.num_plants > 0) options.plants = static_cast<int>(goal.num_plants);
  if (roadmap_nodes_ > 0) options.roadmap_nodes = roadmap_nodes_;
  const int limit = max_candidates_per_segment_;
  const int per_segment = static_cast<int>(goal.probes_per_segment);
  options.job_overrides = [limit, per_segment](ProbeJobConfig& c) {
    if (limit > 0) c.max_candidates_per_segment = limit;
    if (per_segment > 0) c.probes_per_segment = per_segment;
  };
  options.progress = [this](const std::string& text) { progress(text); };
}

leaf_probe::RunJobResult ProbeCoordinator::runInProcess(const leaf_probe::RunJobGoal& goal,
                                                        Server::GoalHandle& handle) {
  InProcessJob job;
  fillOptions(goal, job.options);
  job.options.world = world_;
  job.stage = [this, &handle](const JobStageEvent& e) { stageEvent(e, handle); };
  startMarkers(cad_tip_in_flange_m_);
  job.observers = markerHooks();
  job.hardware_ready = [this](ChamberHardware* hw) {
    std::lock_guard<std::mutex> lock(hardware_mutex_);
    hardware_ = hw;
    if (hw && cancel_requested_) hw->abort();
  };
  leaf_probe::RunJobResult result = simulation_->runInProcess(job);
  result.results_dir = goal.results_dir;
  return result;
}

leaf_probe::RunJobResult ProbeCoordinator::runOverRos(const leaf_probe::RunJobGoal& goal, Server::GoalHandle& handle) {
  leaf_probe::RunJobResult result;
  result.results_dir = goal.results_dir;
  result.success = false;
  JobSetupOptions options;
  fillOptions(goal, options);
  options.world = world_;
  JobServices services;
  if (auto status = connectJobServices(services); !status) {
    result.message = status.error();
    return result;
  }
  auto setup = prepareJob(options);
  if (!setup) {
    result.message = setup.error();
    return result;
  }
  if (auto status = useJobServices(services, *setup); !status) {
    result.message = status.error();
    return result;
  }
  auto hardware = RosChamberHardware::connect(nh_, ros_config_);
  if (!hardware) {
    result.message = "hardware: " + hardware.error() + remedyFor(hardware.failure());
    return result;
  }
  {
    std::lock_guard<std::mutex> lock(hardware_mutex_);
    hardware_ = hardware->get();
    if (cancel_requested_) hardware_->abort();
  }
  ProbeJobHooks hooks;
  hooks.progress = options.progress;
  hooks.stage = [this, &handle](const JobStageEvent& e) { stageEvent(e, handle); };
  startMarkers(setup->frames.tip_in_flange_m);
  {
    const ProbeJobHooks display = markerHooks();
    hooks.plants_found = display.plants_found;
    hooks.plant_segmented = display.plant_segmented;
    hooks.attempt_recorded = display.attempt_recorded;
    hooks.executing = display.executing;
  }
  JobRunContext context;
  context.transport = "ros";
  context.clock_s = [] { return ros::Time::now().toSec(); };
  if (simulation_) {
    if (auto status = simulation_->prepareRosJob(*setup, **hardware, hooks, context); !status) {
      std::lock_guard<std::mutex> lock(hardware_mutex_);
      hardware_ = nullptr;
      result.message = status.error();
      return result;
    }
  }
  auto run = runJob(*setup, **hardware, hooks, context);
  {
    std::lock_guard<std::mutex> lock(hardware_mutex_);
    hardware_ = nullptr;
  }
  reportTransport(services, *setup);
  if (!run) {
    result.message = run.error() + remedyFor(run.failure());
    return result;
  }
  result.attempted = static_cast<uint32_t>(run->summary.attempts.size());
  result.segments = static_cast<uint32_t>(run->summary.segments);
  result.probed = static_cast<uint32_t>(run->summary.segments_probed);
  result.summary = run->report;
  result.colliding_paths = static_cast<uint32_t>(context.audit.colliding_paths);
  result.warnings = run->summary.warnings;
  // The job ran through; a contact the simulation's audit found is a score, reported with it (summary, job.log).
  result.success = true;
  result.message = context.audit.colliding_paths == 0
                       ? "done"
                       : "done; " + std::to_string(context.audit.colliding_paths) + " of " +
                             std::to_string(context.audit.paths) +
                             " motions of the true arm touched the true scene (see the summary)";
  return result;
}

Status ProbeCoordinator::connectJobServices(JobServices& services) {
  // Before prepareJob: prmce_planner's services appear once its roadmap is loaded (or built and saved), so the job
  // then loads the same file instead of building it a second time.
  if (planning_mode_ == "service") {
    progress("planning: waiting for prmce_planner (" + nh_.resolveName(services_config_.plan_service) + ")");
    auto planner = RosMotionPlanner::connect(nh_, services_config_);
    if (!planner) return Error{"planning: " + planner.error()};
    services.planner = std::move(*planner);
  }
  if (segmentation_mode_ == "service") {
    auto segmentation = RosLeafSegmentation::connect(nh_, services_config_);
    if (!segmentation) return Error{"segmentation: " + segmentation.error()};
    services.segmentation = std::move(*segmentation);
  }
  return Status::Ok();
}

Status ProbeCoordinator::useJobServices(JobServices& services, JobSetup& setup) {
  if (services.planner) {
    const Roadmap& roadmap = setup.planner->roadmap();
    if (auto status = services.planner->checkRoadmap(roadmap.hash, roadmap.nodes.size()); !status) {
      return Error{"planning: " + status.error()};
    }
    setup.motion_planner = services.planner.get();
  }
  if (services.segmentation) setup.leaf_segmentation = services.segmentation.get();
  setup.progress(
      "planning: " + std::string(services.planner ? "prmce_planner's plan_path service" : "in process") +
      "; leaf segmentation: " + (services.segmentation ? "leaf_segmenter's segment_leaves service" : "in process"));
  return Status::Ok();
}

void ProbeCoordinator::reportTransport(const JobServices& services, JobSetup& setup) {
  if (services.planner) {
    setup.progress("transport: " + services.planner->planTimes().report());
    setup.progress("transport: " + services.planner->obstacleTimes().report());
  }
  if (services.segmentation) setup.progress("transport: " + services.segmentation->segmentTimes().report());
}

void ProbeCoordinator::startMarkers(const Eigen::Vector3d& tip_in_flange_m) {
  {
    std::lock_guard<std::mutex> lock(markers_mutex_);
    JobMarkerConfig config;
    config.tip_in_flange_m = tip_in_flange_m;
    markers_ = JobMarkers(config);
    markers_dirty_ = true;
  }
  publishMarkers(true);
}

ProbeJobHooks ProbeCoordinator::markerHooks() {
  // Called on the job's thread; the timer publishes (large clouds are not serialised on every event).
  ProbeJobHooks hooks;
  auto update = [this](auto&& change) {
    std::lock_guard<std::mutex> lock(markers_mutex_);
    change(markers_);
    markers_dirty_ = true;
  };
  hooks.plants_found = [update](const std::vector<PlantBox>& boxes) {
    update([&](JobMarkers& m) { m.setPlants(boxes); });
  };
  hooks.plant_segmented = [update](const PlantResult& plant) {
    update([&](JobMarkers& m) { m.setSegmentation(plant.box.id, plant.segmentation); });
  };
  hooks.attempt_recorded = [update](const ProbeAttempt& attempt, const AttemptMotion& motion) {
    update([&](JobMarkers& m) { m.addAttempt(attempt, motion); });
  };
  hooks.executing = [update](const std::vector<JointVector>& path, const std::string&) {
    update([&](JobMarkers& m) { m.setCurrentPath(path); });
  };
  return hooks;
}

void ProbeCoordinator::publishMarkers(bool force) {
  // Nobody watching: nothing is built (the picture goes out once someone subscribes, within one period).
  if (!force && markers_pub_.getNumSubscribers() == 0) return;
  const ros::WallTime t0 = ros::WallTime::now();
  std::vector<MarkerData> markers;
  {
    std::lock_guard<std::mutex> lock(markers_mutex_);
    if (!markers_dirty_ && !force) return;
    markers_dirty_ = false;
    markers = markers_.markers();
  }
  markers_pub_.publish(toRos(markers, "base_link", ros::Time::now()));
  const double ms = (ros::WallTime::now() - t0).toSec() * 1e3;
  std::lock_guard<std::mutex> lock(markers_mutex_);
  markers_publish_ms_.push_back(ms);
}

void ProbeCoordinator::reportMarkerTimes() {
  std::vector<double> ms;
  {
    std::lock_guard<std::mutex> lock(markers_mutex_);
    ms.swap(markers_publish_ms_);
  }
  if (ms.empty()) return;
  std::sort(ms.begin(), ms.end());
  ROS_INFO_STREAM("probe_coordinator: job_markers published " << ms.size() << " times, building and sending took "
                                                              << ms[ms.size() / 2] << " ms median (" << ms.front()
                                                              << " .. " << ms.back() << " ms)");
}

void ProbeCoordinator::run(Server::GoalHandle goal) {
  started_ = ros::WallTime::now();
  steps_ = 0;
  probing_seen_ = false;
  last_outcome_.clear();
  const leaf_probe::RunJobGoal g = *goal.getGoal();
  ROS_INFO_STREAM("probe_coordinator: job into " << g.results_dir << (g.resume ? " (resume)" : ""));
  leaf_probe::RunJobResult result = hardware_mode_ == "ros" ? runOverRos(g, goal) : runInProcess(g, goal);
  bool cancelled = false;
  {
    std::lock_guard<std::mutex> lock(hardware_mutex_);
    cancelled = cancel_requested_;
  }
  publishMarkers(false);  // what the job ended with, before the result goes out
  reportMarkerTimes();
  // The node runs job after job for weeks: what the job freed goes back to the system instead of staying in
  // the allocator's free lists, where fragmentation would make the resident size creep up job by job.
  malloc_trim(0);
  running_ = false;
  if (cancelled) {
    result.success = false;
    result.message = "cancelled; every row so far is in " + g.results_dir + " (resume goes on): " + result.message;
    goal.setCanceled(result, result.message);
  } else if (result.success) {
    goal.setSucceeded(result, result.message);
  } else {
    ROS_ERROR_STREAM("probe_coordinator: " << result.message);
    goal.setAborted(result, result.message);
  }
}

}  // namespace leaf_probe
