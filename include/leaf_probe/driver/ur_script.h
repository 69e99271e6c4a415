// What the driver sends on the UR's URScript port (30002), as pure functions: the checks a joint path must pass
// before anything is sent, and the program text (blended movej through the waypoints, or servoj along a dense path,
// stopj). Written from the URScript manual; independent of the fake controller's parser.
#pragma once

#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"

namespace leaf_probe {
namespace ur {

struct PathLimits {
  JointVector lower_rad = JointVector::Constant(-2.0 * M_PI);
  JointVector upper_rad = JointVector::Constant(2.0 * M_PI);
  double max_waypoint_jump_rad = M_PI;  // largest change of any joint between consecutive waypoints
  double start_tolerance_rad = 0.02;    // first waypoint vs the measured joints
};

/// A path's first failed check, naming the waypoint and joint: empty, non-finite, outside the limits, a jump, or a
/// start away from `current`.
Status checkPath(const std::vector<JointVector>& path, const JointVector& current, const PathLimits& limits);

struct MotionParameters {
  double joint_speed_rad_s = 1.0;          // movej v
  double joint_acceleration_rad_s2 = 1.4;  // movej a
  double blend_radius_m = 0.02;            // movej r between waypoints (0 at the last)
  // movej's r is a tool distance; a blend must stay below half of each neighbouring segment, estimated as the
  // largest joint change times this reach (a conservative tool travel per radian).
  double blend_reach_m_per_rad = 0.1;
  double servo_speed_rad_s = 0.5;   // servoj: leading-joint speed when the path has no timing
  double servo_min_step_s = 0.008;  // one controller cycle (CB3)
  double servo_lookahead_s = 0.1;
  double servo_gain = 300.0;
  double tool_speed_m_s = 0.1;             // movel v (the paper's sweep speed)
  double tool_acceleration_m_s2 = 1.2;     // movel a
  double stop_acceleration_rad_s2 = 20.0;  // stopj a (cancel, stop service)
};

/// One program "def leaf_probe_path(): movej(...) ... end": blended movej through every waypoint.
std::string movejProgram(const std::vector<JointVector>& path, const MotionParameters& p, double speed_scale);
/// One program of servoj steps; `step_times_s[i]` is the time for the step into waypoint i (empty = from
/// servo_speed_rad_s), never below servo_min_step_s; ends with stopj.
std::string servojProgram(const std::vector<JointVector>& path, const std::vector<double>& step_times_s,
                          const MotionParameters& p, double speed_scale);
/// One program of blended movel through the waypoints given as joint positions (the controller turns each into a
/// tool pose with its own kinematics and TCP), tool speed and acceleration scaled by speed_scale.
std::string movelProgram(const std::vector<JointVector>& path, const MotionParameters& p, double speed_scale);
std::string stopjProgram(double acceleration_rad_s2);

/// The servoj step times used by servojProgram.
std::vector<double> servoStepTimes(const std::vector<JointVector>& path, const std::vector<double>& step_times_s,
                                   const MotionParameters& p, double speed_scale);
/// A generous estimate of how long the movej program takes (trapezoid per segment, no blending).
double estimateMovejDuration(const std::vector<JointVector>& path, const MotionParameters& p, double speed_scale);
/// Largest joint change between consecutive waypoints.
double largestStep(const std::vector<JointVector>& path);

}  // namespace ur
}  // namespace leaf_probe
