#include "leaf_probe/fake_ur/fake_ur_arm.h"

#include <gtest/gtest.h>

namespace leaf_probe {
namespace {

constexpr double kDt = 0.008;

struct Trace {
  double duration_s = 0.0;
  JointVector max_speed = JointVector::Zero();
  JointVector max_accel = JointVector::Zero();
};

Trace runToRest(FakeUrArm& arm, double max_time_s = 30.0) {
  Trace trace;
  JointVector previous_qd = arm.state().qd_actual;
  const double start = arm.state().time_s;
  while (arm.state().moving && arm.state().time_s - start < max_time_s) {
    arm.step(kDt);
    trace.max_speed = trace.max_speed.cwiseMax(arm.state().qd_actual.cwiseAbs());
    trace.max_accel = trace.max_accel.cwiseMax(((arm.state().qd_actual - previous_qd) / kDt).cwiseAbs());
    previous_qd = arm.state().qd_actual;
  }
  trace.duration_s = arm.state().time_s - start;
  return trace;
}

TEST(FakeUrArmTest, MoveJReachesTargetWithinLimits) {
  FakeUrArm arm;
  JointVector goal = arm.state().q_actual;
  goal += (JointVector() << 1.0, -0.5, 0.8, 0.3, -0.2, 1.5).finished();
  ASSERT_TRUE(arm.moveJ(goal, 1.4, 1.05).ok());
  const Trace trace = runToRest(arm);
  EXPECT_LT((arm.state().q_actual - goal).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_TRUE(arm.state().qd_actual.isZero());
  // Leading joint (wrist 3, 1.5 rad) at v = 1.05, a = 1.4: T = d/v + v/a = 1.4286 + 0.75 s.
  EXPECT_NEAR(trace.duration_s, 1.5 / 1.05 + 1.05 / 1.4, 2 * kDt);
  EXPECT_LE(trace.max_speed[5], 1.05 + 1e-9);
  EXPECT_LE(trace.max_accel[5], 1.4 * 1.01);
  // Synchronised: the others scale down proportionally.
  EXPECT_NEAR(trace.max_speed[0], 1.05 * 1.0 / 1.5, 1e-6);
}

TEST(FakeUrArmTest, JointSpeedLimitsCapTheRequest) {
  FakeUrArm arm;
  JointVector goal = arm.state().q_actual;
  goal[0] += 3.0;  // base limit 2.094 rad/s
  ASSERT_TRUE(arm.moveJ(goal, 100.0, 10.0).ok());
  const Trace trace = runToRest(arm);
  EXPECT_LE(trace.max_speed[0], 2.094 + 1e-9);
  EXPECT_LE(trace.max_accel[0], 15.0 * 1.01);  // clamped to max_acceleration_rad_s2
}

TEST(FakeUrArmTest, TimeArgumentStretchesTheMove) {
  FakeUrArm arm;
  JointVector goal = arm.state().q_actual;
  goal[2] += 0.2;
  ASSERT_TRUE(arm.moveJ(goal, 1.4, 1.05, 3.0).ok());
  EXPECT_NEAR(runToRest(arm).duration_s, 3.0, 2 * kDt);
}

TEST(FakeUrArmTest, ShortMoveIsTriangular) {
  FakeUrArm arm;
  JointVector goal = arm.state().q_actual;
  goal[1] += 0.01;
  ASSERT_TRUE(arm.moveJ(goal, 1.0, 3.0).ok());
  const Trace trace = runToRest(arm);
  EXPECT_NEAR(trace.duration_s, 2.0 * std::sqrt(0.01 / 1.0), 2 * kDt);
  EXPECT_LT(trace.max_speed[1], std::sqrt(0.01 * 1.0) + 1e-6);
}

TEST(FakeUrArmTest, ProtectiveStopBrakesAndBlocks) {
  FakeUrArm arm;
  JointVector goal = arm.state().q_actual;
  goal[0] += 2.0;
  ASSERT_TRUE(arm.moveJ(goal, 3.0, 2.0).ok());
  for (int i = 0; i < 60; ++i) arm.step(kDt);
  ASSERT_GT(arm.state().qd_actual.norm(), 0.5);
  arm.protectiveStop();
  EXPECT_EQ(arm.state().safety_mode, UrSafetyMode::kProtectiveStop);
  const Trace trace = runToRest(arm);
  EXPECT_LT(trace.duration_s, 0.2);
  EXPECT_GT((arm.state().q_actual - goal).norm(), 0.1);  // stopped short
  EXPECT_FALSE(arm.moveJ(goal, 1.0, 1.0).ok());
  EXPECT_FALSE(arm.canMove());
  ASSERT_TRUE(arm.unlockProtectiveStop().ok());
  EXPECT_TRUE(arm.moveJ(goal, 1.0, 1.0).ok());
  EXPECT_FALSE(arm.unlockProtectiveStop().ok());
}

TEST(FakeUrArmTest, StopJDeceleratesOnThePath) {
  FakeUrArm arm;
  const JointVector start = arm.state().q_actual;
  JointVector goal = start;
  goal[0] += 1.0;
  goal[3] += 0.5;
  ASSERT_TRUE(arm.moveJ(goal, 2.0, 1.0).ok());
  for (int i = 0; i < 50; ++i) arm.step(kDt);
  arm.stopJ(4.0);
  runToRest(arm);
  const JointVector moved = arm.state().q_actual - start;
  EXPECT_NEAR(moved[3] / moved[0], 0.5, 1e-3);  // same direction as the path
}

TEST(FakeUrArmTest, BadCommandsAreRefused) {
  FakeUrArm arm;
  JointVector nan = arm.state().q_actual;
  nan[0] = std::nan("");
  EXPECT_FALSE(arm.moveJ(nan, 1, 1).ok());
  EXPECT_FALSE(arm.moveJ(arm.state().q_actual, -1, 1).ok());
  EXPECT_FALSE(arm.moveJ(JointVector::Constant(10.0), 1, 1).ok());  // outside +-2 pi
  EXPECT_FALSE(arm.servoJ(arm.state().q_actual, 0.0).ok());
  arm.powerOff();
  EXPECT_FALSE(arm.moveJ(arm.state().q_actual, 1, 1).ok());
  arm.powerOn();
  arm.releaseBrakes();
  EXPECT_TRUE(arm.moveJ(arm.state().q_actual, 1, 1).ok());
}

TEST(FakeUrArmTest, ServoJFollowsTargetsWithinSpeedLimits) {
  FakeUrArm arm;
  JointVector target = arm.state().q_actual;
  for (int k = 0; k < 50; ++k) {
    target[0] += 0.005;
    ASSERT_TRUE(arm.servoJ(target, kDt).ok());
    arm.step(kDt);
  }
  EXPECT_LT(std::abs(arm.state().q_actual[0] - target[0]), 1e-9);
  JointVector far = target;
  far[0] += 1.0;
  ASSERT_TRUE(arm.servoJ(far, kDt).ok());
  arm.step(kDt);
  EXPECT_LE(std::abs(arm.state().qd_actual[0]), 2.094 + 1e-9);
}

TEST(FakeUrArmTest, SpeedJRampsAndStops) {
  FakeUrArm arm;
  JointVector qd = JointVector::Zero();
  qd[2] = 0.5;
  ASSERT_TRUE(arm.speedJ(qd, 5.0, 0.5).ok());
  for (int i = 0; i < 40; ++i) arm.step(kDt);
  EXPECT_NEAR(arm.state().qd_actual[2], 0.5, 1e-9);
  runToRest(arm);
  EXPECT_TRUE(arm.state().qd_actual.isZero());
}

}  // namespace
}  // namespace leaf_probe
