#include "leaf_probe/ros/sim/sim_world.h"

#include <ros/package.h>

#include <algorithm>
#include <chrono>
#include <sstream>
#include <stdexcept>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/ros/params.h"

namespace leaf_probe {

namespace {

constexpr double kMaxApplyTimeoutS = 600.0;
constexpr const char* kDefaultBlockName = "calibration_block";

std::string stringParam(ros::NodeHandle& pnh, const std::string& key, const std::string& fallback) {
  std::string value;
  return pnh.getParam(key, value) && !value.empty() ? value : fallback;
}

}  // namespace

leaf_probe::SimBlock toRosBlock(const BlockConfig& block) {
  leaf_probe::SimBlock msg;
  msg.name = block.name;
  msg.size_m = toRosVector(block.size_m);
  msg.centre_m = toRosPoint(block.centre_m);
  msg.rpy_deg = toRosVector(block.rpy_deg);
  return msg;
}

BlockConfig fromRosBlock(const leaf_probe::SimBlock& msg) {
  BlockConfig block;
  block.name = msg.name;
  block.size_m = fromRos(msg.size_m);
  block.centre_m = fromRos(msg.centre_m);
  block.rpy_deg = fromRos(msg.rpy_deg);
  return block;
}

std::string sceneFileParam(ros::NodeHandle& pnh) {
  const std::string scene_param = stringParam(pnh, "scene", "mockup_four_plants");
  const bool is_path = scene_param.find('/') != std::string::npos || scene_param.find(".yaml") != std::string::npos;
  return is_path ? scene_param : configFilePath(pnh, "scene_file", "scenes/" + scene_param + ".yaml");
}

SimWorldFollower::SimWorldFollower(ros::NodeHandle& nh, ros::NodeHandle& pnh, Apply apply) : apply_(std::move(apply)) {
  const std::string topic = pnh.param<std::string>("world_topic", kSimWorldBlocksTopic);
  if (topic.empty()) return;
  applied_pub_ = nh.advertise<leaf_probe::SimWorldApplied>(kSimWorldAppliedTopic, 10);
  sub_ = nh.subscribe(topic, 1, &SimWorldFollower::onBlocks, this);
}

void SimWorldFollower::onBlocks(const leaf_probe::SimBlocks& msg) {
  std::vector<BlockConfig> blocks;
  for (const auto& b : msg.blocks) blocks.push_back(fromRosBlock(b));
  const auto started = std::chrono::steady_clock::now();
  Status status = Status::Ok();
  try {
    status = apply_(blocks);
  } catch (const std::exception& e) {
    status = Error{e.what()};
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  leaf_probe::SimWorldApplied answer;
  answer.node = ros::this_node::getName();
  answer.generation = msg.generation;
  answer.success = status.ok();
  answer.message = status.ok() ? std::to_string(blocks.size()) + " blocks in the world (" +
                                     std::to_string(static_cast<int>(ms)) + " ms)"
                               : status.error();
  if (status.ok()) {
    ROS_INFO_STREAM(answer.node << ": world generation " << msg.generation << ": " << answer.message);
  } else {
    ROS_ERROR_STREAM(answer.node << ": world generation " << msg.generation << " not taken: " << answer.message);
  }
  // A follower that has just started may not be connected to sim_world's subscription yet: wait a moment for it
  // (place_block waits for this answer).
  constexpr int kConnectPolls = 40;
  for (int i = 0; i < kConnectPolls && applied_pub_.getNumSubscribers() == 0 && ros::ok(); ++i) {
    ros::WallDuration(0.05).sleep();
  }
  applied_pub_.publish(answer);
}

SimWorldNode::SimWorldNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  const std::string scene_file = sceneFileParam(pnh);
  auto scene = loadSceneFile(scene_file);
  if (!scene) throw std::runtime_error(scene.error());
  scene_ = *scene;
  const std::string accuracy_file = configFilePath(pnh, "accuracy_config", "accuracy.yaml");
  auto yaml = loadYamlFile(accuracy_file);
  if (!yaml) throw std::runtime_error(yaml.error());
  auto accuracy = loadAccuracyTestConfig((*yaml)["accuracy"], accuracy_file);
  if (!accuracy) throw std::runtime_error(accuracy.error());
  accuracy_ = *accuracy;
  auto placement = loadAccuracyPlacementConfig((*yaml)["placement"], accuracy_file);
  if (!placement) throw std::runtime_error(placement.error());
  placement_ = *placement;
  rng_.seed(placement_.seed);
  std::stringstream list(stringParam(pnh, "followers", "sim_kinect,sim_profilometer,sim_auditor"));
  for (std::string item; std::getline(list, item, ',');) {
    if (!item.empty()) followers_.push_back(ros::names::resolve(item));
  }
  auto timeout = doubleParam(pnh, "apply_timeout_s", apply_timeout_s_, 0.1, kMaxApplyTimeoutS);
  if (!timeout) throw std::runtime_error(timeout.error());
  apply_timeout_s_ = *timeout;

  ros::NodeHandle applied_nh(nh);
  applied_nh.setCallbackQueue(&applied_queue_);
  applied_sub_ = applied_nh.subscribe(kSimWorldAppliedTopic, 50, &SimWorldNode::onApplied, this);
  applied_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &applied_queue_);
  applied_spinner_->start();
  blocks_pub_ = nh.advertise<leaf_probe::SimBlocks>(kSimWorldBlocksTopic, 1, /*latch=*/true);
  place_srv_ = pnh.advertiseService("place_block", &SimWorldNode::onPlace, this);
  std::string names;
  for (const auto& f : followers_) names += (names.empty() ? "" : ", ") + f;
  ROS_INFO_STREAM("sim_world: scene '" << scene_.name << "' (" << scene_file << "), " << scene_.blocks.size()
                                       << " blocks; followers " << names);
}

SimWorldNode::~SimWorldNode() {
  if (applied_spinner_) applied_spinner_->stop();
}

void SimWorldNode::onApplied(const leaf_probe::SimWorldApplied& msg) {
  std::lock_guard<std::mutex> lock(mutex_);
  applied_[msg.node] = msg;
  applied_cv_.notify_all();
}

bool SimWorldNode::onPlace(leaf_probe::SimPlaceBlock::Request& req, leaf_probe::SimPlaceBlock::Response& res) {
  auto fail = [&](const std::string& message) {
    res.success = false;
    res.message = message;
    ROS_ERROR_STREAM("sim_world: place_block: " << message);
    return true;
  };
  // Which block: the named one, else the scene's only one; a name the scene lacks adds a block.
  std::string name = req.block;
  if (name.empty()) {
    if (scene_.blocks.size() > 1)
      return fail("the scene has " + std::to_string(scene_.blocks.size()) + " blocks: name the one to place");
    name = scene_.blocks.empty() ? kDefaultBlockName : scene_.blocks.front().name;
  }
  BlockConfig block;
  if (!req.orientation.empty()) {
    auto orientation = parseOrientation(req.orientation);
    if (!orientation) return fail(orientation.error());
    const Isometry nominal = nominalFacePose(accuracy_, *orientation);
    block = accuracyBlock(accuracy_, req.exact ? nominal : placeFace(nominal, placement_, rng_), name);
  } else {
    block = fromRosBlock(req.pose);
    block.name = name;
    if (!(block.size_m.array() > 0.0).all() || !block.size_m.allFinite() || !block.centre_m.allFinite() ||
        !block.rpy_deg.allFinite()) {
      return fail("pose: size_m must be positive and every value finite");
    }
  }
  SceneConfig next = scene_;
  auto it = std::find_if(next.blocks.begin(), next.blocks.end(), [&](const BlockConfig& b) { return b.name == name; });
  if (it == next.blocks.end()) {
    next.blocks.push_back(block);
  } else {
    *it = block;
  }
  if (auto built = buildScene(next); !built) return fail("block '" + name + "': " + built.error());

  leaf_probe::SimBlocks msg;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    msg.generation = ++generation_;
  }
  for (const BlockConfig& b : next.blocks) msg.blocks.push_back(toRosBlock(b));
  blocks_pub_.publish(msg);
  // Atomic for the caller: every follower has rebuilt its world before the answer.
  std::vector<std::string> missing, failed;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(apply_timeout_s_);
    auto pending = [&]() {
      missing.clear();
      failed.clear();
      for (const std::string& f : followers_) {
        auto a = applied_.find(f);
        if (a == applied_.end() || a->second.generation != msg.generation) {
          missing.push_back(f);
        } else if (!a->second.success) {
          failed.push_back(f + ": " + a->second.message);
        }
      }
      return !missing.empty();
    };
    while (pending() && ros::ok() && std::chrono::steady_clock::now() < deadline) {
      applied_cv_.wait_for(lock, std::chrono::milliseconds(100));
    }
  }
  res.generation = msg.generation;
  if (!failed.empty() || !missing.empty()) {
    std::string why;
    for (const auto& f : failed) why += (why.empty() ? "" : "; ") + f;
    for (const auto& m : missing) {
      why += (why.empty() ? "" : "; ") + m + " did not answer within " + std::to_string(apply_timeout_s_) + " s";
    }
    // The world is now inconsistent (some nodes moved the block): say so; a later place_block can mend it.
    return fail("generation " + std::to_string(msg.generation) + " not taken by every sim node: " + why);
  }
  scene_ = next;
  const FaceTruth face = blockFaceTruth(block);
  res.success = true;
  res.placed = toRosBlock(block);
  res.face_centroid_m = toRosPoint(face.centroid_m);
  res.face_normal = toRosVector(face.normal);
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(4);
  os << "block '" << name << "' at (" << block.centre_m.x() << ", " << block.centre_m.y() << ", " << block.centre_m.z()
     << ") m, rpy (" << block.rpy_deg.x() << ", " << block.rpy_deg.y() << ", " << block.rpy_deg.z()
     << ") deg; generation " << msg.generation << " taken by " << followers_.size() << " sim nodes";
  res.message = os.str();
  ROS_INFO_STREAM("sim_world: " << res.message);
  return true;
}

}  // namespace leaf_probe
