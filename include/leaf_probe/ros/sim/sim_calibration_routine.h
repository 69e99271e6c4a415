// sim_calibration_routine: the calibration routines in simulation.
//
// ~mode "simulated_world" (default): against the in-process simulated world (sim/calibration_routines.h). ~run_all
// (std_srvs/Trigger) moves the simulated arm through the TCP, hand-eye and profilometer pose sets, records the
// session folders under ~out_dir/sessions, solves them, writes ~out_dir/{tcp,kinect_handeye,profilometer}.yaml and
// calibration_report.json, and answers with the table against the world truth.
// Parameters: ~out_dir (required), ~config (config/sim.yaml: kinect, profilometer, world), ~robot
// (config/robot.yaml).
//
// ~mode "driver": the product's calibration_routine (ros/calibration_routine_node.h) through ur_driver, its results
// also compared with ~world_truth (a config/sim.yaml whose world the fake controller and the sim sensors follow;
// "": none) in its answers and in ~out_dir/calibration_report.json.
#pragma once

#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include <memory>

#include "leaf_probe/ros/calibration_routine_node.h"
#include "leaf_probe/sim/calibration_routines.h"

namespace leaf_probe {

class SimCalibrationRoutineNode {
 public:
  SimCalibrationRoutineNode(ros::NodeHandle& nh, ros::NodeHandle& pnh);

 private:
  bool runAll(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);

  std::unique_ptr<CalibrationRoutineNode> driver_;  ///< ~mode driver
  // ~mode simulated_world
  std::unique_ptr<CollisionModelArm> arm_;
  CalibrationRoutineSetup setup_;
  CalibrationRoutineConfig config_;
  std::string out_dir_;
  ros::ServiceServer run_all_;
};

}  // namespace leaf_probe
