#include "leaf_probe/driver/ur_script.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace leaf_probe {
namespace ur {
namespace {

std::string number(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6f", x);
  return buffer;
}

std::string jointList(const JointVector& q) {
  std::string s = "[";
  for (int i = 0; i < kNumJoints; ++i) s += (i ? ", " : "") + number(q[i]);
  return s + "]";
}

double clampScale(double s) { return (std::isfinite(s) && s > 0.0) ? std::min(s, 1.0) : 1.0; }

}  // namespace

Status checkPath(const std::vector<JointVector>& path, const JointVector& current, const PathLimits& limits) {
  if (path.empty()) return Error{"path has no waypoints"};
  for (size_t i = 0; i < path.size(); ++i) {
    const std::string at = "waypoint " + std::to_string(i);
    for (int j = 0; j < kNumJoints; ++j) {
      const double q = path[i][j];
      if (!std::isfinite(q)) return Error{at + ": joint " + std::to_string(j + 1) + " is not finite"};
      if (q < limits.lower_rad[j] || q > limits.upper_rad[j]) {
        return Error{at + ": joint " + std::to_string(j + 1) + " = " + number(q) + " rad is outside [" +
                     number(limits.lower_rad[j]) + ", " + number(limits.upper_rad[j]) + "]"};
      }
    }
    if (i > 0) {
      const JointVector d = (path[i] - path[i - 1]).cwiseAbs();
      Eigen::Index j = 0;
      const double jump = d.maxCoeff(&j);
      if (jump > limits.max_waypoint_jump_rad) {
        return Error{at + ": joint " + std::to_string(j + 1) + " jumps " + number(jump) + " rad from the previous " +
                     "waypoint (limit " + number(limits.max_waypoint_jump_rad) + ")"};
      }
    }
  }
  Eigen::Index j = 0;
  const double off = (path.front() - current).cwiseAbs().maxCoeff(&j);
  if (!(off <= limits.start_tolerance_rad)) {
    return Error{"waypoint 0 is " + number(off) + " rad (joint " + std::to_string(j + 1) +
                 ") from the current joints (tolerance " + number(limits.start_tolerance_rad) + ")"};
  }
  return Status::Ok();
}

double largestStep(const std::vector<JointVector>& path) {
  double step = 0.0;
  for (size_t i = 1; i < path.size(); ++i) step = std::max(step, (path[i] - path[i - 1]).cwiseAbs().maxCoeff());
  return step;
}

namespace {
/// One blended `command` (movej or movel) per waypoint; blends shrink to half the shorter neighbouring step.
std::string blendedProgram(const char* command, const std::vector<JointVector>& path, double a, double v,
                           const MotionParameters& p) {
  std::string program = "def leaf_probe_path():\n";
  program +=
      "  textmsg(\"leaf_probe: " + std::string(command) + " through " + std::to_string(path.size()) + " waypoints\")\n";
  for (size_t i = 0; i < path.size(); ++i) {
    double r = 0.0;
    if (i > 0 && i + 1 < path.size()) {
      const double before = (path[i] - path[i - 1]).cwiseAbs().maxCoeff();
      const double after = (path[i + 1] - path[i]).cwiseAbs().maxCoeff();
      r = std::min(p.blend_radius_m, 0.5 * std::min(before, after) * p.blend_reach_m_per_rad);
    }
    program += "  " + std::string(command) + "(" + jointList(path[i]) + ", a=" + number(a) + ", v=" + number(v) +
               ", r=" + number(r) + ")\n";
  }
  program += "end\n";
  return program;
}
}  // namespace

std::string movejProgram(const std::vector<JointVector>& path, const MotionParameters& p, double speed_scale) {
  const double s = clampScale(speed_scale);
  return blendedProgram("movej", path, p.joint_acceleration_rad_s2 * s, p.joint_speed_rad_s * s, p);
}

std::vector<double> servoStepTimes(const std::vector<JointVector>& path, const std::vector<double>& step_times_s,
                                   const MotionParameters& p, double speed_scale) {
  const double s = clampScale(speed_scale);
  std::vector<double> times(path.size(), p.servo_min_step_s);
  for (size_t i = 1; i < path.size(); ++i) {
    double t = (path[i] - path[i - 1]).cwiseAbs().maxCoeff() / (p.servo_speed_rad_s * s);
    if (step_times_s.size() == path.size() && std::isfinite(step_times_s[i]) && step_times_s[i] > 0.0) {
      t = std::max(t, step_times_s[i] / s);
    }
    times[i] = std::max(t, p.servo_min_step_s);
  }
  return times;
}

std::string servojProgram(const std::vector<JointVector>& path, const std::vector<double>& step_times_s,
                          const MotionParameters& p, double speed_scale) {
  const std::vector<double> times = servoStepTimes(path, step_times_s, p, speed_scale);
  std::string program = "def leaf_probe_path():\n";
  program += "  textmsg(\"leaf_probe: servoj along " + std::to_string(path.size()) + " waypoints\")\n";
  const std::string tail = ", lookahead_time=" + number(p.servo_lookahead_s) + ", gain=" + number(p.servo_gain) + ")\n";
  for (size_t i = 0; i < path.size(); ++i) {
    program += "  servoj(" + jointList(path[i]) + ", t=" + number(times[i]) + tail;
  }
  program += "  stopj(" + number(p.stop_acceleration_rad_s2) + ")\n";
  program += "end\n";
  return program;
}

std::string movelProgram(const std::vector<JointVector>& path, const MotionParameters& p, double speed_scale) {
  const double s = clampScale(speed_scale);
  return blendedProgram("movel", path, p.tool_acceleration_m_s2 * s, p.tool_speed_m_s * s, p);
}

std::string stopjProgram(double acceleration_rad_s2) { return "stopj(" + number(acceleration_rad_s2) + ")\n"; }

double estimateMovejDuration(const std::vector<JointVector>& path, const MotionParameters& p, double speed_scale) {
  const double s = clampScale(speed_scale);
  const double a = p.joint_acceleration_rad_s2 * s, v = p.joint_speed_rad_s * s;
  double total = 0.0;
  for (size_t i = 1; i < path.size(); ++i) {
    const double d = (path[i] - path[i - 1]).cwiseAbs().maxCoeff();
    total += d / v + v / a;  // cruise + one ramp pair, an upper bound of the trapezoid
  }
  return total;
}

}  // namespace ur
}  // namespace leaf_probe
