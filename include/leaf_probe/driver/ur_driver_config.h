// Configuration of the ur_driver node's core: the client (addresses, ports, timeouts, state interface), the motion
// parameters of the programs it sends, the path checks, and how a goal is judged done. config/ur_driver.yaml.
#pragma once

#include <string>

#include "leaf_probe/common/result.h"
#include "leaf_probe/driver/ur_client.h"
#include "leaf_probe/driver/ur_script.h"

namespace YAML {
class Node;
}

namespace leaf_probe {

struct UrDriverConfig {
  UrClientConfig client;
  ur::MotionParameters motion;
  ur::PathLimits limits;
  double stale_after_s = 0.1;        // a state older than this blocks motion (NOT_READY) / fails a goal
  double goal_tolerance_rad = 1e-3;  // max |q - q_last| for success
  double still_speed_rad_s = 0.005;  // max |qd| for "the arm is still"
  int settle_samples = 3;            // consecutive converged-and-still states needed
  double dense_step_rad = 0.02;      // MODE_AUTO: servoj when every step is below this ...
  int dense_min_waypoints = 10;      // ... and the path has at least this many waypoints
  double timeout_factor = 2.0;       // goal timeout = factor x estimated duration + margin
  double timeout_margin_s = 5.0;
  double program_start_timeout_s = 1.0;  // the controller must report the program running within this
  double status_rate_hz = 10.0;          // robot_status and diagnostics
};

Result<UrDriverConfig> loadUrDriverConfig(const YAML::Node& node, const std::string& file);

}  // namespace leaf_probe
