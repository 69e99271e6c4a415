// The accuracy test through the node suite: accuracy_runner asks the operator before each orientation (the prompt
// on ~prompt, answered here with ~continue or ~skip), sim_world places the block at each probed orientation, the
// runner scans and probes it over ur_driver, kinect_mapper and sweep_assembler and writes accuracy.json, scored by
// the simulated world (sim_auditor's true probe pose, place_block's true face).
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

namespace {

namespace fs = std::filesystem;
constexpr double kTimeoutS = 540.0;  // wall: roadmap load, the arm's moves in real time, two scans
// In process (scripts/accuracy) a face is probed within about 0.2 mm and 0.01 deg (docs/probing.md). The ROS path
// adds the driver's measured poses and real transport delays; 1.0 mm / 0.5 deg still fails for a probe scored
// against another orientation's block (30 deg and centimetres off) or for a missing stand-off, not for noise.
constexpr double kMaxPositionErrorMm = 1.0;
constexpr double kMaxAngleErrorDeg = 0.5;
// The operator's placement error (accuracy.yaml placement: 0.5 deg sigma): the true normals lie this close to the
// nominal ones, so the two probed blocks differ by the 30 deg between their orientations.
constexpr double kMaxPlacementDeg = 3.0;

double angleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

Eigen::Vector3d vec(const YAML::Node& n) { return {n[0].as<double>(), n[1].as<double>(), n[2].as<double>()}; }

class Prompts {
 public:
  void onPrompt(const std_msgs::String& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    latest_ = msg.data;
    if (!msg.data.empty()) seen_.push_back(msg.data);
  }
  std::string latest() {
    std::lock_guard<std::mutex> lock(mutex_);
    return latest_;
  }
  std::vector<std::string> seen() {
    std::lock_guard<std::mutex> lock(mutex_);
    return seen_;
  }

 private:
  std::mutex mutex_;
  std::string latest_;
  std::vector<std::string> seen_;
};

TEST(AccuracyLaunch, EachOrientationScoredAgainstItsOwnBlockAfterTheOperatorsAnswer) {
  ros::NodeHandle nh, pnh("~");
  std::string out_dir, skip;
  ASSERT_TRUE(pnh.getParam("out_dir", out_dir));
  pnh.param<std::string>("skip", skip, "");
  Prompts prompts;
  ros::Subscriber sub = nh.subscribe("/accuracy_runner/prompt", 10, &Prompts::onPrompt, &prompts);
  const fs::path json_path = fs::path(out_dir) / "accuracy.json";
  // accuracy_runner writes accuracy.json once, after the test, in one rename; the folder is new per run.
  std::set<std::string> answered;
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(kTimeoutS);
  while (!fs::exists(json_path) && ros::WallTime::now() < deadline && ros::ok()) {
    const std::string prompt = prompts.latest();
    if (!prompt.empty() && !answered.count(prompt)) {
      // "orientation y+30: place the block ..."
      const std::string name = prompt.substr(12, prompt.find(':') - 12);
      std_srvs::Trigger srv;
      const std::string service = name == skip ? "/accuracy_runner/skip" : "/accuracy_runner/continue";
      ASSERT_TRUE(ros::service::call(service, srv)) << service;
      EXPECT_TRUE(srv.response.success) << srv.response.message;
      EXPECT_NE(srv.response.message.find(name), std::string::npos) << srv.response.message;
      answered.insert(prompt);
    }
    ros::WallDuration(0.2).sleep();
  }
  ASSERT_TRUE(fs::exists(json_path)) << "accuracy_runner wrote no " << json_path;
  // Every orientation was asked for, with the instruction and the services to answer.
  const std::vector<std::string> seen = prompts.seen();
  ASSERT_EQ(seen.size(), 3u);
  EXPECT_NE(seen[0].find("orientation x0: place the block"), std::string::npos) << seen[0];
  EXPECT_NE(seen[2].find("rotated about base y by +30 deg"), std::string::npos) << seen[2];
  EXPECT_NE(seen[2].find("rosservice call /accuracy_runner/continue"), std::string::npos) << seen[2];
  // Nothing waits any more: an answer is refused.
  std_srvs::Trigger late;
  ASSERT_TRUE(ros::service::call("/accuracy_runner/continue", late));
  EXPECT_FALSE(late.response.success);

  YAML::Node json = YAML::LoadFile(json_path.string());  // JSON is YAML
  ASSERT_TRUE(json["orientations"].IsSequence());
  ASSERT_EQ(json["orientations"].size(), 3u);
  std::map<std::string, Eigen::Vector3d> true_normal;
  for (const YAML::Node& o : json["orientations"]) {
    const std::string name = o["axis"].as<std::string>() + (o["angle_deg"].as<double>() > 0 ? "+" : "") +
                             std::to_string(std::lround(o["angle_deg"].as<double>()));
    SCOPED_TRACE(name);
    if (name == skip) {
      EXPECT_EQ(o["repeats"].as<int>(), 0);
      EXPECT_EQ(o["probed"].as<int>(), 0);
      EXPECT_TRUE(o["position_error_mm"]["mean"].IsNull());
      EXPECT_EQ(o["error"].as<std::string>(), "skipped by the operator");
      continue;
    }
    EXPECT_EQ(o["repeats"].as<int>(), 1);
    ASSERT_TRUE(o["position_error_mm"]["mean"]) << "no position error: the probe was not scored";
    ASSERT_TRUE(o["position_error_mm"]["ci95"]);
    ASSERT_TRUE(o["angle_error_deg"]["ci95"]);
    ASSERT_FALSE(o["position_error_mm"]["mean"].IsNull()) << "not scored: " << o["error"];
    const double position_mm = o["position_error_mm"]["mean"].as<double>();
    const double angle_deg = o["angle_error_deg"]["mean"].as<double>();
    EXPECT_GE(position_mm, 0.0);
    EXPECT_LT(position_mm, kMaxPositionErrorMm);
    EXPECT_GE(angle_deg, 0.0);
    EXPECT_LT(angle_deg, kMaxAngleErrorDeg);
    const YAML::Node trial = o["trials"][0];
    ASSERT_TRUE(trial["true_face_normal"].IsSequence());
    true_normal[name] = vec(trial["true_face_normal"]);
    std::cout << "accuracy through the node suite, " << name << ": " << position_mm << " mm, " << angle_deg
              << " deg (face estimate " << trial["face_centroid_error_mm"].as<double>() << " mm, "
              << trial["face_normal_error_deg"].as<double>() << " deg off the true face)\n";
  }
  // Each orientation had its own block: the true faces are the nominal ones up to the placement error, 30 deg apart.
  ASSERT_EQ(true_normal.size(), 2u);
  const double s30 = std::sin(30.0 * M_PI / 180.0), c30 = std::cos(30.0 * M_PI / 180.0);
  EXPECT_LT(angleDeg(true_normal["x0"], Eigen::Vector3d::UnitZ()), kMaxPlacementDeg);
  EXPECT_LT(angleDeg(true_normal["y+30"], Eigen::Vector3d(s30, 0.0, c30)), kMaxPlacementDeg);
  EXPECT_NEAR(angleDeg(true_normal["x0"], true_normal["y+30"]), 30.0, kMaxPlacementDeg);
  ASSERT_TRUE(json["overall"]["position_error_mm"]);
  EXPECT_EQ(json["transport"].as<std::string>(), "ros");
  EXPECT_TRUE(json["scored"].as<bool>());
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "accuracy_launch_itest");
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
