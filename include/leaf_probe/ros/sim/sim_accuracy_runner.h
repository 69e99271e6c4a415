// sim_accuracy_runner: the product's accuracy_runner (ros/accuracy_runner_node.h) with the simulation's truth to score
// it (launch/accuracy.launch sim:=true starts it under the name accuracy_runner).
//
// Before each orientation the simulated operator places the block (~place_block_service, default
// /sim_world/place_block: the nominal face of accuracy.yaml with the operator's placement error, ros/sim/sim_world.h);
// every sim node renders and scores the new block when the call returns. The answer's true face and
// ~score_service (default /sim_auditor/score_probe: the TRUE probe tip and axis when the instrument fired) score the
// trials. Every other parameter is accuracy_runner's.
#pragma once

#include <ros/ros.h>

#include <memory>
#include <string>

#include "leaf_probe/ros/accuracy_runner_node.h"

namespace leaf_probe {

/// The simulation's truth over its services: place_block calls `place_block_service` (waiting up to 60 s for it),
/// true_probe calls `score_service`.
AccuracyTruth simulatedAccuracyTruth(ros::NodeHandle& nh, const std::string& place_block_service,
                                     const std::string& score_service);

class SimAccuracyRunnerNode {
 public:
  SimAccuracyRunnerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh);

 private:
  std::unique_ptr<AccuracyRunnerNode> runner_;
};

}  // namespace leaf_probe
