#include "leaf_probe/ros/calibration_routine_node.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/ros/params.h"

namespace leaf_probe {

CalibrationRoutineNode::CalibrationRoutineNode(ros::NodeHandle& /*nh*/, ros::NodeHandle& pnh) {
  if (!pnh.getParam("out_dir", out_dir_) || out_dir_.empty()) {
    throw std::runtime_error(pnh.getNamespace() + "/out_dir is required (where sessions and results go)");
  }
  auto robot = loadRobotConfigFile(configFilePath(pnh, "robot", "robot.yaml"));
  if (!robot) throw std::runtime_error(robot.error());
  std::ifstream in(robot->urdf_path);
  std::stringstream urdf;
  urdf << in.rdbuf();
  auto cad = sensingUnitFromUrdf(urdf.str());
  if (!cad) throw std::runtime_error(robot->urdf_path + ": " + cad.error());
  const std::string sim_file = configFilePath(pnh, "config", "sim.yaml");
  auto sim = loadYamlFile(sim_file);
  if (!sim) throw std::runtime_error(sim.error());
  auto world = loadWorldConfig((*sim)["world"], sim_file);
  if (!world) throw std::runtime_error(world.error());
  auto kinect = loadKinectConfig((*sim)["kinect"], sim_file);
  if (!kinect) throw std::runtime_error(kinect.error());
  auto profilometer = loadProfilometerConfig((*sim)["profilometer"], sim_file);
  if (!profilometer) throw std::runtime_error(profilometer.error());
  setup_.world = *world;
  setup_.cad = *cad;
  setup_.kinect = *kinect;
  setup_.profilometer = *profilometer;
  setup_.start = robot->home_rad;
  setup_.limits = robot->limits;
  setup_.progress = [](const std::string& s) { ROS_INFO_STREAM("calibration_routine: " << s); };
  run_all_ = pnh.advertiseService("run_all", &CalibrationRoutineNode::runAll, this);
}

bool CalibrationRoutineNode::runAll(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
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
