// sim_kinect and sim_profilometer with ~pose_source truth: they render from the fake controller's true joint states
// and the world's true mounts (config/sim.yaml, section world), not from tf: the depth image is the noise-free view
// from the true camera plus the world's depth bias, stamped with a true joint state's time; profiles arrive
// without any tf at all.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/robot/ur_kinematics.h"
#include "leaf_probe/sim/kinect_model.h"
#include "leaf_probe/sim/scene.h"
#include "leaf_probe/sim/world.h"
#include "spin_until.h"

namespace {

using namespace leaf_probe;
constexpr double kStartupTimeoutS = 30.0;

TEST(SimSensorsTruth, RenderFromTheTrueJointsAndMounts) {
  ros::NodeHandle nh;
  std::vector<sensor_msgs::JointState> states;
  sensor_msgs::Image image;
  int images = 0, profiles = 0;
  auto js = nh.subscribe<sensor_msgs::JointState>(
      "fake_ur_controller/joint_states", 100, [&](const sensor_msgs::JointStateConstPtr& m) { states.push_back(*m); });
  auto img =
      nh.subscribe<sensor_msgs::Image>("kinect2/sd/image_depth_rect", 2, [&](const sensor_msgs::ImageConstPtr& m) {
        image = *m;
        ++images;
      });
  auto prof = nh.subscribe<sensor_msgs::PointCloud2>("profiles", 100,
                                                     [&](const sensor_msgs::PointCloud2ConstPtr&) { ++profiles; });
  ASSERT_TRUE(spinUntil([&] { return images >= 2 && profiles >= 10; }, kStartupTimeoutS))
      << images << " images, " << profiles << " profiles: the sensors do not render from the true joint states";
  ASSERT_FALSE(states.empty());
  // The arm stands still at its initial joints: the frame is the view from there.
  JointVector q;
  for (int j = 0; j < kNumJoints; ++j) q(j) = states.back().position[j];
  bool stamped_by_a_joint_state = false;
  for (const auto& s : states) stamped_by_a_joint_state |= s.header.stamp == image.header.stamp;
  EXPECT_TRUE(stamped_by_a_joint_state);

  auto yaml = loadYamlFile(packageDir() + "/config/sim.yaml");
  ASSERT_TRUE(yaml.ok());
  auto world = loadWorldConfig((*yaml)["world"], "sim.yaml");
  auto kinect_config = loadKinectConfig((*yaml)["kinect"], "sim.yaml");
  ASSERT_TRUE(world.ok() && kinect_config.ok());
  auto scene_config = loadSceneFile(sceneFilePath("soybean_trifoliate"));
  ASSERT_TRUE(scene_config.ok());
  auto scene = buildScene(*scene_config);
  ASSERT_TRUE(scene.ok());
  auto caster = RayCaster::create(scene->mesh);
  ASSERT_TRUE(caster.ok());
  KinectModel model(*kinect_config, **caster);
  cv::Mat truth_m;
  model.renderTrue(UrKinematics().forward(q) * world->T_flange_kinect, truth_m);
  std::vector<double> differences;
  for (int v = 0; v < truth_m.rows; ++v) {
    for (int u = 0; u < truth_m.cols; ++u) {
      uint16_t mm = 0;
      std::memcpy(&mm, &image.data[v * image.step + u * 2], 2);
      const float z = truth_m.at<float>(v, u);
      if (mm > 0 && z > 0.0f) differences.push_back(mm * 1e-3 - z);
    }
  }
  ASSERT_GT(differences.size(), 10000u) << "the camera sees too little of the chamber from the initial joints";
  std::nth_element(differences.begin(), differences.begin() + differences.size() / 2, differences.end());
  // Noise is zero-mean: what remains is the world's depth bias.
  EXPECT_NEAR(differences[differences.size() / 2], world->kinect_depth_bias_m, 0.001);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "sim_sensors_truth_itest");
  return RUN_ALL_TESTS();
}
