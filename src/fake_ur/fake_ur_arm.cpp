#include "leaf_probe/fake_ur/fake_ur_arm.h"

#include <algorithm>
#include <cmath>

namespace leaf_probe {
namespace {
constexpr double kMinMoveRad = 1e-9;
}  // namespace

FakeUrArm::FakeUrArm(const FakeUrArmConfig& config) : config_(config) {
  state_.q_actual = config.initial_q;
  state_.q_target = config.initial_q;
}

bool FakeUrArm::canMove(std::string* reason) const {
  std::string why;
  if (state_.robot_mode != UrRobotMode::kRunning) {
    why = std::string("robot mode is ") + ur::robotModeName(state_.robot_mode);
  } else if (state_.safety_mode != UrSafetyMode::kNormal && state_.safety_mode != UrSafetyMode::kReduced) {
    why = std::string("safety mode is ") + ur::safetyModeName(state_.safety_mode);
  }
  if (reason) *reason = why;
  return why.empty();
}

void FakeUrArm::setIdle() {
  motion_ = Motion::kIdle;
  state_.qd_actual.setZero();
  state_.qd_target.setZero();
  state_.qdd_target.setZero();
  state_.q_target = state_.q_actual;
  state_.moving = false;
}

Status FakeUrArm::moveJ(const JointVector& q, double a, double v, double t) {
  std::string reason;
  if (!canMove(&reason)) return Error{"movej refused: " + reason};
  if (!q.allFinite() || !std::isfinite(a) || !std::isfinite(v) || !std::isfinite(t)) {
    return Error{"movej: non-finite argument"};
  }
  if ((q.array() < config_.lower_limit_rad.array()).any() || (q.array() > config_.upper_limit_rad.array()).any()) {
    return Error{"movej: target outside the joint limits"};
  }
  if (a <= 0.0 || v <= 0.0 || t < 0.0) return Error{"movej: a and v must be positive, t non-negative"};
  const JointVector delta = q - state_.q_actual;
  const double lead = delta.cwiseAbs().maxCoeff();
  start_q_ = state_.q_actual;
  delta_q_ = delta;
  if (lead < kMinMoveRad) {
    state_.q_actual = q;
    setIdle();
    return Status::Ok();
  }
  // Normalised path parameter s: joint i moves delta_i * s, so |qd_i| = |delta_i| * sd. The slowest-allowed joint
  // caps sd; the requested a and v apply to the leading joint.
  double sd_max = std::min(v, config_.max_speed_rad_s.maxCoeff()) / lead;
  for (int i = 0; i < kNumJoints; ++i) {
    if (std::abs(delta[i]) > kMinMoveRad) sd_max = std::min(sd_max, config_.max_speed_rad_s[i] / std::abs(delta[i]));
  }
  const double sdd = std::min(a, config_.max_acceleration_rad_s2) / lead;
  // Triangular profile if the peak rate cannot be reached within half the path.
  if (sd_max * sd_max / sdd > 1.0) sd_max = std::sqrt(sdd);
  double duration = 1.0 / sd_max + sd_max / sdd;
  if (t > duration) {
    // Slow down so the move takes t: sd^2 - t*sdd*sd + sdd = 0, the smaller root keeps sd <= the cap.
    const double disc = t * t * sdd * sdd - 4.0 * sdd;
    sd_max = 0.5 * (t * sdd - std::sqrt(std::max(0.0, disc)));
    duration = 1.0 / sd_max + sd_max / sdd;
  }
  sd_max_ = sd_max;
  sdd_ = sdd;
  profile_time_ = 0.0;
  profile_duration_ = duration;
  motion_ = Motion::kProfile;
  state_.moving = true;
  return Status::Ok();
}

Status FakeUrArm::servoJ(const JointVector& q, double t) {
  std::string reason;
  if (!canMove(&reason)) return Error{"servoj refused: " + reason};
  if (!q.allFinite() || !std::isfinite(t) || t <= 0.0) return Error{"servoj: non-finite target or t <= 0"};
  if ((q.array() < config_.lower_limit_rad.array()).any() || (q.array() > config_.upper_limit_rad.array()).any()) {
    return Error{"servoj: target outside the joint limits"};
  }
  const JointVector delta = q - state_.q_actual;
  // A constant-speed segment of at least t seconds within the speed limits.
  double duration = t;
  for (int i = 0; i < kNumJoints; ++i) duration = std::max(duration, std::abs(delta[i]) / config_.max_speed_rad_s[i]);
  start_q_ = state_.q_actual;
  delta_q_ = delta;
  sd_max_ = 1.0 / duration;
  sdd_ = 0.0;  // marks the constant-rate servo segment
  profile_time_ = 0.0;
  profile_duration_ = duration;
  motion_ = Motion::kProfile;
  state_.moving = true;
  return Status::Ok();
}

Status FakeUrArm::speedJ(const JointVector& qd, double a, double t) {
  std::string reason;
  if (!canMove(&reason)) return Error{"speedj refused: " + reason};
  if (!qd.allFinite() || !std::isfinite(a) || a <= 0.0 || !std::isfinite(t) || t < 0.0) {
    return Error{"speedj: bad arguments"};
  }
  target_qd_ = qd.cwiseMax(-config_.max_speed_rad_s).cwiseMin(config_.max_speed_rad_s);
  accel_ = JointVector::Constant(std::min(a, config_.max_acceleration_rad_s2));
  speed_time_left_ = t > 0.0 ? t : -1.0;
  motion_ = Motion::kSpeed;
  state_.moving = true;
  return Status::Ok();
}

void FakeUrArm::stopJ(double a) {
  if (motion_ == Motion::kIdle) return;
  const double decel = std::isfinite(a) && a > 0.0 ? a : config_.max_acceleration_rad_s2;
  const double peak = state_.qd_actual.cwiseAbs().maxCoeff();
  if (peak < kMinMoveRad) return setIdle();
  // Every joint stops at the same time, so the arm stays on its path.
  const double stop_time = peak / decel;
  target_qd_.setZero();
  accel_ = state_.qd_actual.cwiseAbs() / stop_time;
  speed_time_left_ = -1.0;
  motion_ = Motion::kBrake;
}

void FakeUrArm::step(double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) return;
  state_.time_s += dt;
  switch (motion_) {
    case Motion::kIdle:
      return;
    case Motion::kProfile: {
      profile_time_ = std::min(profile_time_ + dt, profile_duration_);
      const double tau = profile_time_;
      double s = 0.0, sd = 0.0, sdd = 0.0;
      if (sdd_ == 0.0) {
        sd = sd_max_;
        s = std::min(1.0, sd * tau);
      } else {
        const double ramp = sd_max_ / sdd_;
        const double T = profile_duration_;
        if (tau < ramp) {
          s = 0.5 * sdd_ * tau * tau;
          sd = sdd_ * tau;
          sdd = sdd_;
        } else if (tau < T - ramp) {
          s = 0.5 * sdd_ * ramp * ramp + sd_max_ * (tau - ramp);
          sd = sd_max_;
        } else {
          const double r = T - tau;
          s = 1.0 - 0.5 * sdd_ * r * r;
          sd = sdd_ * r;
          sdd = -sdd_;
        }
      }
      state_.q_actual = start_q_ + std::clamp(s, 0.0, 1.0) * delta_q_;
      state_.q_target = state_.q_actual;
      state_.qd_actual = delta_q_ * sd;
      state_.qd_target = state_.qd_actual;
      state_.qdd_target = delta_q_ * sdd;
      if (profile_time_ >= profile_duration_) {
        state_.q_actual = start_q_ + delta_q_;
        setIdle();
      }
      return;
    }
    case Motion::kBrake:
    case Motion::kSpeed: {
      JointVector qd = state_.qd_actual;
      for (int i = 0; i < kNumJoints; ++i) {
        const double diff = target_qd_[i] - qd[i];
        const double change = std::clamp(diff, -accel_[i] * dt, accel_[i] * dt);
        qd[i] += change;
      }
      JointVector q = state_.q_actual + 0.5 * (qd + state_.qd_actual) * dt;
      // Joint limits: a joint that would reach its limit before the synchronised protective stop could halt it
      // triggers the stop (the real controller's "joint position limit" protective stop); the limit itself is a
      // hard bound.
      bool limit_hit = false;
      const double peak = qd.cwiseAbs().maxCoeff();
      const double decel = config_.protective_stop_deceleration_rad_s2;
      for (int i = 0; i < kNumJoints; ++i) {
        const double stopping = std::abs(qd[i]) * peak / (2.0 * decel) + std::abs(qd[i]) * dt;
        if ((qd[i] > 0.0 && q[i] + stopping >= config_.upper_limit_rad[i]) ||
            (qd[i] < 0.0 && q[i] - stopping <= config_.lower_limit_rad[i])) {
          limit_hit = true;
        }
        if (q[i] > config_.upper_limit_rad[i] || q[i] < config_.lower_limit_rad[i]) {
          q[i] = std::clamp(q[i], config_.lower_limit_rad[i], config_.upper_limit_rad[i]);
          qd[i] = 0.0;
        }
      }
      state_.q_actual = q;
      state_.qdd_target = (qd - state_.qd_actual) / dt;
      state_.qd_actual = qd;
      state_.qd_target = qd;
      state_.q_target = state_.q_actual;
      if (motion_ == Motion::kSpeed && speed_time_left_ >= 0.0) {
        speed_time_left_ -= dt;
        if (speed_time_left_ <= 0.0) stopJ(config_.max_acceleration_rad_s2);
      }
      if (limit_hit && state_.safety_mode != UrSafetyMode::kProtectiveStop) {
        protectiveStop();
        return;
      }
      if (motion_ == Motion::kBrake && qd.cwiseAbs().maxCoeff() < kMinMoveRad) setIdle();
      return;
    }
  }
}

void FakeUrArm::protectiveStop() {
  state_.safety_mode = UrSafetyMode::kProtectiveStop;
  stopJ(config_.protective_stop_deceleration_rad_s2);
}

Status FakeUrArm::unlockProtectiveStop() {
  if (state_.safety_mode != UrSafetyMode::kProtectiveStop) return Error{"not in a protective stop"};
  state_.safety_mode = UrSafetyMode::kNormal;
  return Status::Ok();
}

void FakeUrArm::powerOff() {
  setIdle();
  state_.robot_mode = UrRobotMode::kPowerOff;
}

void FakeUrArm::powerOn() {
  if (state_.robot_mode == UrRobotMode::kPowerOff) state_.robot_mode = UrRobotMode::kIdle;
}

void FakeUrArm::releaseBrakes() {
  if (state_.robot_mode == UrRobotMode::kIdle) state_.robot_mode = UrRobotMode::kRunning;
}

Status FakeUrArm::setJointPositions(const JointVector& q) {
  if (!q.allFinite()) return Error{"setJointPositions: non-finite"};
  state_.q_actual = q;
  setIdle();
  return Status::Ok();
}

}  // namespace leaf_probe
