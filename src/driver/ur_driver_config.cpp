#include "leaf_probe/driver/ur_driver_config.h"

#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {

Result<UrDriverConfig> loadUrDriverConfig(const YAML::Node& node, const std::string& file) {
  UrDriverConfig c;
  YamlReader r(node, file, "ur_driver");
  UrClientConfig& k = c.client;
  r.read("robot_ip", k.robot_ip);
  r.read("urscript_port", k.urscript_port, 1, 65535);
  r.read("realtime_port", k.realtime_port, 1, 65535);
  r.read("rtde_port", k.rtde_port, 1, 65535);
  r.read("dashboard_port", k.dashboard_port, 1, 65535);
  std::string interface = "realtime";
  r.readEnum("state_interface", interface, {"realtime", "rtde"});
  k.state_interface = interface == "rtde" ? UrStateInterface::kRtde : UrStateInterface::kRealtime;
  r.read("connect_timeout_s", k.connect_timeout_s, 0.01, 60.0);
  r.read("receive_timeout_s", k.receive_timeout_s, 0.01, 60.0);
  r.read("reconnect_min_s", k.reconnect_min_s, 0.001, 60.0);
  r.read("reconnect_max_s", k.reconnect_max_s, 0.001, 600.0);
  if (k.reconnect_max_s < k.reconnect_min_s) r.fail("reconnect_max_s", "must be >= reconnect_min_s");
  r.read("dashboard_timeout_s", k.dashboard_timeout_s, 0.01, 60.0);
  r.read("rtde_frequency_hz", k.rtde_frequency_hz, 1.0, 500.0);

  ur::MotionParameters& m = c.motion;
  r.read("joint_speed_rad_s", m.joint_speed_rad_s, 0.001, 3.2);
  r.read("joint_acceleration_rad_s2", m.joint_acceleration_rad_s2, 0.001, 40.0);
  r.read("blend_radius_m", m.blend_radius_m, 0.0, 0.5);
  r.read("blend_reach_m_per_rad", m.blend_reach_m_per_rad, 0.0, 2.0);
  r.read("servo_speed_rad_s", m.servo_speed_rad_s, 0.001, 3.2);
  r.read("servo_min_step_s", m.servo_min_step_s, 0.002, 1.0);
  r.read("servo_lookahead_s", m.servo_lookahead_s, 0.03, 0.2);
  r.read("servo_gain", m.servo_gain, 100.0, 2000.0);
  r.read("stop_acceleration_rad_s2", m.stop_acceleration_rad_s2, 0.1, 40.0);
  r.read("tool_speed_m_s", m.tool_speed_m_s, 0.001, 3.0);
  r.read("tool_acceleration_m_s2", m.tool_acceleration_m_s2, 0.001, 15.0);

  std::array<double, kNumJoints> lower{}, upper{};
  for (int i = 0; i < kNumJoints; ++i) {
    lower[i] = c.limits.lower_rad[i];
    upper[i] = c.limits.upper_rad[i];
  }
  r.read("joint_lower_rad", lower);
  r.read("joint_upper_rad", upper);
  for (int i = 0; i < kNumJoints; ++i) {
    if (!(lower[i] < upper[i])) r.fail("joint_lower_rad", "every lower limit must be below its upper limit");
    c.limits.lower_rad[i] = lower[i];
    c.limits.upper_rad[i] = upper[i];
  }
  r.read("max_waypoint_jump_rad", c.limits.max_waypoint_jump_rad, 0.001, 12.6);
  r.read("start_tolerance_rad", c.limits.start_tolerance_rad, 0.0, 1.0);

  r.read("stale_after_s", c.stale_after_s, 0.001, 10.0);
  r.read("goal_tolerance_rad", c.goal_tolerance_rad, 1e-6, 0.5);
  r.read("still_speed_rad_s", c.still_speed_rad_s, 1e-6, 1.0);
  r.read("settle_samples", c.settle_samples, 1, 1000);
  r.read("dense_step_rad", c.dense_step_rad, 0.0, 1.0);
  r.read("dense_min_waypoints", c.dense_min_waypoints, 2, 1000000);
  r.read("timeout_factor", c.timeout_factor, 1.0, 100.0);
  r.read("timeout_margin_s", c.timeout_margin_s, 0.0, 600.0);
  r.read("program_start_timeout_s", c.program_start_timeout_s, 0.05, 60.0);
  r.read("status_rate_hz", c.status_rate_hz, 0.1, 1000.0);
  if (auto s = r.finish(); !s) return Error{s.error()};
  return c;
}

}  // namespace leaf_probe
