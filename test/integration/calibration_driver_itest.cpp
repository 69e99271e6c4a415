// calibration_routine ~mode driver through ur_driver against the fake controller and the simulated sensors: the
// profilometer, hand-eye and TCP routines run end to end (collision-checked moves, sensor data from the topics),
// their results are within the figures of the world truth, the files are installed and load, and the
// recorded session re-solves offline to the installed mount.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "leaf_probe/calibration/calibration_session.h"
#include "leaf_probe/calibration/guided_routine.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/sim/calibration_routines.h"

namespace leaf_probe {
namespace {

// In $TMPDIR as calibration_driver.test puts them (scripts/test gives each checkout its own).
const std::string kOut = (std::filesystem::temp_directory_path() / "leaf_probe_calibration_driver_itest").string();
const std::string kTaught =
    (std::filesystem::temp_directory_path() / "leaf_probe_calibration_driver_itest_taught.yaml").string();
constexpr double kStartupTimeoutS = 60.0;

std_srvs::Trigger::Response call(const std::string& service) {
  EXPECT_TRUE(ros::service::waitForService(service, ros::Duration(kStartupTimeoutS))) << service;
  std_srvs::Trigger srv;
  EXPECT_TRUE(ros::service::call(service, srv)) << service;
  return srv.response;
}

YAML::Node report() { return YAML::LoadFile(kOut + "/calibration_report.json"); }  // JSON is YAML

TEST(CalibrationDriver, ProfilometerThroughTheDriver) {
  const auto res = call("calibration_routine/run_profilometer");
  ASSERT_TRUE(res.success) << res.message;
  const YAML::Node r = report()["profilometer"];
  EXPECT_LE(r["error_mm"].as<double>(), 0.3);
  EXPECT_LE(r["error_deg"].as<double>(), 0.1);
  EXPECT_LE(r["iterations"].as<int>(), 10);
  EXPECT_EQ(r["planes"].as<int>(), 5);
  EXPECT_TRUE(r["installed"].as<bool>());
  auto installed = loadMountCalibration(kOut + "/calibration/profilometer.yaml", "profilometer");
  ASSERT_TRUE(installed.ok()) << installed.error();
  auto offline = solveProfilometerSession(kOut + "/sessions/profilometer");
  ASSERT_TRUE(offline.ok()) << offline.error();
  EXPECT_LT((offline->result.T_flange_scanner.translation() - installed->T_parent_child.translation()).norm(), 1e-6);
}

TEST(CalibrationDriver, HandEyeThroughTheDriver) {
  const auto res = call("calibration_routine/run_handeye");
  ASSERT_TRUE(res.success) << res.message;
  const YAML::Node r = report()["handeye"];
  EXPECT_GE(r["poses"].as<int>(), 6);
  EXPECT_LE(r["error_mm"].as<double>(), 2.0);
  EXPECT_LE(r["error_deg"].as<double>(), 0.5);
  EXPECT_LT(r["error_mm"].as<double>(), r["cad_error_mm"].as<double>());
  EXPECT_TRUE(loadMountCalibration(kOut + "/calibration/kinect_handeye.yaml", "kinect_handeye").ok());
}

TEST(CalibrationDriver, TcpFromTaughtPosesThroughTheDriver) {
  // The operator's teaching, simulated: the true tip on the fixture's point (the fake controller reports true joints).
  CalibrationRoutineSetup setup;
  RobotConfig robot;
  auto arm = CollisionModelArm::fromRobotConfigFile(packageDir() + "/config/robot.yaml", &robot);
  ASSERT_TRUE(arm.ok()) << arm.error();
  auto sim = loadYamlFile(packageDir() + "/config/sim.yaml");
  ASSERT_TRUE(sim.ok());
  auto world = loadWorldConfig((*sim)["world"], "sim.yaml");
  ASSERT_TRUE(world.ok()) << world.error();
  auto file = loadCalibrationRoutineFile(packageDir() + "/config/calibration_routine.yaml");
  ASSERT_TRUE(file.ok()) << file.error();
  setup.world = *world;
  setup.start = robot.home_rad;
  setup.limits = robot.limits;
  setup.arm = arm->get();
  auto taught = teachTcpJoints(setup, *file->fixture.tcp_point_m, 6, 7);
  ASSERT_TRUE(taught.ok()) << taught.error();
  ASSERT_TRUE(writeTaughtJoints(kTaught, *taught).ok());
  const auto res = call("calibration_routine/run_tcp");
  ASSERT_TRUE(res.success) << res.message;
  const YAML::Node r = report()["tcp"];
  EXPECT_LE(r["error_mm"].as<double>(), 0.3);
  EXPECT_TRUE(loadTcpCalibration(kOut + "/calibration/tcp.yaml").ok());
}

}  // namespace
}  // namespace leaf_probe

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "calibration_driver_itest");
  std::filesystem::remove_all(leaf_probe::kOut);
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
