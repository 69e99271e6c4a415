// The simulated world apart from the pipeline's belief: the world section loads strictly, its defaults are a few
// mm and tenths of a degree off the CAD mounts, the controller's sweep profile is its own, and the chamber reports
// what a driver would (encoder joints, tf from the calibration) while its sensors see from the truth.
#include "leaf_probe/sim/world.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/robot/ur_kinematics.h"
#include "leaf_probe/sim/simulated_chamber.h"

namespace leaf_probe {
namespace {

SensingUnitFrames cadFrames() {
  auto robot = loadRobotConfigFile(packageDir() + "/config/robot.yaml");
  std::ifstream in(robot->urdf_path);
  std::stringstream s;
  s << in.rdbuf();
  return *sensingUnitFromUrdf(s.str());
}

TEST(WorldConfig, ShippedWorldIsAFewMillimetresOffTheCadMounts) {
  auto yaml = loadYamlFile(packageDir() + "/config/sim.yaml");
  ASSERT_TRUE(yaml.ok());
  auto world = loadWorldConfig((*yaml)["world"], "sim.yaml");
  ASSERT_TRUE(world.ok()) << world.error();
  const SensingUnitFrames cad = cadFrames();
  for (const auto& [truth, belief] : {std::make_pair(world->T_flange_kinect, cad.T_flange_kinect),
                                      std::make_pair(world->T_flange_profilometer, cad.T_flange_profilometer)}) {
    EXPECT_GT(translationError(truth, belief), 0.001);
    EXPECT_LT(translationError(truth, belief), 0.01);
    EXPECT_GT(rotationErrorDeg(truth, belief), 0.1);
    EXPECT_LT(rotationErrorDeg(truth, belief), 1.0);
  }
  EXPECT_GT((world->tip_in_flange_m - cad.tip_in_flange_m).norm(), 0.001);
  EXPECT_GT(world->encoder_offset_rad.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT(world->profilometer_start_delay_s, 0.0);
}

TEST(WorldConfig, UnknownKeysAndBadValuesAreErrors) {
  YAML::Node node = YAML::Load("{encoder_noise_rad: 1.0e-5, start_delay: 0.1}");
  auto w = loadWorldConfig(node, "x.yaml");
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.error().find("world.start_delay"), std::string::npos) << w.error();
  node = YAML::Load("{T_flange_kinect: {xyz_m: [0, 0, 0], rpy: [0, 0, 0]}}");
  w = loadWorldConfig(node, "x.yaml");
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.error().find("rpy"), std::string::npos) << w.error();
  node = YAML::Load("{encoder_offset_rad: [0, 0, 0]}");
  ASSERT_FALSE(loadWorldConfig(node, "x.yaml").ok());
  node = YAML::Load("{T_flange_profilometer: {xyz_m: [0.1, 0.0, 0.2], rpy_deg: [0, 0, 90]}}");
  w = loadWorldConfig(node, "x.yaml");
  ASSERT_TRUE(w.ok()) << w.error();
  EXPECT_NEAR(w->T_flange_profilometer.linear()(1, 0), 1.0, 1e-12);
  EXPECT_NEAR(rpyFromRotation(w->T_flange_profilometer.linear()).z(), M_PI / 2, 1e-12);
}

TEST(ControllerProfile, IsItsOwnAndEndsAtTheLength) {
  SweepMotion motion;
  motion.length_m = 0.3;
  motion.speed_mps = 0.1;
  motion.accel_mps2 = 0.5;
  double duration = 0.0;
  controllerDisplacement(motion.length_m, motion.speed_mps, 0.8, 0.04, 0.0, &duration);
  EXPECT_NEAR(duration, 0.3 / 0.1 + 0.1 / 0.8 + 0.04, 1e-9);
  double previous = 0.0, largest_difference = 0.0;
  for (double t = -0.1; t < duration + 0.1; t += 0.001) {
    const double s = controllerDisplacement(motion.length_m, motion.speed_mps, 0.8, 0.04, t);
    EXPECT_GE(s, previous - 1e-12);
    previous = s;
    largest_difference = std::max(largest_difference, std::abs(s - sweepDisplacement(motion, t)));
  }
  EXPECT_NEAR(previous, motion.length_m, 1e-12);
  // What the pipeline assumes (Eq. 1 with its own acceleration) is millimetres off the world.
  EXPECT_GT(largest_difference, 0.001);
}

TEST(SimulatedChamber, ReportsWhatADriverWouldAndSeesFromTheTruth) {
  Scene scene;
  scene.labels.push_back({});
  scene.mesh.addBox({0.6, -0.5, -0.6}, {1.4, 0.5, -0.5}, 0);
  const SensingUnitFrames cad = cadFrames();
  WorldConfig world;  // defaults: offsets, noise, true mounts
  auto robot = loadRobotConfigFile(packageDir() + "/config/robot.yaml");
  ASSERT_TRUE(robot.ok());
  auto chamber =
      SimulatedChamber::create(scene, cad, world, KinectConfig(), ProfilometerConfig(), robot->home_rad, robot->limits);
  ASSERT_TRUE(chamber.ok()) << chamber.error();
  SimulatedChamber& c = **chamber;
  const JointVector reported = c.joints();
  EXPECT_GT((reported - c.trueJoints()).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_NE(reported, c.joints()) << "encoder noise is fresh on every reading";
  auto capture = c.captureDepth();
  ASSERT_TRUE(capture.ok()) << capture.error();
  const Isometry true_camera = c.trueFlange() * world.T_flange_kinect;
  // The pipeline's camera pose from the reported joints and its belief (the CAD mount) is off the truth.
  const Isometry believed_camera = UrKinematics().forward(capture->q) * cad.T_flange_kinect;
  EXPECT_GT(translationError(believed_camera, true_camera), 0.002) << "the CAD mount is not the true one";
  ASSERT_TRUE(c.measure(ProbeSpec(), ReadingRequest()).ok());
  ASSERT_TRUE(c.lastMeasurement().has_value());
  EXPECT_LT((c.lastMeasurement()->tip_m - c.trueFlange() * world.tip_in_flange_m).norm(), 1e-12);
}

}  // namespace
}  // namespace leaf_probe
