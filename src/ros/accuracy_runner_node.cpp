#include "leaf_probe/ros/accuracy_runner_node.h"

#include <ros/package.h>
#include <std_msgs/String.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "leaf_probe/common/format.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/probing/job_setup.h"
#include "leaf_probe/probing/leaf_segmentation_provider.h"
#include "leaf_probe/probing/motion_planner.h"

namespace leaf_probe {

std::string operatorInstruction(const AccuracyOrientation& orientation, const AccuracyTestConfig& config,
                                const std::string& continue_service, const std::string& skip_service) {
  const Eigen::Vector3d& c = config.face_centre_m;
  std::string how = "place the block with its " + formatFixedOrDash(config.face_size_m * 1e3, 0) + " mm face levelled";
  if (std::abs(orientation.angle_deg) > 1e-9) {
    how += " and rotated about base " + std::string(1, orientation.axis) + " by " +
           (orientation.angle_deg > 0 ? "+" : "") + formatFixedOrDash(orientation.angle_deg, 0) + " deg";
  } else {
    how += " (edges along base x and y)";
  }
  return "orientation " + orientation.name() + ": " + how + ", face centroid at (" + formatFixedOrDash(c.x(), 3) +
         ", " + formatFixedOrDash(c.y(), 3) + ", " + formatFixedOrDash(c.z(), 3) +
         ") m in base_link, then call `rosservice call " + continue_service + "` (or `rosservice call " + skip_service +
         "` to skip this orientation)";
}

namespace {

/// accuracy.yaml, with the node's ~repeats and ~orientations over its own (when set).
Result<AccuracyTestConfig> loadTestConfig(const std::string& config_dir, int repeats,
                                          const std::vector<AccuracyOrientation>& orientations) {
  const std::string file = config_dir + "/accuracy.yaml";
  auto yaml = loadYamlFile(file);
  if (!yaml) return Error{yaml.error()};
  auto config = loadAccuracyTestConfig((*yaml)["accuracy"], file);
  if (!config) return Error{config.error()};
  if (repeats > 0) config->repeats = repeats;
  if (!orientations.empty()) config->orientations = orientations;
  return config;
}

/// The job the test probes with: the test's probe, no report, progress on rosout.
JobSetupOptions jobOptions(const std::string& config_dir, const std::string& out_dir, const std::string& probe,
                           bool simulated, int roadmap_nodes) {
  JobSetupOptions options;
  options.config_dir = config_dir;
  options.out = out_dir;
  options.probe = probe;
  options.world = simulated ? "accuracy block (simulated, node suite)" : "robot (accuracy block)";
  if (roadmap_nodes > 0) options.roadmap_nodes = roadmap_nodes;
  options.report = false;
  options.progress = [](const std::string& text) { ROS_INFO_STREAM("accuracy_runner: " << text); };
  return options;
}

/// One trial's progress line: its errors, or why it has none.
std::string trialLine(const AccuracyOrientation& orientation, int k, const AccuracyTrial& trial) {
  std::string line = orientation.name() + " repeat " + std::to_string(k + 1) + ": ";
  if (trial.ok() && trial.errors) {
    line += formatFixedOrDash(trial.errors->position_m * 1e3, 3) + " mm, " +
            formatFixedOrDash(trial.errors->angle_deg, 3) + " deg (" + std::to_string(trial.face.inliers) +
            " face points, " + formatFixedOrDash(trial.seconds, 1) + " s)";
  } else {
    line += trial.ok() ? "probed, not scored" : "FAILED: " + trial.error;
  }
  return line;
}

/// accuracy.json and accuracy.txt in the results folder.
Status writeResults(const AccuracyReport& report, const Json& extra, const std::string& table,
                    const std::string& out_dir) {
  // Written aside and renamed: whoever waits for accuracy.json never reads half of it.
  const std::string json_path = out_dir + "/accuracy.json";
  {
    std::ofstream json(json_path + ".partial");
    json << accuracyJson(report, extra);
    if (!json) return Error{json_path + ": cannot write"};
  }
  std::error_code renamed;
  std::filesystem::rename(json_path + ".partial", json_path, renamed);
  if (renamed) return Error{json_path + ": " + renamed.message()};
  std::ofstream(out_dir + "/accuracy.txt") << table;
  return Status::Ok();
}

}  // namespace

AccuracyRunnerNode::AccuracyRunnerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, AccuracyTruth truth)
    : nh_(nh), truth_(std::move(truth)) {
  if (static_cast<bool>(truth_.place_block) != static_cast<bool>(truth_.true_probe)) {
    throw std::invalid_argument("accuracy scoring needs both the block placement and the true probe pose, or neither");
  }
  out_dir_ = pnh.param<std::string>("out_dir", "");
  if (out_dir_.empty()) throw std::invalid_argument("~out_dir must be set (a new results folder)");
  config_dir_ = pnh.param<std::string>("config_dir", ros::package::getPath("leaf_probe") + "/config");
  std::stringstream list(pnh.param<std::string>("orientations", ""));
  for (std::string item; std::getline(list, item, ',');) {
    if (item.empty()) continue;
    auto o = parseOrientation(item);
    if (!o) throw std::invalid_argument("~orientations: " + o.error());
    orientations_.push_back(*o);
  }
  pnh.param("repeats", repeats_, 0);
  pnh.param("roadmap_nodes", roadmap_nodes_, 0);
  if (repeats_ < 0 || roadmap_nodes_ < 0) throw std::invalid_argument("~repeats and ~roadmap_nodes must be >= 0");
  pnh.param("operator_prompt", operator_prompt_, !truth_.place_block);
  pnh.param("prompt_timeout_s", prompt_timeout_s_, 0.0);
  if (!std::isfinite(prompt_timeout_s_) || prompt_timeout_s_ < 0.0) {
    throw std::invalid_argument("~prompt_timeout_s must be >= 0 (0: wait for the operator for ever)");
  }
  if (operator_prompt_) {
    prompt_pub_ = pnh.advertise<std_msgs::String>("prompt", 1, /*latch=*/true);
    continue_srv_ = pnh.advertiseService("continue", &AccuracyRunnerNode::onContinue, this);
    skip_srv_ = pnh.advertiseService("skip", &AccuracyRunnerNode::onSkip, this);
  }
  pnh.param("figure", figure_, true);
  pnh.param("exit_when_done", exit_when_done_, true);
  auto hardware = rosChamberHardwareConfig(pnh, config_dir_);
  if (!hardware) throw std::invalid_argument(hardware.error());
  hardware_config_ = *hardware;
  worker_ = std::thread([this] { run(); });
}

AccuracyRunnerNode::~AccuracyRunnerNode() {
  stopping_ = true;
  {
    std::lock_guard<std::mutex> lock(hardware_mutex_);
    if (hardware_) hardware_->abort();
  }
  if (worker_.joinable()) worker_.join();
}

bool AccuracyRunnerNode::onContinue(std_srvs::Trigger::Request& /*req*/, std_srvs::Trigger::Response& res) {
  res.success = gate_.reply(true, res.message);
  return true;
}

bool AccuracyRunnerNode::onSkip(std_srvs::Trigger::Request& /*req*/, std_srvs::Trigger::Response& res) {
  res.success = gate_.reply(false, res.message);
  return true;
}

std::string AccuracyRunnerNode::askOperator(const AccuracyOrientation& orientation, const AccuracyTestConfig& config) {
  const std::string text = operatorInstruction(orientation, config, continue_srv_.getService(), skip_srv_.getService());
  gate_.ask(orientation.name());
  std_msgs::String msg;
  msg.data = text;
  prompt_pub_.publish(msg);
  ROS_WARN_STREAM("accuracy_runner: OPERATOR: "
                  << text
                  << (prompt_timeout_s_ > 0.0 ? " [skipped in " + formatFixedOrDash(prompt_timeout_s_, 0) + " s]"
                                              : std::string()));
  // Wall time: the operator's clock, not the simulated one.
  const OperatorGate::Answer answer = gate_.wait(prompt_timeout_s_, [this] { return stopping_ || !ros::ok(); });
  msg.data = "";
  prompt_pub_.publish(msg);
  switch (answer) {
    case OperatorGate::Answer::kContinue:
      ROS_INFO_STREAM("accuracy_runner: the operator placed the block for " << orientation.name());
      return "";
    case OperatorGate::Answer::kSkip:
      return "skipped by the operator";
    case OperatorGate::Answer::kTimeout:
      return "skipped: no operator answer within " + formatFixedOrDash(prompt_timeout_s_, 0) + " s";
    case OperatorGate::Answer::kStopped:
      stopping_ = true;
      return "";
  }
  return "";
}

void AccuracyRunnerNode::run() {
  const Status status = runTest();
  if (!status) ROS_ERROR_STREAM("accuracy_runner: " << status.error());
  if (exit_when_done_) ros::shutdown();
}

Status AccuracyRunnerNode::runTest() {
  auto config = loadTestConfig(config_dir_, repeats_, orientations_);
  if (!config) return Error{config.error()};
  const bool simulated = static_cast<bool>(truth_.place_block);
  auto setup = prepareJob(jobOptions(config_dir_, out_dir_, config->probe, simulated, roadmap_nodes_));
  if (!setup) return Error{setup.error()};
  if (std::abs(setup->probe.approach_angle_deg - 90.0) > 1e-9) {
    return Error{"the accuracy test probes perpendicularly: probe '" + config->probe + "' approaches at " +
                 formatFixedOrDash(setup->probe.approach_angle_deg, 1) + " deg"};
  }
  auto hardware = RosChamberHardware::connect(nh_, hardware_config_);
  if (!hardware) return Error{"hardware: " + hardware.error()};
  RosChamberHardware& hw = **hardware;
  {
    std::lock_guard<std::mutex> lock(hardware_mutex_);
    hardware_ = &hw;
    if (stopping_) hw.abort();
  }
  ProbeJobHooks hooks;
  hooks.progress = [&](const std::string& text) { setup->job_log->write(text); };
  InProcessMotionPlanner planner(*setup->planner);
  InProcessLeafSegmentation segmentation(*setup->segmenter);
  ProbeJob job(setup->job, setup->probe, *setup->arm, setup->robot.sampling, setup->frames, planner, segmentation, hw,
               *setup->log, hooks);
  AccuracyRoutine routine(*config, setup->job, setup->probe, job);

  AccuracyReport report;
  for (const AccuracyOrientation& orientation : config->orientations) {
    if (stopping_) break;
    OrientationResult result;
    result.orientation = orientation;
    // The operator's turn: on the robot a person places the block; in simulation the simulated operator does.
    if (operator_prompt_) {
      result.error = askOperator(orientation, *config);
      if (stopping_) break;
    }
    std::optional<FaceTruth> face_truth;
    if (result.error.empty() && simulated) {
      auto placed = truth_.place_block(orientation);
      if (placed) {
        face_truth = *placed;
      } else {
        result.error = "block not placed: " + placed.error();
      }
    }
    if (!result.error.empty()) {
      setup->progress("accuracy: " + orientation.name() + ": " + result.error);
      report.orientations.push_back(std::move(result));
      continue;
    }
    for (int k = 0; k < config->repeats && !stopping_; ++k) {
      AccuracyTrial trial = routine.runTrial(
          orientation,
          [&]() -> std::optional<ProbeTruth> {
            if (!truth_.true_probe) return std::nullopt;
            return truth_.true_probe(hw.lastMeasureStamp());
          },
          face_truth);
      setup->progress("accuracy: " + trialLine(orientation, k, trial));
      result.trials.push_back(std::move(trial));
    }
    report.orientations.push_back(std::move(result));
  }
  {
    std::lock_guard<std::mutex> lock(hardware_mutex_);
    hardware_ = nullptr;
  }
  if (stopping_) return Error{"stopped before the test finished; nothing written"};
  summarizeAccuracy(report);
  const std::string table = formatAccuracyTable(report);
  const Json extra = {{"probe", config->probe},
                      {"transport", "ros"},
                      {"scored", simulated},
                      {"calibration", setup->calibration_files.empty() ? "cad" : "files"}};
  if (auto status = writeResults(report, extra, table, out_dir_); !status) return status;
  ROS_INFO_STREAM("accuracy_runner: results in " << out_dir_ << "\n" << table);
  if (figure_) {
    const std::string command = "'" + packageDir() + "/scripts/accuracy_figure' '" + out_dir_ + "'";
    if (std::system(command.c_str()) != 0) ROS_WARN_STREAM("accuracy_runner: " << command << " failed (no figure)");
  }
  return Status::Ok();
}

}  // namespace leaf_probe
