// The simulated UR10 behind the fake controller: joint motion with synchronised trapezoidal profiles inside the
// joint speed and acceleration limits, robot and safety modes, protective stops. Time is passed in explicitly
// (step(dt)), so tests drive it deterministically. Not thread-safe: the controller serialises access.
#pragma once

#include <functional>
#include <optional>
#include <string>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/robot/ur_modes.h"

namespace leaf_probe {

/// Robot and safety modes as the UR controller reports them (real-time interface, RTDE, dashboard).
using UrRobotMode = ur::RobotMode;
using UrSafetyMode = ur::SafetyMode;

struct FakeUrArmConfig {
  JointVector max_speed_rad_s = (JointVector() << 2.094, 2.094, 3.142, 3.142, 3.142, 3.142).finished();
  double max_acceleration_rad_s2 = 15.0;  // per joint; movej's a is clamped to this
  double protective_stop_deceleration_rad_s2 = 30.0;
  // config/robot.yaml home: elbow up, tool down above the open chamber front.
  JointVector initial_q = (JointVector() << 3.141593, -2.0, 1.9, -1.470796, -1.570796, 0.0).finished();
  JointVector lower_limit_rad = JointVector::Constant(-2.0 * M_PI);
  JointVector upper_limit_rad = JointVector::Constant(2.0 * M_PI);
};

/// State as the controller publishes it.
struct FakeUrArmState {
  double time_s = 0.0;
  JointVector q_actual = JointVector::Zero();
  JointVector qd_actual = JointVector::Zero();
  JointVector q_target = JointVector::Zero();
  JointVector qd_target = JointVector::Zero();
  JointVector qdd_target = JointVector::Zero();
  UrRobotMode robot_mode = UrRobotMode::kRunning;
  UrSafetyMode safety_mode = UrSafetyMode::kNormal;
  bool moving = false;
};

class FakeUrArm {
 public:
  explicit FakeUrArm(const FakeUrArmConfig& config = {});

  /// movej: a synchronised trapezoid in joint space, speed v (rad/s) and acceleration a (rad/s^2) for the leading
  /// joint, stretched to at least t seconds when t > 0. Fails (and does nothing) if the robot cannot move now, the
  /// target is outside the joint limits or not finite.
  Status moveJ(const JointVector& q, double a, double v, double t = 0.0);
  /// servoj: go to q within t seconds (or as fast as the speed limits allow), replacing any previous servo target.
  Status servoJ(const JointVector& q, double t);
  /// speedj: accelerate every joint to qd with a, keep it for t seconds (t = 0: until the next command).
  Status speedJ(const JointVector& qd, double a, double t);
  /// stopj: decelerate every joint to rest with a.
  void stopJ(double a);

  /// Advances simulated time by dt seconds.
  void step(double dt);

  /// Test hook and safety input: the arm brakes hard, the safety mode becomes PROTECTIVE_STOP, commands fail
  /// until unlockProtectiveStop().
  void protectiveStop();
  Status unlockProtectiveStop();
  void powerOff();
  void powerOn();
  void releaseBrakes();
  /// Teleports the arm (tests, initial pose); stops any motion.
  Status setJointPositions(const JointVector& q);

  const FakeUrArmState& state() const { return state_; }
  bool canMove(std::string* reason = nullptr) const;

 private:
  enum class Motion { kIdle, kProfile, kBrake, kSpeed };
  void setIdle();

  FakeUrArmConfig config_;
  FakeUrArmState state_;
  Motion motion_ = Motion::kIdle;
  // Profile: q = start + s(t) * delta, s in [0, 1] trapezoidal with peak rate sd_max and acceleration sdd.
  JointVector start_q_ = JointVector::Zero();
  JointVector delta_q_ = JointVector::Zero();
  double sd_max_ = 0.0, sdd_ = 0.0, profile_time_ = 0.0, profile_duration_ = 0.0;
  // Braking / speed: per-joint constant acceleration toward target_qd_.
  JointVector target_qd_ = JointVector::Zero();
  JointVector accel_ = JointVector::Zero();
  double speed_time_left_ = 0.0;  // speedj duration, < 0 = unlimited
};

}  // namespace leaf_probe
