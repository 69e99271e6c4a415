// accuracy_runner node: the paper's probing-accuracy test (probing/accuracy_test.h, config/accuracy.yaml) through
// the node suite, the same routine as scripts/accuracy but over RosChamberHardware (ur_driver, kinect_mapper,
// sweep_assembler), so it runs unchanged against the mock hardware of launch/accuracy.launch sim:=true and on the
// robot (sim:=false, bringup's driver and sensors). Planning and face extraction run in this node.
// It runs every orientation x repeat once, writes accuracy.json and accuracy.txt into ~out_dir (and the Figure 13
// PNG with scripts/accuracy_figure), logs the table, and ends the node (~exit_when_done) or stays up.
//
// Scoring (AccuracyTruth): given by the simulation only (sim_accuracy_runner, ros/sim/sim_accuracy_runner.h: the
// simulated operator places the block, the simulated world says where the probe truly was); the routine itself only
// scans, fits and probes, and the pipeline's belief never scores itself. Without it (robot): probed, not scored (the
// operator measures, as in the paper).
//
// Operator prompt (~operator_prompt, default on without AccuracyTruth, i.e. on the robot): before each
// orientation the runner logs what to do ("place the block levelled and rotated about base y by +30 deg, then call
// `rosservice call /accuracy_runner/continue`"), publishes it on ~prompt (std_msgs/String, latched) and waits for
// the std_srvs/Trigger services ~continue or ~skip (that orientation is reported as skipped), or ~prompt_timeout_s
// (0 = wait for ever; then skipped "no answer"). Shutdown ends the wait.
//
// Parameters: ~out_dir (required, a new folder), ~orientations (e.g. "x0,y+30"; empty: accuracy.yaml), ~repeats
// (0: accuracy.yaml), ~config_dir, ~roadmap_nodes (0: planner.yaml), ~operator_prompt, ~prompt_timeout_s, ~figure
// (true), ~exit_when_done (true), ~instrument_service, ~connect_timeout_s (as probe_coordinator).
#pragma once

#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include <atomic>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "leaf_probe/probing/accuracy_test.h"
#include "leaf_probe/probing/operator_gate.h"
#include "leaf_probe/ros/ros_chamber_hardware.h"

namespace leaf_probe {

/// What the operator is asked before an orientation ("place the block levelled and rotated about base y by +30
/// deg ..., then call `rosservice call <continue_service>`").
std::string operatorInstruction(const AccuracyOrientation& orientation, const AccuracyTestConfig& config,
                                const std::string& continue_service, const std::string& skip_service);

/// The truth that scores the trials, from outside the pipeline: both set (a simulation) or both empty (the robot).
struct AccuracyTruth {
  /// The operator places the block at the orientation; its true face, or why it was not placed.
  std::function<Result<FaceTruth>(const AccuracyOrientation&)> place_block;
  /// The true probe tip and axis when the instrument fired at `stamp`; nullopt when unknown.
  std::function<std::optional<ProbeTruth>(const ros::Time& stamp)> true_probe;
};

class AccuracyRunnerNode {
 public:
  AccuracyRunnerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, AccuracyTruth truth = {});
  ~AccuracyRunnerNode();

 private:
  void run();
  Status runTest();
  /// The operator's turn before `orientation`: empty to go on, else why it is skipped ("" and stopping_ set: stop).
  std::string askOperator(const AccuracyOrientation& orientation, const AccuracyTestConfig& config);
  bool onContinue(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool onSkip(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);

  ros::NodeHandle nh_;
  std::string out_dir_;
  std::string config_dir_;
  std::vector<AccuracyOrientation> orientations_;
  int repeats_ = 0;
  int roadmap_nodes_ = 0;
  AccuracyTruth truth_;
  bool operator_prompt_ = false;
  double prompt_timeout_s_ = 0.0;
  OperatorGate gate_;
  ros::Publisher prompt_pub_;
  ros::ServiceServer continue_srv_, skip_srv_;
  bool figure_ = true;
  bool exit_when_done_ = true;
  RosChamberHardwareConfig hardware_config_;
  std::atomic<bool> stopping_{false};
  std::mutex hardware_mutex_;
  ChamberHardware* hardware_ = nullptr;  ///< while the test runs (to abort it on shutdown)
  std::thread worker_;
};

}  // namespace leaf_probe
