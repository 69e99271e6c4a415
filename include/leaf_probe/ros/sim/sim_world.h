// sim_world node (simulated hardware only, launch/sim_hardware.launch): the one authority over where the blocks of
// the simulated world stand. Every sim node that renders or scores the scene (sim_kinect, sim_profilometer,
// sim_auditor) loads the same scene file at start-up and follows this node's latched topic /sim_world/blocks
// (leaf_probe/SimBlocks: every block of the world, with a generation number): it rebuilds its world with those
// blocks and answers on /sim_world/applied (SimWorldFollower below).
//
// Service ~place_block (leaf_probe/SimPlaceBlock): the simulated operator places a block, either at an accuracy-test
// orientation (the nominal face of config/accuracy.yaml, with the operator's placement error of its `placement`
// section, the same model as the in-process test) or exactly at a given pose. The block is checked (buildScene)
// before it is published, and the call returns only when every follower (~followers) has taken it: from the
// caller's side the block moves atomically for the whole simulated world. The answer carries the world's truth (the
// placed block and its true face) for scoring; the pipeline never subscribes to any of it.
//
// Parameters: ~scene (name under config/scenes or a YAML path, as the sensors), ~accuracy_config
// (config/accuracy.yaml), ~followers (comma-separated node names, default "sim_kinect,sim_profilometer,sim_auditor"),
// ~apply_timeout_s (30).
#pragma once

#include <leaf_probe/SimBlock.h>
#include <leaf_probe/SimBlocks.h>
#include <leaf_probe/SimPlaceBlock.h>
#include <leaf_probe/SimWorldApplied.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/probing/accuracy_test.h"
#include "leaf_probe/sim/scene.h"
#include "leaf_probe/sim/simulated_accuracy.h"

namespace leaf_probe {

constexpr const char* kSimWorldBlocksTopic = "/sim_world/blocks";
constexpr const char* kSimWorldAppliedTopic = "/sim_world/applied";

leaf_probe::SimBlock toRosBlock(const BlockConfig& block);
BlockConfig fromRosBlock(const leaf_probe::SimBlock& msg);

/// The scene file a sim node's ~scene names (a name under config/scenes, or a path to a YAML file).
std::string sceneFileParam(ros::NodeHandle& pnh);

/// A sim node's side: follows /sim_world/blocks (~world_topic; "" = the node keeps its start-up scene) and calls
/// `apply` with the world's blocks in the subscriber's callback (the node's own callback queue, so a single-threaded
/// node needs no lock for what its callbacks share), then answers on /sim_world/applied.
class SimWorldFollower {
 public:
  using Apply = std::function<Status(const std::vector<BlockConfig>& blocks)>;
  SimWorldFollower(ros::NodeHandle& nh, ros::NodeHandle& pnh, Apply apply);

 private:
  void onBlocks(const leaf_probe::SimBlocks& msg);

  Apply apply_;
  ros::Subscriber sub_;
  ros::Publisher applied_pub_;
};

class SimWorldNode {
 public:
  SimWorldNode(ros::NodeHandle& nh, ros::NodeHandle& pnh);
  ~SimWorldNode();

 private:
  bool onPlace(leaf_probe::SimPlaceBlock::Request& req, leaf_probe::SimPlaceBlock::Response& res);
  void onApplied(const leaf_probe::SimWorldApplied& msg);

  SceneConfig scene_;
  AccuracyTestConfig accuracy_;
  AccuracyPlacementConfig placement_;
  std::mt19937 rng_;
  std::vector<std::string> followers_;
  double apply_timeout_s_ = 30.0;
  uint32_t generation_ = 0;
  ros::Publisher blocks_pub_;
  ros::ServiceServer place_srv_;
  // The answers come on their own queue and thread: the service callback waits for them.
  ros::CallbackQueue applied_queue_;
  std::unique_ptr<ros::AsyncSpinner> applied_spinner_;
  ros::Subscriber applied_sub_;
  std::mutex mutex_;
  std::condition_variable applied_cv_;
  std::map<std::string, leaf_probe::SimWorldApplied> applied_;  ///< node -> its latest answer
};

}  // namespace leaf_probe
