// probe_coordinator node: the action `run_job` (leaf_probe/RunJobAction) runs a whole probing job and reports as it
// goes (feedback: stage, plant i of N, target k of M, counts, elapsed and remaining time; result: the summary and
// the results folder). Cancelling stops the arm and keeps every row written; a goal while a job runs is rejected.
//
// ~hardware selects what the job drives:
//  - "ros" (sim.launch, bringup.launch): the node suite, only through its topics, services and actions
//    (ur_driver, kinect_mapper, sweep_assembler; RosChamberHardware);
//  - "in_process": the simulated chamber inside this process (the fast path of scripts/demo, no other node).
// With "ros", planning and leaf segmentation go through the prmce_planner and leaf_segmenter services
// (RosMotionPlanner, RosLeafSegmentation; ~planning / ~segmentation "in_process" keeps them in this node); probing-
// pose search and the exact validation of every path run in this node on the same core as probe_job.
//
// In simulation (sim.launch only) ~audit_service and ~score_service name the sim_auditor's services: the audit is
// reset when a job starts and fetched when it ends (summary "audit": motions of the true arm, contacts), and every
// probe is scored at the instant the instrument fired (summary "probing_error"). Unset (bringup.launch): no audit.
#pragma once

#include <actionlib/server/action_server.h>
#include <leaf_probe/JobProgress.h>
#include <leaf_probe/RunJobAction.h>
#include <ros/ros.h>

#include <atomic>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "leaf_probe/probing/chamber_hardware.h"
#include "leaf_probe/probing/job_markers.h"
#include "leaf_probe/probing/job_report.h"
#include "leaf_probe/probing/job_setup.h"
#include "leaf_probe/probing/probe_job.h"
#include "leaf_probe/ros/ros_chamber_hardware.h"
#include "leaf_probe/ros/ros_job_services.h"

namespace leaf_probe {

class ProbeCoordinator {
 public:
  ProbeCoordinator(ros::NodeHandle& nh, ros::NodeHandle& pnh);
  ~ProbeCoordinator();

 private:
  using Server = actionlib::ActionServer<leaf_probe::RunJobAction>;
  void onGoal(Server::GoalHandle goal);
  void onCancel(Server::GoalHandle goal);
  void run(Server::GoalHandle goal);
  leaf_probe::RunJobResult runInProcess(const leaf_probe::RunJobGoal& goal, Server::GoalHandle& handle);
  leaf_probe::RunJobResult runOverRos(const leaf_probe::RunJobGoal& goal, Server::GoalHandle& handle);
  /// The job options a goal and the node's parameters give (SimulatedJobOptions or JobSetupOptions).
  template <typename Options>
  void fillOptions(const leaf_probe::RunJobGoal& goal, Options& options);
  /// ros: the planner and segmenter services the job uses (null: in this node), connected before the job starts.
  struct JobServices {
    std::unique_ptr<RosMotionPlanner> planner;
    std::unique_ptr<RosLeafSegmentation> segmentation;
  };
  Status connectJobServices(JobServices& services);
  Status useJobServices(JobServices& services, JobSetup& setup);
  void reportTransport(const JobServices& services, JobSetup& setup);
  void progress(const std::string& text);
  void stageEvent(const JobStageEvent& event, Server::GoalHandle& handle);
  /// The sim_auditor's counts start anew (a job starts); fails when ~audit_service does not answer.
  Status resetAudit();
  /// The sim_auditor's counts since resetAudit() into `audit`; every contact goes to the job's progress.
  void fetchAudit(JobAudit& audit, const std::function<void(const std::string&)>& say);
  /// Scores `attempt` at `stamp` (the measurement) through ~score_service; a failure is noted in its reason.
  void scoreProbe(ProbeAttempt& attempt, const ros::Time& stamp, const ProbeSpec& spec);
  /// Display hooks: the job's plants, segmentations, attempts and executed paths into `job_markers`.
  ProbeJobHooks markerHooks();
  void startMarkers(const Eigen::Vector3d& tip_in_flange_m);
  void publishMarkers(bool force);
  void reportMarkerTimes();  ///< one log line: how often and how long job_markers took (then forgotten)

  ros::NodeHandle nh_;
  std::string hardware_mode_ = "ros";
  std::string scene_ = "mockup_four_plants";  ///< in_process: the simulated scene
  std::string world_;
  std::string chamber_;      ///< ~chamber: the chamber a study belongs to (default ~world)                         ///<
                             ///< ros: what the job runs against, recorded with the results
  std::string world_truth_;  ///< ros, simulation: the sim.yaml whose world goes into summary.json
  bool world_encoders_ = true;  ///< false: its encoder errors are not in force (exact fake encoders)
  std::string config_dir_;
  int roadmap_nodes_ = 0;
  int max_candidates_per_segment_ = 0;
  bool report_ = true;  ///< ~report: scripts/report at the end of each job
  RosChamberHardwareConfig ros_config_;
  std::string planning_mode_ = "service";      ///< ~planning: "service" (prmce_planner) or "in_process"
  std::string segmentation_mode_ = "service";  ///< ~segmentation: "service" (leaf_segmenter) or "in_process"
  RosJobServicesConfig services_config_;
  std::string audit_service_;  ///< ~audit_service: sim_auditor's report (simulation only); empty = none
  std::string score_service_;  ///< ~score_service: sim_auditor's score_probe (simulation only); empty = none

  Server server_;
  ros::Publisher progress_pub_;
  std::thread worker_;
  std::atomic<bool> running_{false};
  std::mutex hardware_mutex_;
  ChamberHardware* hardware_ = nullptr;  ///< the running job's hardware (to abort it)
  bool cancel_requested_ = false;
  ros::WallTime started_;
  ros::WallTime probing_started_;
  bool probing_seen_ = false;
  JobStageEvent last_event_;
  std::string last_outcome_;  ///< the last "probing: segment k/N ..." line (feedback last_outcome)
  uint32_t steps_ = 0;

  // job_markers (latched): what the running or last job showed, republished at most every markers_period_s_.
  ros::Publisher markers_pub_;
  ros::WallTimer markers_timer_;
  std::mutex markers_mutex_;
  JobMarkers markers_;
  bool markers_dirty_ = false;
  double markers_period_s_ = 0.5;
  std::vector<double> markers_publish_ms_;                         ///< wall time of each publish of this job
  Eigen::Vector3d cad_tip_in_flange_m_ = Eigen::Vector3d::Zero();  ///< the URDF's (in_process: no calibration here)
};

}  // namespace leaf_probe
