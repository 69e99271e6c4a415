#include "leaf_probe/planning/motion_time.h"

#include <gtest/gtest.h>

#include <random>

namespace leaf_probe {
namespace {

// Simulates a rest-to-rest bang-coast-bang profile numerically: accelerate at a until v or half the distance,
// coast, brake. Independent of the closed form under test.
double simulatedTrapezoid(double d, double v, double a) {
  const double dt = 1e-6;
  double s = 0.0, speed = 0.0, t = 0.0;
  while (s < d) {
    const double braking = speed * speed / (2.0 * a);
    if (s + braking >= d) {
      speed -= a * dt;
      if (speed <= 0.0) break;
    } else {
      speed = std::min(v, speed + a * dt);
    }
    s += speed * dt;
    t += dt;
  }
  return t;
}

TEST(MotionTime, TrapezoidWithCruiseIsDistanceOverSpeedPlusRampTime) {
  // 2 rad at 1 rad/s, 2 rad/s^2: ramps take 0.5 s each and cover 0.25 rad each; cruise 1.5 rad in 1.5 s.
  EXPECT_NEAR(trapezoidTime(2.0, 1.0, 2.0), 2.5, 1e-12);
  EXPECT_NEAR(trapezoidTime(-2.0, 1.0, 2.0), 2.5, 1e-12);
}

TEST(MotionTime, ShortMoveIsTriangular) {
  // 0.5 rad at 2 rad/s^2 never reaches 1 rad/s: 2 sqrt(0.25) = 1 s (peak speed 1 rad/s exactly at the border).
  EXPECT_NEAR(trapezoidTime(0.5, 1.0, 2.0), 1.0, 1e-12);
  EXPECT_NEAR(trapezoidTime(0.125, 1.0, 2.0), 0.5, 1e-12);
  EXPECT_EQ(trapezoidTime(0.0, 1.0, 2.0), 0.0);
}

TEST(MotionTime, ClosedFormMatchesANumericalProfile) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> dist(0.01, 4.0), speed(0.5, 3.0), accel(1.0, 20.0);
  for (int i = 0; i < 20; ++i) {
    const double d = dist(rng), v = speed(rng), a = accel(rng);
    EXPECT_NEAR(trapezoidTime(d, v, a), simulatedTrapezoid(d, v, a), 2e-3) << d << " " << v << " " << a;
  }
}

TEST(MotionTime, SynchronisedMoveLastsAsLongAsTheSlowestJoint) {
  MotionLimits limits;
  limits.max_speed_rad_s = JointVector::Constant(1.0);
  limits.max_speed_rad_s[0] = 0.5;  // base is slower
  limits.max_acceleration_rad_s2 = JointVector::Constant(2.0);
  JointVector from = JointVector::Zero();
  JointVector to = JointVector::Zero();
  to[0] = 1.0;  // 1 rad at 0.5 rad/s: 2 s + 0.25 s
  to[5] = 2.0;  // 2 rad at 1 rad/s: 2 s + 0.5 s  <- slowest
  EXPECT_NEAR(moveTime(from, to, limits), 2.5, 1e-12);
  to[5] = 0.0;
  EXPECT_NEAR(moveTime(from, to, limits), 2.25, 1e-12);
  EXPECT_NEAR(moveTime(to, from, limits), 2.25, 1e-12);
}

TEST(MotionTime, SparsePathStopsAtEveryWaypoint) {
  MotionLimits limits;
  limits.max_speed_rad_s = JointVector::Constant(1.0);
  limits.max_acceleration_rad_s2 = JointVector::Constant(2.0);
  limits.dense_step_rad = 0.05;
  JointVector a = JointVector::Zero(), b = a, c = a;
  b[1] = 2.0;
  c[1] = 4.0;
  // Two rest-to-rest moves of 2 rad each (2.5 s) rather than one of 4 rad (4.5 s).
  EXPECT_NEAR(pathTime({a, b, c}, limits), 5.0, 1e-12);
  EXPECT_EQ(pathTime({a}, limits), 0.0);
  EXPECT_EQ(pathTime({}, limits), 0.0);
}

TEST(MotionTime, DensePathMovesAsOneTrapezoid) {
  MotionLimits limits;
  limits.max_speed_rad_s = JointVector::Constant(1.0);
  limits.max_acceleration_rad_s2 = JointVector::Constant(2.0);
  limits.dense_step_rad = 0.05;
  std::vector<JointVector> path;
  for (int i = 0; i <= 100; ++i) {
    JointVector q = JointVector::Zero();
    q[2] = 0.02 * i;  // 2 rad in 100 steps of 0.02 rad
    path.push_back(q);
  }
  EXPECT_NEAR(pathTime(path, limits), 2.5, 1e-9);
}

TEST(MotionTime, DefaultsAreTheUr10Limits) {
  MotionLimits limits;
  EXPECT_TRUE(validateMotionLimits(limits).ok());
  EXPECT_NEAR(limits.max_speed_rad_s[0], 120.0 * M_PI / 180.0, 1e-3);
  EXPECT_NEAR(limits.max_speed_rad_s[5], M_PI, 1e-3);
  limits.max_acceleration_rad_s2[3] = 0.0;
  EXPECT_FALSE(validateMotionLimits(limits).ok());
  limits = MotionLimits();
  limits.max_speed_rad_s[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(validateMotionLimits(limits).ok());
}

}  // namespace
}  // namespace leaf_probe
