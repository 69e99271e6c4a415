// Robot operating parameters (config/robot.yaml): the URDF to load, joint limits, the roadmap's per-joint sampling
// ranges and the home configuration. Geometry (link boxes, sensing unit, chamber) lives in the URDF.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/robot/ur_kinematics.h"

namespace leaf_probe {

/// The paper samples every joint of the roadmap within less than 180 deg ...
constexpr double kMaxSamplingRangeRad = M_PI;
/// ... and the last joint within 45 deg so the sensor cables never twist.
constexpr double kLastJointSamplingRangeRad = M_PI / 4.0;

struct RobotConfig {
  /// Absolute path after loading; in the YAML relative to the directory of the YAML file.
  std::string urdf_path = "urdf/ur10_leaf_probe.urdf";
  /// Operating joint limits (may be tighter than the URDF's), rad.
  JointLimits limits;
  /// Per-joint ranges the roadmap samples its nodes from, rad (inside `limits`).
  JointLimits sampling;
  /// Collision-free configuration the arm starts from and returns to, rad.
  JointVector home_rad = JointVector::Zero();
  /// The pipeline's arm keeps its links this far from each other and from the fixed parts (pipelineArmModel): the
  /// real sensing unit sits within a calibration's residual of where the model puts it, and a path planned to the
  /// model's exact touching limit may touch on the robot. (0: boxes may touch.)
  double self_collision_clearance_m = 0.0;
  /// ... and its moving parts this far from the fixed parts (mobile base, chamber walls): the real arm stands within
  /// its encoders' offsets and the calibration's residual of where the model puts it, and a fixed part does not move
  /// out of the way (maize_twisted: the true elbow grazed the mobile base's edge on a final approach with 0).
  double fixed_parts_clearance_m = 0.002;
};

/// Reads the `robot:` section. `file` labels errors and anchors the relative URDF path.
Result<RobotConfig> loadRobotConfig(const YAML::Node& root, const std::string& file);
Result<RobotConfig> loadRobotConfigFile(const std::string& file);

}  // namespace leaf_probe
