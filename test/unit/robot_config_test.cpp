#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/common/package_paths.h"

#include <gtest/gtest.h>

#include "leaf_probe/robot/collision_model.h"

namespace leaf_probe {
namespace {

const std::string kRobotYaml = packageDir() + "/config/robot.yaml";

TEST(RobotConfig, ShippedFileLoadsAndIsConsistentWithTheUrdf) {
  auto config = loadRobotConfigFile(kRobotYaml);
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_NE(config->urdf_path.find("config/urdf/ur10_leaf_probe.urdf"), std::string::npos);
  auto model = CollisionModel::fromUrdfFile(config->urdf_path);
  ASSERT_TRUE(model.ok()) << model.error();
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_GE(config->limits.lower[j], model->limits().lower[j] - 1e-6);
    EXPECT_LE(config->limits.upper[j], model->limits().upper[j] + 1e-6);
    EXPECT_LT(config->sampling.upper[j] - config->sampling.lower[j], M_PI);
  }
  EXPECT_NEAR(config->sampling.upper[5] - config->sampling.lower[5], M_PI / 4, 1e-5);
  EXPECT_TRUE(config->sampling.contains(config->home_rad));
  EXPECT_FALSE(model->inSelfCollision(config->home_rad));
}

std::string validYaml() {
  return "robot:\n"
         "  urdf: /abs/robot.urdf\n"
         "  sampling_lower_rad: [1.9, -2.3, 0.2, -3.7, -2.6, -0.3]\n"
         "  sampling_upper_rad: [4.0, 0.0, 2.7, -0.8, -0.4, 0.3]\n"
         "  home_rad: [3.14, -2.0, 1.9, -1.47, -1.57, 0.0]\n";
}

TEST(RobotConfig, StrictLoaderRejectsBadValues) {
  auto ok = loadRobotConfig(YAML::Load(validYaml()), "robot.yaml");
  ASSERT_TRUE(ok.ok()) << ok.error();
  EXPECT_EQ(ok->urdf_path, "/abs/robot.urdf");

  auto typo = loadRobotConfig(YAML::Load(validYaml() + "  hom_rad: [0, 0, 0, 0, 0, 0]\n"), "robot.yaml");
  ASSERT_FALSE(typo.ok());
  EXPECT_NE(typo.error().find("robot.hom_rad"), std::string::npos) << typo.error();

  std::string wide_last = validYaml();
  wide_last.replace(wide_last.find("-0.3]"), 5, "-0.6]");
  auto last = loadRobotConfig(YAML::Load(wide_last), "robot.yaml");
  ASSERT_FALSE(last.ok());
  EXPECT_NE(last.error().find("joint 6"), std::string::npos) << last.error();

  auto short_list = loadRobotConfig(YAML::Load("robot:\n  home_rad: [0, 0]\n"), "robot.yaml");
  ASSERT_FALSE(short_list.ok());
  EXPECT_NE(short_list.error().find("home_rad"), std::string::npos) << short_list.error();

  auto nan = loadRobotConfig(YAML::Load("robot:\n  home_rad: [0, .nan, 0, 0, 0, 0]\n"), "robot.yaml");
  EXPECT_FALSE(nan.ok());

  auto out_of_limits = loadRobotConfig(
      YAML::Load(validYaml() + "  joint_lower_rad: [-1, -1, -1, -1, -1, -1]\n  joint_upper_rad: [1, 1, 1, 1, 1, 1]\n"),
      "robot.yaml");
  EXPECT_FALSE(out_of_limits.ok());
}

TEST(RobotConfig, RelativeUrdfIsResolvedAgainstTheYamlDirectory) {
  auto config = loadRobotConfig(YAML::Load("robot:\n  urdf: urdf/x.urdf\n  sampling_lower_rad: [0, 0, 0, 0, 0, 0]\n"
                                           "  sampling_upper_rad: [1, 1, 1, 1, 1, 0.5]\n"),
                                "/some/dir/robot.yaml");
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->urdf_path, "/some/dir/urdf/x.urdf");
}

}  // namespace
}  // namespace leaf_probe
