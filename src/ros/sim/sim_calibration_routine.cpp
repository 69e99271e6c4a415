#include "leaf_probe/ros/sim/sim_calibration_routine.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/ros/params.h"

namespace leaf_probe {

namespace {

std::string stringParam(ros::NodeHandle& pnh, const std::string& key, const std::string& fallback) {
  const std::string value = pnh.param<std::string>(key, "");
  return value.empty() ? fallback : value;
}

WorldConfig loadWorld(const std::string& sim_file) {
  auto sim = loadYamlFile(sim_file);
  if (!sim) throw std::runtime_error(sim.error());
  auto world = loadWorldConfig((*sim)["world"], sim_file);
  if (!world) throw std::runtime_error(world.error());
  return *world;
}

}  // namespace

SimCalibrationRoutineNode::SimCalibrationRoutineNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  const std::string mode = stringParam(pnh, "mode", "simulated_world");
  if (mode == "driver") {
    std::optional<CalibrationTruth> truth;
    const std::string truth_file = stringParam(pnh, "world_truth", "");
    if (!truth_file.empty()) {
      const WorldConfig world = loadWorld(truth_file);
      truth = CalibrationTruth{world.tip_in_flange_m, world.T_flange_kinect, world.T_flange_profilometer,
                               world.profilometer_start_delay_s};
    }
    driver_ = std::make_unique<CalibrationRoutineNode>(nh, pnh, truth);
    return;
  }
  if (mode != "simulated_world") {
    throw std::runtime_error(pnh.getNamespace() + "/mode must be 'simulated_world' or 'driver', got '" + mode + "'");
  }
  if (!pnh.getParam("out_dir", out_dir_) || out_dir_.empty()) {
    throw std::runtime_error(pnh.getNamespace() + "/out_dir is required (where sessions and results go)");
  }
  RobotConfig robot;
  auto arm = CollisionModelArm::fromRobotConfigFile(configFilePath(pnh, "robot", "robot.yaml"), &robot);
  if (!arm) throw std::runtime_error(arm.error());
  arm_ = std::move(*arm);
  const std::string sim_file = configFilePath(pnh, "config", "sim.yaml");
  auto sim = loadYamlFile(sim_file);
  if (!sim) throw std::runtime_error(sim.error());
  auto kinect = loadKinectConfig((*sim)["kinect"], sim_file);
  if (!kinect) throw std::runtime_error(kinect.error());
  auto profilometer = loadProfilometerConfig((*sim)["profilometer"], sim_file);
  if (!profilometer) throw std::runtime_error(profilometer.error());
  setup_.world = loadWorld(sim_file);
  std::ifstream urdf_file(robot.urdf_path);
  std::stringstream urdf;
  urdf << urdf_file.rdbuf();
  auto cad = sensingUnitFromUrdf(urdf.str());
  if (!cad) throw std::runtime_error(robot.urdf_path + ": " + cad.error());
  setup_.cad = *cad;
  setup_.kinect = *kinect;
  setup_.profilometer = *profilometer;
  setup_.start = robot.home_rad;
  setup_.limits = robot.limits;
  setup_.progress = [](const std::string& s) { ROS_INFO_STREAM("calibration_routine: " << s); };
  setup_.arm = arm_.get();
  run_all_ = pnh.advertiseService("run_all", &SimCalibrationRoutineNode::runAll, this);
}

bool SimCalibrationRoutineNode::runAll(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  auto report = runSimulatedCalibration(setup_, config_, out_dir_);
  res.success = report.ok();
  res.message = report ? report->table : report.error();
  if (report) {
    ROS_INFO_STREAM("calibration_routine: results in " << out_dir_ << "\n" << report->table);
  } else {
    ROS_ERROR_STREAM("calibration_routine: " << report.error());
  }
  return true;
}

}  // namespace leaf_probe
