// sim_auditor node (simulated hardware only, launch/sim_hardware.launch): the contact audit of the arm's TRUE
// executed motion and the probing error against the true scene, for the ROS path of a simulated job. It subscribes
// to the fake controller's joint states (the arm's truth, not the driver's report), checks every sample, finely
// interpolated, with the true robot geometry against every true surface (core: MotionAuditor, sim/motion_audit.h),
// and answers
//  - `~report` (leaf_probe/SimAuditReport): motions, checked samples, contacts and what each touched; reset on request;
//  - `~score_probe` (leaf_probe/SimScoreProbe): the probe's true position and angle error at a given instant.
// The probe_coordinator of sim.launch asks both (its ~audit_service, ~score_service); the pipeline never sees the
// truth otherwise.
//
// Parameters: ~scene (name of config/scenes or a path; default mockup_four_plants), ~config (sim.yaml: the world's
// true mounts), ~auditor_config (sim_auditor.yaml), ~robot_config (robot.yaml: URDF and joint limits),
// ~truth_joint_states (default /fake_ur_controller/joint_states), ~world_topic (/sim_world/blocks: the blocks it
// follows, ros/sim_world.h; "" = the start-up scene only).
#pragma once

#include <leaf_probe/SimAuditReport.h>
#include <leaf_probe/SimScoreProbe.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>

#include <memory>

#include "leaf_probe/ros/sim/sim_world.h"
#include "leaf_probe/sim/motion_audit.h"

namespace leaf_probe {

class SimAuditorNode {
 public:
  SimAuditorNode(ros::NodeHandle& nh, ros::NodeHandle& pnh);

 private:
  void onJointState(const sensor_msgs::JointState::ConstPtr& msg);
  bool onReport(leaf_probe::SimAuditReport::Request& req, leaf_probe::SimAuditReport::Response& res);
  bool onScore(leaf_probe::SimScoreProbe::Request& req, leaf_probe::SimScoreProbe::Response& res);
  /// Builds the true scene, its surfaces and leaves from `config` and points the auditor at them.
  Status setScene(const SceneConfig& config);

  MotionAuditorConfig config_;
  Scene scene_;
  WorldConfig world_;
  std::unique_ptr<CollisionModelArm> arm_;
  std::unique_ptr<TrueSurfaces> surfaces_;
  std::unique_ptr<GroundTruth> leaves_;
  std::unique_ptr<MotionAuditor> auditor_;
  size_t contacts_logged_ = 0;
  ros::Subscriber sub_;
  ros::ServiceServer report_srv_, score_srv_;
  std::unique_ptr<SimWorldFollower> follower_;  ///< sim_world's blocks
};

}  // namespace leaf_probe
