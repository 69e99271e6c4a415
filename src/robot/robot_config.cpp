#include "leaf_probe/robot/robot_config.h"

#include <sstream>

#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {
namespace {

// Joint positions beyond +-2 pi turns do not exist on a UR10.
constexpr double kMaxJointRad = 2.0 * M_PI;
// Rounding slack when a range written with a few decimals is compared with its bound.
constexpr double kRangeSlackRad = 1e-6;

void readJoints(YamlReader& r, const std::string& key, JointVector& out) {
  std::array<double, kNumJoints> values{};
  for (int i = 0; i < kNumJoints; ++i) values[i] = out[i];
  r.read(key, values);
  for (int i = 0; i < kNumJoints; ++i) out[i] = values[i];
}

std::string str(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

Result<RobotConfig> loadRobotConfig(const YAML::Node& root, const std::string& file) {
  RobotConfig config;
  YamlReader top(root, file, "");
  YamlReader r = top.child("robot");
  r.read("urdf", config.urdf_path);
  readJoints(r, "joint_lower_rad", config.limits.lower);
  readJoints(r, "joint_upper_rad", config.limits.upper);
  readJoints(r, "sampling_lower_rad", config.sampling.lower);
  readJoints(r, "sampling_upper_rad", config.sampling.upper);
  readJoints(r, "home_rad", config.home_rad);
  r.read("self_collision_clearance_m", config.self_collision_clearance_m, 0.0, 0.05);
  r.read("fixed_parts_clearance_m", config.fixed_parts_clearance_m, 0.0, 0.05);

  for (int i = 0; i < kNumJoints; ++i) {
    const std::string joint = "joint " + std::to_string(i + 1);
    if (config.limits.lower[i] < -kMaxJointRad || config.limits.upper[i] > kMaxJointRad ||
        config.limits.lower[i] > config.limits.upper[i]) {
      r.fail("joint_lower_rad", joint + ": limits [" + str(config.limits.lower[i]) + ", " +
                                    str(config.limits.upper[i]) + "] must satisfy -2pi <= lower <= upper <= 2pi");
    }
    const double range = config.sampling.upper[i] - config.sampling.lower[i];
    const double max_range = i == kNumJoints - 1 ? kLastJointSamplingRangeRad : kMaxSamplingRangeRad;
    if (range <= 0.0 || range > max_range + kRangeSlackRad) {
      r.fail("sampling_lower_rad",
             joint + ": sampling range " + str(range) + " rad is outside (0, " + str(max_range) + "]");
    }
    if (config.sampling.lower[i] < config.limits.lower[i] || config.sampling.upper[i] > config.limits.upper[i]) {
      r.fail("sampling_lower_rad", joint + ": sampling range is not inside the joint limits");
    }
  }
  if (!config.limits.contains(config.home_rad)) r.fail("home_rad", "home configuration is outside the joint limits");
  if (config.urdf_path.empty()) r.fail("urdf", "must name the URDF file");
  if (Status status = top.finish(); !status) return Error{status.error()};

  if (config.urdf_path.front() != '/') {
    const size_t slash = file.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "." : file.substr(0, slash);
    config.urdf_path = dir + "/" + config.urdf_path;
  }
  return config;
}

Result<RobotConfig> loadRobotConfigFile(const std::string& file) {
  Result<YAML::Node> root = loadYamlFile(file);
  if (!root) return Error{root.error()};
  return loadRobotConfig(*root, file);
}

}  // namespace leaf_probe
