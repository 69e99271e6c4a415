// The three guided calibration routines against a simulated world whose mounts, encoders and timing differ from the
// CAD values (not the shipped world): every session solves to within the figures of the issue of the truth.
#include "leaf_probe/sim/calibration_routines.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/robot/robot_config.h"

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;

class CalibrationRoutinesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = (fs::temp_directory_path() / "leaf_probe_calibration_routines_test").string();
    fs::remove_all(dir_);
    auto robot = loadRobotConfigFile(packageDir() + "/config/robot.yaml");
    ASSERT_TRUE(robot.ok()) << robot.error();
    std::ifstream in(robot->urdf_path);
    std::stringstream urdf;
    urdf << in.rdbuf();
    auto cad = sensingUnitFromUrdf(urdf.str());
    ASSERT_TRUE(cad.ok()) << cad.error();
    setup_.cad = *cad;
    setup_.start = robot->home_rad;
    setup_.limits = robot->limits;
    // A world unlike the shipped one: other offsets, directions and error sources.
    WorldConfig& w = setup_.world;
    w.tip_in_flange_m = cad->tip_in_flange_m + Eigen::Vector3d(-0.0021, 0.0013, -0.0034);
    w.T_flange_kinect =
        cad->T_flange_kinect * poseFromXyzRpy({0.0035, -0.0026, -0.0018}, {-0.6 * kDeg, 0.3 * kDeg, -0.4 * kDeg});
    w.T_flange_profilometer =
        cad->T_flange_profilometer * poseFromXyzRpy({-0.0024, 0.0031, 0.0027}, {0.35 * kDeg, 0.4 * kDeg, 0.5 * kDeg});
    w.encoder_offset_rad << -4e-5, 5e-5, -3e-5, 6e-5, -5e-5, 4e-5;
    w.encoder_noise_rad = 2e-5;
    w.profilometer_start_delay_s = -0.0065;  // the lines stamped late (the shipped world: 4 ms early)
    w.profilometer_jitter_s = 0.0003;
    w.seed = 19;
    config_.seed = 11;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string dir_;
  static CalibrationRoutineSetup setup_;
  static CalibrationRoutineConfig config_;
};
std::string CalibrationRoutinesTest::dir_;
CalibrationRoutineSetup CalibrationRoutinesTest::setup_;
CalibrationRoutineConfig CalibrationRoutinesTest::config_;

TEST_F(CalibrationRoutinesTest, TcpWithinATenthOfAMillimetreOrSo) {
  ASSERT_TRUE(runTcpRoutine(setup_, config_, dir_ + "/tcp").ok());
  auto s = solveTcpSession(dir_ + "/tcp");
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_LE((s->result.tip_in_flange_m - setup_.world.tip_in_flange_m).norm(), 0.0003);
  EXPECT_EQ(s->result.num_poses, config_.tcp_poses);
}

TEST_F(CalibrationRoutinesTest, HandEyeFromFifteenViewsWithinTheIssueFigures) {
  ASSERT_TRUE(runHandEyeRoutine(setup_, config_, dir_ + "/handeye").ok());
  auto s = solveHandEyeSession(dir_ + "/handeye");
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(config_.handeye_poses, 15);
  EXPECT_EQ(s->detected, config_.handeye_poses) << (s->missed.empty() ? "" : s->missed.front());
  EXPECT_TRUE(s->rejected.empty()) << s->rejected.front();
  EXPECT_LE(translationError(s->result.T_flange_camera, setup_.world.T_flange_kinect), 0.0005);
  EXPECT_LE(rotationErrorDeg(s->result.T_flange_camera, setup_.world.T_flange_kinect), 0.1);
}

TEST_F(CalibrationRoutinesTest, ProfilometerWithinThreeTenthsOfAMillimetreAndATenthOfADegree) {
  ASSERT_TRUE(runProfilometerRoutine(setup_, config_, dir_ + "/profilometer").ok());
  auto s = solveProfilometerSession(dir_ + "/profilometer");
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_TRUE(s->result.converged);
  EXPECT_LE(s->result.solver_iterations, 10);
  EXPECT_LE(translationError(s->result.T_flange_scanner, setup_.world.T_flange_profilometer), 0.0003);
  EXPECT_LE(rotationErrorDeg(s->result.T_flange_scanner, setup_.world.T_flange_profilometer), 0.1);
  // The CAD guess was worse than the result by far.
  EXPECT_GT(s->result.iterations.front().rms_m, 3.0 * s->result.iterations.back().rms_m);
  // The start delay from the sweeps there and back, within a tenth of a millisecond (0.01 mm at 0.1 m/s).
  ASSERT_TRUE(s->time_offset.has_value());
  EXPECT_EQ(s->time_offset->sweeps, 2 * config_.time_offset_plates);
  EXPECT_NEAR(s->time_offset->time_offset_s, setup_.world.profilometer_start_delay_s, 1e-4);
  ASSERT_TRUE(s->file.time_offset_s.has_value());
  EXPECT_EQ(*s->file.time_offset_s, s->time_offset->time_offset_s);
}

}  // namespace
}  // namespace leaf_probe
