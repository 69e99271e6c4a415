// calibration_routine: the guided calibration routines as a ROS service against the simulated world. ~run_all
// (std_srvs/Trigger) moves the simulated arm through the TCP, hand-eye and profilometer pose sets, records the
// session folders under ~out_dir/sessions, solves them, writes ~out_dir/{tcp,kinect_handeye,profilometer}.yaml and
// calibration_report.json, and answers with the table against the world truth. The same session folders can be
// re-solved offline with the calibrate_* tools.
// Parameters: ~out_dir (required), ~config (config/sim.yaml: kinect, profilometer, world), ~robot
// (config/robot.yaml).
#pragma once

#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include "leaf_probe/sim/calibration_routines.h"

namespace leaf_probe {

class CalibrationRoutineNode {
 public:
  CalibrationRoutineNode(ros::NodeHandle& nh, ros::NodeHandle& pnh);

 private:
  bool runAll(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);

  CalibrationRoutineSetup setup_;
  CalibrationRoutineConfig config_;
  std::string out_dir_;
  ros::ServiceServer run_all_;
};

}  // namespace leaf_probe
