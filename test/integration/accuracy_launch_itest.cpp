// The accuracy test through the node suite: accuracy_runner scans and probes the simulated block over ur_driver,
// kinect_mapper and sweep_assembler and writes accuracy.json, scored by the simulated world (sim_auditor's true
// probe pose, the scene's true face).
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace {

namespace fs = std::filesystem;
constexpr double kTimeoutS = 540.0;  // wall: roadmap load, the arm's moves at time scale 6, the scan
// In process (scripts/accuracy) the levelled face is probed within about 0.2 mm and 0.2 deg (docs/probing.md). The
// ROS path adds the driver's measured poses and real transport delays; 1.0 mm / 0.5 deg still fails for a probe
// scored against the pipeline's belief of a face placed 2.4 mm off (or for a missing stand-off), not for noise.
constexpr double kMaxPositionErrorMm = 1.0;
constexpr double kMaxAngleErrorDeg = 0.5;

TEST(AccuracyLaunch, WritesTheScoredAccuracyJson) {
  ros::NodeHandle pnh("~");
  std::string out_dir;
  ASSERT_TRUE(pnh.getParam("out_dir", out_dir));
  const fs::path json_path = fs::path(out_dir) / "accuracy.json";
  // accuracy_runner writes accuracy.json once, after the test, in one rename; the folder is new per run.
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(kTimeoutS);
  while (!fs::exists(json_path) && ros::WallTime::now() < deadline && ros::ok()) ros::WallDuration(0.5).sleep();
  ASSERT_TRUE(fs::exists(json_path)) << "accuracy_runner wrote no " << json_path;
  YAML::Node json = YAML::LoadFile(json_path.string());  // JSON is YAML
  ASSERT_TRUE(json["orientations"].IsSequence());
  ASSERT_EQ(json["orientations"].size(), 1u);
  const YAML::Node o = json["orientations"][0];
  EXPECT_EQ(o["axis"].as<std::string>(), "x");
  EXPECT_DOUBLE_EQ(o["angle_deg"].as<double>(), 0.0);
  EXPECT_EQ(o["repeats"].as<int>(), 1);
  ASSERT_TRUE(o["position_error_mm"]["mean"]) << "no position error: the probe was not scored";
  ASSERT_TRUE(o["position_error_mm"]["ci95"]);
  ASSERT_TRUE(o["angle_error_deg"]["mean"]);
  ASSERT_TRUE(o["angle_error_deg"]["ci95"]);
  ASSERT_FALSE(o["position_error_mm"]["mean"].IsNull()) << "not scored: " << o["error"];
  const double position_mm = o["position_error_mm"]["mean"].as<double>();
  const double angle_deg = o["angle_error_deg"]["mean"].as<double>();
  EXPECT_GE(position_mm, 0.0);
  EXPECT_LT(position_mm, kMaxPositionErrorMm);
  EXPECT_GE(angle_deg, 0.0);
  EXPECT_LT(angle_deg, kMaxAngleErrorDeg);
  ASSERT_TRUE(json["overall"]["position_error_mm"]);
  ASSERT_TRUE(json["overall"]["angle_error_deg"]);
  EXPECT_EQ(json["transport"].as<std::string>(), "ros");
  EXPECT_TRUE(json["scored"].as<bool>());
  std::cout << "accuracy through the node suite (x0, 1 repeat): " << position_mm << " mm, " << angle_deg << " deg\n";
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "accuracy_launch_itest");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
