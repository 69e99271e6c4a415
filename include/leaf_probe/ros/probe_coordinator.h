// probe_coordinator node: the action `run_job` (leaf_probe/RunJobAction) runs a whole probing job and reports as it
// goes (feedback: stage, plant i of N, target k of M, counts, elapsed and remaining time; result: the summary and
// the results folder). Cancelling stops the arm and keeps every row written; a goal while a job runs is rejected.
//
// ~hardware selects what the job drives:
//  - "ros" (sim.launch, bringup.launch): the node suite, only through its topics, services and actions
//    (ur_driver, kinect_mapper, sweep_assembler; RosChamberHardware);
//  - "in_process": a simulated chamber inside this process (the fast path of scripts/demo, no other node); only
//    the sim_coordinator executable (ros/sim/sim_coordinator.h) has one. This node knows no simulator.
// With "ros", planning and leaf segmentation go through the prmce_planner and leaf_segmenter services
// (RosMotionPlanner, RosLeafSegmentation; ~planning / ~segmentation "in_process" keeps them in this node); probing-
// pose search and the exact validation of every path run in this node on the same core as probe_job.
//
// A simulation scores the job through the CoordinatorSimulation seam below (sim_coordinator: the sim_auditor's audit
// and probe scores, the world's error sources in summary.json); the product coordinator has none.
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

/// A whole job the coordinator hands to its simulation (~hardware in_process).
struct InProcessJob {
  JobSetupOptions options;  ///< from the goal and the node's parameters
  std::function<void(const JobStageEvent&)> stage;
  ProbeJobHooks observers;  ///< display hooks (job_markers): plants_found, plant_segmented, attempt_recorded
  /// Called with the job's hardware once it exists and with nullptr when the job has ended (abort() cancels it).
  std::function<void(ChamberHardware*)> hardware_ready;
};

/// What a simulated chamber adds to the coordinator: a job run in this process against it, and the truth a job over
/// ROS is scored with. The product coordinator runs without one; sim_coordinator (ros/sim/) plugs one in.
class CoordinatorSimulation {
 public:
  virtual ~CoordinatorSimulation() = default;
  /// What an in-process job runs against (the scene's name): the default of ~world.
  virtual std::string world() const = 0;
  virtual leaf_probe::RunJobResult runInProcess(const InProcessJob& job) = 0;
  /// Before a job over ROS runs: start the audit anew, put the world into summary.json (`context`), score each
  /// probe (`hooks.score`). An error stops the job before the arm moves.
  virtual Status prepareRosJob(const JobSetup& setup, RosChamberHardware& hardware, ProbeJobHooks& hooks,
                               JobRunContext& context) = 0;
};

class ProbeCoordinator {
 public:
  ProbeCoordinator(ros::NodeHandle& nh, ros::NodeHandle& pnh) : ProbeCoordinator(nh, pnh, nullptr) {}
  /// `simulation`: null for the product node (~hardware in_process is then refused).
  ProbeCoordinator(ros::NodeHandle& nh, ros::NodeHandle& pnh, std::unique_ptr<CoordinatorSimulation> simulation);
  ~ProbeCoordinator();

 private:
  using Server = actionlib::ActionServer<leaf_probe::RunJobAction>;
  void onGoal(Server::GoalHandle goal);
  void onCancel(Server::GoalHandle goal);
  void run(Server::GoalHandle goal);
  leaf_probe::RunJobResult runInProcess(const leaf_probe::RunJobGoal& goal, Server::GoalHandle& handle);
  leaf_probe::RunJobResult runOverRos(const leaf_probe::RunJobGoal& goal, Server::GoalHandle& handle);
  /// The job options a goal and the node's parameters give.
  void fillOptions(const leaf_probe::RunJobGoal& goal, JobSetupOptions& options);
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
  /// Display hooks: the job's plants, segmentations, attempts and executed paths into `job_markers`.
  ProbeJobHooks markerHooks();
  void startMarkers(const Eigen::Vector3d& tip_in_flange_m);
  void publishMarkers(bool force);
  void reportMarkerTimes();  ///< one log line: how often and how long job_markers took (then forgotten)

  ros::NodeHandle nh_;
  std::unique_ptr<CoordinatorSimulation> simulation_;  ///< null: the product node, no simulator
  std::string hardware_mode_ = "ros";
  std::string world_;    ///< ~world: what the job runs against, recorded with the results
  std::string chamber_;  ///< ~chamber: the chamber a study belongs to (default ~world)
  std::string config_dir_;
  std::string calibration_dir_;
  int roadmap_nodes_ = 0;
  int max_candidates_per_segment_ = 0;
  bool report_ = true;  ///< ~report: scripts/report at the end of each job
  RosChamberHardwareConfig ros_config_;
  std::string planning_mode_ = "service";      ///< ~planning: "service" (prmce_planner) or "in_process"
  std::string segmentation_mode_ = "service";  ///< ~segmentation: "service" (leaf_segmenter) or "in_process"
  RosJobServicesConfig services_config_;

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
