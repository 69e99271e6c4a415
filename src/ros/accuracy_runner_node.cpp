#include "leaf_probe/ros/accuracy_runner_node.h"

#include <leaf_probe/ScoreProbe.h>
#include <ros/package.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/probing/job_setup.h"
#include "leaf_probe/probing/leaf_segmentation_provider.h"
#include "leaf_probe/probing/motion_planner.h"
#include "leaf_probe/sim/scene.h"

namespace leaf_probe {

namespace {

constexpr double kDegToRad = M_PI / 180.0;

std::string fmt(double v, int precision) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(precision);
  os << v;
  return os.str();
}

}  // namespace

Result<FaceTruth> faceTruthFromScene(const std::string& scene_file, const std::string& block) {
  auto scene = loadSceneFile(scene_file);
  if (!scene) return Error{scene.error()};
  const BlockConfig* found = nullptr;
  for (const BlockConfig& b : scene->blocks) {
    if (block.empty() ? scene->blocks.size() == 1 : b.name == block) found = &b;
  }
  if (!found) {
    return Error{scene_file + ": " +
                 (block.empty() ? std::string("expected exactly one block") : "no block named '" + block + "'")};
  }
  // As buildScene turns the block: rpy about fixed axes, R = Rz * Ry * Rx.
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(found->rpy_deg.z() * kDegToRad, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(found->rpy_deg.y() * kDegToRad, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(found->rpy_deg.x() * kDegToRad, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  FaceTruth truth;
  truth.normal = R.col(2);
  truth.centroid_m = found->centre_m + 0.5 * found->size_m.z() * truth.normal;
  return truth;
}

AccuracyRunnerNode::AccuracyRunnerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) : nh_(nh) {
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
  score_service_ = pnh.param<std::string>("score_service", "");
  truth_scene_ = pnh.param<std::string>("truth_scene", "");
  if (score_service_.empty() != truth_scene_.empty()) {
    throw std::invalid_argument("~score_service and ~truth_scene go together (simulation) or are both unset (robot)");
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

void AccuracyRunnerNode::run() {
  const Status status = runTest();
  if (!status) ROS_ERROR_STREAM("accuracy_runner: " << status.error());
  if (exit_when_done_) ros::shutdown();
}

std::optional<ProbeTruth> AccuracyRunnerNode::trueProbe(const ros::Time& stamp) {
  if (score_service_.empty()) return std::nullopt;
  leaf_probe::ScoreProbe srv;
  srv.request.stamp = stamp;
  if (!ros::service::call(nh_.resolveName(score_service_), srv) || !srv.response.tip_known) {
    ROS_WARN_STREAM("accuracy_runner: no true probe pose from " << nh_.resolveName(score_service_) << ": "
                                                                << srv.response.message);
    return std::nullopt;
  }
  ProbeTruth truth;
  truth.tip_m = Eigen::Vector3d(srv.response.true_tip_m.x, srv.response.true_tip_m.y, srv.response.true_tip_m.z);
  truth.axis = Eigen::Vector3d(srv.response.true_axis.x, srv.response.true_axis.y, srv.response.true_axis.z);
  return truth;
}

Status AccuracyRunnerNode::runTest() {
  const std::string file = config_dir_ + "/accuracy.yaml";
  auto yaml = loadYamlFile(file);
  if (!yaml) return Error{yaml.error()};
  auto config = loadAccuracyTestConfig((*yaml)["accuracy"], file);
  if (!config) return Error{config.error()};
  if (repeats_ > 0) config->repeats = repeats_;
  if (!orientations_.empty()) config->orientations = orientations_;
  std::optional<FaceTruth> face_truth;
  if (!truth_scene_.empty()) {
    auto truth = faceTruthFromScene(truth_scene_);
    if (!truth) return Error{"~truth_scene: " + truth.error()};
    face_truth = *truth;
  }

  JobSetupOptions options;
  options.config_dir = config_dir_;
  options.out = out_dir_;
  options.probe = config->probe;
  options.world = truth_scene_.empty() ? "robot (accuracy block)" : "accuracy block (simulated, node suite)";
  if (roadmap_nodes_ > 0) options.roadmap_nodes = roadmap_nodes_;
  options.report = false;
  options.progress = [](const std::string& text) { ROS_INFO_STREAM("accuracy_runner: " << text); };
  auto setup = prepareJob(options);
  if (!setup) return Error{setup.error()};
  if (std::abs(setup->probe.approach_angle_deg - 90.0) > 1e-9) {
    return Error{"the accuracy test probes perpendicularly: probe '" + config->probe + "' approaches at " +
                 fmt(setup->probe.approach_angle_deg, 1) + " deg"};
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
    OrientationResult result;
    result.orientation = orientation;
    if (!truth_scene_.empty() && config->orientations.size() > 1) {
      // The simulated block stands still: one truth scene holds one orientation.
      ROS_WARN_STREAM("accuracy_runner: " << orientation.name() << " is scored against the one block of "
                                          << truth_scene_);
    }
    for (int k = 0; k < config->repeats && !stopping_; ++k) {
      AccuracyTrial trial = routine.runTrial(
          orientation, [&]() { return trueProbe(hw.lastMeasureStamp()); }, face_truth);
      std::string line = orientation.name() + " repeat " + std::to_string(k + 1) + ": ";
      if (trial.ok() && trial.errors) {
        line += fmt(trial.errors->position_m * 1e3, 3) + " mm, " + fmt(trial.errors->angle_deg, 3) + " deg (" +
                std::to_string(trial.face.inliers) + " face points, " + fmt(trial.seconds, 1) + " s)";
      } else {
        line += trial.ok() ? "probed, not scored" : "FAILED: " + trial.error;
      }
      setup->progress("accuracy: " + line);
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
  const std::string extra =
      "\"probe\": \"" + config->probe + "\", \"transport\": \"ros\", \"scored\": " + (face_truth ? "true" : "false") +
      ", \"calibration\": \"" + (setup->calibration_files.empty() ? std::string("cad") : std::string("files")) + "\"";
  // Written aside and renamed: whoever waits for accuracy.json never reads half of it.
  const std::string json_path = out_dir_ + "/accuracy.json";
  {
    std::ofstream json(json_path + ".partial");
    json << accuracyJson(report, extra);
    if (!json) return Error{json_path + ": cannot write"};
  }
  std::error_code renamed;
  std::filesystem::rename(json_path + ".partial", json_path, renamed);
  if (renamed) return Error{json_path + ": " + renamed.message()};
  std::ofstream(out_dir_ + "/accuracy.txt") << table;
  ROS_INFO_STREAM("accuracy_runner: results in " << out_dir_ << "\n" << table);
  if (figure_) {
    const std::string command = "'" + packageDir() + "/scripts/accuracy_figure' '" + out_dir_ + "'";
    if (std::system(command.c_str()) != 0) ROS_WARN_STREAM("accuracy_runner: " << command << " failed (no figure)");
  }
  return Status::Ok();
}

}  // namespace leaf_probe
