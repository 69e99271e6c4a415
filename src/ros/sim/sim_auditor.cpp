#include "leaf_probe/ros/sim/sim_auditor.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/ros/params.h"
#include "leaf_probe/ros/sim/sim_sensors.h"
#include "leaf_probe/sim/leaf_instrument.h"

namespace leaf_probe {

namespace {

constexpr int kJointStateQueue = 20000;  // never drop a true sample while a check runs (the gap would grow)

std::string stringParam(ros::NodeHandle& pnh, const std::string& key, const std::string& fallback) {
  std::string value;
  return pnh.getParam(key, value) && !value.empty() ? value : fallback;
}

/// The one section `section` of a YAML file; other top-level keys are errors unless listed in `others`.
YAML::Node sectionOf(const std::string& file, const std::string& section, const std::vector<std::string>& others) {
  auto root = loadYamlFile(file);
  if (!root) throw std::runtime_error(root.error());
  for (const auto& kv : *root) {
    const std::string key = kv.first.as<std::string>();
    if (key != section && std::find(others.begin(), others.end(), key) == others.end()) {
      throw std::runtime_error(file + ": unknown key '" + key + "'");
    }
  }
  return (*root)[section];
}

}  // namespace

SimAuditorNode::SimAuditorNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  const std::string scene_param = stringParam(pnh, "scene", "mockup_four_plants");
  const std::string scene_file = sceneFileOf(scene_param);
  auto scene_config = loadSceneFile(scene_file);
  if (!scene_config) throw std::runtime_error(scene_config.error());

  const std::string sim_file = configFilePath(pnh, "config", "sim.yaml");
  auto world = loadWorldConfig(sectionOf(sim_file, "world", {"kinect", "profilometer"}), sim_file);
  if (!world) throw std::runtime_error(world.error());
  world_ = *world;
  *scene_config = sceneOnWorldDay(pnh, *scene_config, world_);  // the same day as the sensors'
  const std::string auditor_file = configFilePath(pnh, "auditor_config", "sim_auditor.yaml");
  auto config = loadMotionAuditorConfig(sectionOf(auditor_file, "sim_auditor", {}), auditor_file);
  if (!config) throw std::runtime_error(config.error());
  config_ = *config;

  auto robot = loadRobotConfigFile(configFilePath(pnh, "robot_config", "robot.yaml"));
  if (!robot) throw std::runtime_error(robot.error());
  std::ifstream urdf_file(robot->urdf_path);
  std::stringstream urdf;
  urdf << urdf_file.rdbuf();
  auto arm = trueArmModel(urdf.str(), world_, robot->limits);
  if (!arm) throw std::runtime_error(arm.error());
  arm_ = std::move(*arm);
  if (auto s = setScene(*scene_config); !s) throw std::runtime_error(scene_file + ": " + s.error());
  // sim_world moved a block: later samples are audited and probes scored against the new world (same queue as
  // the joint states and the services, so no lock).
  follower_ = std::make_unique<SimWorldFollower>(nh, pnh, [this](const std::vector<BlockConfig>& blocks) {
    SceneConfig next = scene_.config;
    next.blocks = blocks;
    return setScene(next);
  });

  const std::string topic = stringParam(pnh, "truth_joint_states", "/fake_ur_controller/joint_states");
  sub_ = nh.subscribe(topic, kJointStateQueue, &SimAuditorNode::onJointState, this, ros::TransportHints().tcpNoDelay());
  report_srv_ = pnh.advertiseService("report", &SimAuditorNode::onReport, this);
  score_srv_ = pnh.advertiseService("score_probe", &SimAuditorNode::onScore, this);
  ROS_INFO_STREAM("sim_auditor: scene '" << scene_.config.name << "', true joints from " << nh.resolveName(topic)
                                         << ", " << surfaces_->points().size() << " true surface points, step "
                                         << config->max_step_m * 1e3 << " mm");
}

Status SimAuditorNode::setScene(const SceneConfig& config) {
  auto scene = buildScene(config);
  if (!scene) return Error{scene.error()};
  auto surfaces = TrueSurfaces::create(*scene, config_.surface_spacing_m);
  if (!surfaces) return Error{surfaces.error()};
  auto leaves = GroundTruth::create(*scene);
  // A scene without leaves (the accuracy test's block): probes are scored against every true surface.
  if (!leaves && scene->plant_count == 0) leaves = GroundTruth::create(*scene, true);
  if (!leaves) return Error{"ground truth: " + leaves.error()};
  if (auditor_) {
    auditor_->setScene(**surfaces, **leaves);
  } else {
    auditor_ = std::make_unique<MotionAuditor>(config_, *arm_, **surfaces, **leaves, world_);
  }
  scene_ = std::move(*scene);
  surfaces_ = std::move(*surfaces);
  leaves_ = std::move(*leaves);
  return Status::Ok();
}

void SimAuditorNode::onJointState(const sensor_msgs::JointState::ConstPtr& msg) {
  const auto q = jointsFromRos(*msg);
  if (!q) {
    ROS_WARN_STREAM_THROTTLE(5.0, "sim_auditor: true " << q.error());
    return;
  }
  const ros::Time stamp = msg->header.stamp.isZero() ? ros::Time::now() : msg->header.stamp;
  auditor_->addSample(stamp.toSec(), *q);
  const auto& contacts = auditor_->report().contacts;
  for (; contacts_logged_ < contacts.size(); ++contacts_logged_) {
    ROS_WARN_STREAM("sim_auditor: CONTACT in motion " << contacts[contacts_logged_].motion
                                                      << " at t = " << contacts[contacts_logged_].time_s
                                                      << " s: " << contacts[contacts_logged_].detail);
  }
}

bool SimAuditorNode::onReport(leaf_probe::SimAuditReport::Request& req, leaf_probe::SimAuditReport::Response& res) {
  const MotionAuditReport& r = auditor_->report();
  res.success = r.true_samples > 0;
  res.message = res.success ? "audited " + std::to_string(r.motions) + " motions, " +
                                  std::to_string(r.colliding_motions) + " with a contact"
                            : "no true joint state received yet";
  res.motions = static_cast<uint32_t>(r.motions);
  res.samples = static_cast<uint32_t>(r.samples);
  res.true_samples = static_cast<uint32_t>(r.true_samples);
  res.colliding_motions = static_cast<uint32_t>(r.colliding_motions);
  res.contact_samples = static_cast<uint32_t>(r.contact_samples);
  res.max_gap_s = r.max_gap_s;
  res.max_step_m = r.max_step_m;
  res.audited_s = r.last_s - r.first_s;
  for (const AuditContact& c : r.contacts) {
    res.contacts.push_back("motion " + std::to_string(c.motion) + " at t = " + std::to_string(c.time_s) +
                           " s: " + c.detail);
  }
  if (req.reset) {
    auditor_->resetCounts();
    contacts_logged_ = 0;
  }
  return true;
}

bool SimAuditorNode::onScore(leaf_probe::SimScoreProbe::Request& req, leaf_probe::SimScoreProbe::Response& res) {
  ProbeSpec spec;
  spec.standoff_m = req.standoff_m;
  spec.approach_angle_deg = req.approach_angle_deg;
  if (const auto q = auditor_->jointsAt(req.stamp.toSec())) {
    const Isometry T_base_flange = arm_->framesInBase(*q)[kNumFrames - 1];
    const Eigen::Vector3d tip = T_base_flange * world_.tip_in_flange_m;
    const Eigen::Vector3d axis = T_base_flange.linear().col(2);
    res.tip_known = true;
    res.true_tip_m = toRosPoint(tip);
    res.true_axis = toRosVector(axis);
    // The leaf the instrument read, as the in-process job scores it: proves a stored reading's leaf is its own.
    if (leaves_) {
      const LeafInstrument instrument(*leaves_, world_.seed);
      if (auto leaf = instrument.leafUnderTip(tip, axis, spec.standoff_m)) res.true_leaf = leaf->label_name;
    }
  }
  auto score = auditor_->scoreProbe(req.stamp.toSec(), Eigen::Vector3d(req.target.x, req.target.y, req.target.z), spec);
  res.success = score.ok();
  if (!score) {
    res.message = score.error();
    return true;
  }
  res.position_error_m = score->position_error_m;
  res.angle_error_deg = score->angle_error_deg;
  res.message = "scored";
  return true;
}

}  // namespace leaf_probe
