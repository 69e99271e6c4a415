// calibration_routine: ~run_all moves the simulated arm through the three pose sets, records the sessions, solves
// them, and the results are within the figures of the world truth; the calibration files it writes load,
// and the recorded sessions solve offline to the same result.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <string>

#include "leaf_probe/calibration/calibration_session.h"

namespace {

// In $TMPDIR as calibration_routine.test puts it (scripts/test gives each checkout its own).
const std::string kOut = (std::filesystem::temp_directory_path() / "leaf_probe_calibration_routine_itest").string();
constexpr double kStartupTimeoutS = 30.0;

TEST(CalibrationRoutine, RunsAllThreeAgainstTheSimulatedWorld) {
  ros::NodeHandle nh;
  ASSERT_TRUE(ros::service::waitForService("calibration_routine/run_all", ros::Duration(kStartupTimeoutS)));
  std_srvs::Trigger call;
  ASSERT_TRUE(ros::service::call("calibration_routine/run_all", call));
  ASSERT_TRUE(call.response.success) << call.response.message;
  EXPECT_NE(call.response.message.find("profilometer"), std::string::npos) << call.response.message;

  const YAML::Node report = YAML::LoadFile(kOut + "/calibration_report.json");  // JSON is YAML
  EXPECT_LE(report["tcp"]["error_mm"].as<double>(), 0.3);
  EXPECT_LE(report["handeye"]["error_mm"].as<double>(), 2.0);
  EXPECT_LE(report["handeye"]["error_deg"].as<double>(), 0.5);
  EXPECT_LE(report["profilometer"]["error_mm"].as<double>(), 0.3);
  EXPECT_LE(report["profilometer"]["error_deg"].as<double>(), 0.1);
  EXPECT_LE(report["profilometer"]["iterations"].as<int>(), 10);

  auto frames = leaf_probe::applyCalibration(leaf_probe::SensingUnitFrames(), kOut);
  ASSERT_TRUE(frames.ok()) << frames.error();
  auto offline = leaf_probe::solveProfilometerSession(kOut + "/sessions/profilometer");
  ASSERT_TRUE(offline.ok()) << offline.error();
  EXPECT_LT((offline->result.T_flange_scanner.translation() - frames->T_flange_profilometer.translation()).norm(),
            1e-6);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "calibration_routine_itest");
  return RUN_ALL_TESTS();
}
