// accuracy_runner node: the paper's probing-accuracy test (probing/accuracy_test.h, config/accuracy.yaml) through
// the node suite, the same routine as scripts/accuracy but over RosChamberHardware (ur_driver, kinect_mapper,
// sweep_assembler), so it runs unchanged against the mock hardware of launch/accuracy.launch sim:=true and on the
// robot (sim:=false, bringup's driver and sensors). Planning and face extraction run in this node.
// It runs every orientation x repeat once, writes accuracy.json and accuracy.txt into ~out_dir (and the Figure 13
// PNG with scripts/accuracy_figure), logs the table, and ends the node (~exit_when_done) or stays up.
//
// Scoring (simulation only): ~score_service (sim_auditor/score_probe) gives the TRUE probe tip and axis at the
// instant of the measurement; ~truth_scene (the scene file the simulated sensors render) gives the TRUE face. Both
// come from the simulated world; the pipeline's belief never scores itself. Unset (robot): probed, not scored (the
// operator measures, as in the paper).
//
// Parameters: ~out_dir (required, a new folder), ~orientations (e.g. "x0,y+30"; empty: accuracy.yaml), ~repeats
// (0: accuracy.yaml), ~config_dir, ~roadmap_nodes (0: planner.yaml), ~score_service, ~truth_scene, ~figure (true),
// ~exit_when_done (true), ~instrument_service, ~connect_timeout_s (as probe_coordinator).
#pragma once

#include <ros/ros.h>

#include <atomic>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "leaf_probe/probing/accuracy_test.h"
#include "leaf_probe/ros/ros_chamber_hardware.h"

namespace leaf_probe {

/// The true face of the block named `block` (empty: the scene's only block) in a scene file: the block's top face
/// (its +z side) as buildScene places it.
Result<FaceTruth> faceTruthFromScene(const std::string& scene_file, const std::string& block = "");

class AccuracyRunnerNode {
 public:
  AccuracyRunnerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh);
  ~AccuracyRunnerNode();

 private:
  void run();
  Status runTest();
  std::optional<ProbeTruth> trueProbe(const ros::Time& stamp);

  ros::NodeHandle nh_;
  std::string out_dir_;
  std::string config_dir_;
  std::vector<AccuracyOrientation> orientations_;
  int repeats_ = 0;
  int roadmap_nodes_ = 0;
  std::string score_service_;
  std::string truth_scene_;
  bool figure_ = true;
  bool exit_when_done_ = true;
  RosChamberHardwareConfig hardware_config_;
  std::atomic<bool> stopping_{false};
  std::mutex hardware_mutex_;
  ChamberHardware* hardware_ = nullptr;  ///< while the test runs (to abort it on shutdown)
  std::thread worker_;
};

}  // namespace leaf_probe
