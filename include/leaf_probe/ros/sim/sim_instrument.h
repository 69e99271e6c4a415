// ROS shell of the simulated instrument (simulation only): serves ~measure (leaf_probe/Measure) with a reading of
// the TRUE leaf under the TRUE probe tip at the instant of the call (the fake controller's true joints, the world's
// true tip; sim/leaf_instrument.h), never the pipeline's belief or the request's pose: a test can then prove that
// the reading stored for a leaf came from that leaf. The tip on no leaf is a clear failure. Parameters: ~scene and
// ~config (a sim.yaml: the world) as the sim sensors, ~truth_joint_states, ~standoff_m (the probe's stand-off, 0.006).
#pragma once

#include <leaf_probe/Measure.h>
#include <ros/ros.h>

#include <memory>
#include <string>

#include "leaf_probe/ros/sim/sim_sensors.h"
#include "leaf_probe/sim/ground_truth.h"
#include "leaf_probe/sim/leaf_instrument.h"

namespace leaf_probe {

class SimInstrument {
 public:
  SimInstrument(ros::NodeHandle& nh, ros::NodeHandle& pnh);

 private:
  bool onMeasure(leaf_probe::Measure::Request& req, leaf_probe::Measure::Response& res);

  std::unique_ptr<SimWorld> world_;
  std::unique_ptr<TrueArm> arm_;
  std::unique_ptr<GroundTruth> truth_;
  std::unique_ptr<LeafInstrument> instrument_;  ///< null when the scene has no leaves
  std::string no_leaves_;                       ///< why there is no instrument
  double standoff_m_ = 0.006;
  unsigned readings_ = 0;
  ros::ServiceServer measure_srv_;
};

}  // namespace leaf_probe
