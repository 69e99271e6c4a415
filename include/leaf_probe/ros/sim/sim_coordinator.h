// sim_coordinator: the product's probe_coordinator (ros/probe_coordinator.h) with a simulated chamber plugged into
// its CoordinatorSimulation seam. It is what sim.launch runs; the job's code path is the product's.
//  - ~hardware in_process: the whole job in this process against the simulated chamber of ~scene (the fast path
//    of scripts/demo); a job succeeds only when the simulation's audit found no contact.
//  - ~hardware ros: ~audit_service and ~score_service name the sim_auditor's services. The audit is reset when a
//    job starts and fetched when it ends (summary "audit": motions of the true arm, contacts); every probe is scored
//    at the instant the instrument fired (summary "probing_error"). ~world_truth is the sim.yaml whose world (the
//    error sources in force) goes into summary.json; ~world_encoders false: the fake encoders are exact.
//    ~score_scene (a scene name or file) and ~world_day: the true scene the sim nodes render (with ~world_truth's
//    world on that day), against which the job's leaf coverage is scored (summary "true leaves", as in process).
#pragma once

#include <ros/ros.h>

#include <memory>
#include <string>

#include "leaf_probe/ros/probe_coordinator.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {

class SimulatedChamberForCoordinator : public CoordinatorSimulation {
 public:
  SimulatedChamberForCoordinator(ros::NodeHandle& nh, ros::NodeHandle& pnh);
  std::string world() const override { return scene_; }
  leaf_probe::RunJobResult runInProcess(const InProcessJob& job) override;
  Status prepareRosJob(const JobSetup& setup, RosChamberHardware& hardware, ProbeJobHooks& hooks,
                       JobRunContext& context) override;

 private:
  /// The sim_auditor's counts start anew (a job starts); fails when ~audit_service does not answer.
  Status resetAudit();
  /// The sim_auditor's counts since resetAudit() into `audit`; every contact goes to the job's progress.
  void fetchAudit(JobAudit& audit, const std::function<void(const std::string&)>& say);
  /// Scores `attempt` at `stamp` (the measurement) through ~score_service; a failure is noted in its reason.
  void scoreProbe(ProbeAttempt& attempt, const ros::Time& stamp, const ProbeSpec& spec);
  /// Builds the true scene of ~score_scene in `world` (~world_truth's) on ~world_day (once per node).
  Status loadScoreWorld(WorldConfig world);

  struct ScoreWorld;
  std::shared_ptr<ScoreWorld> score_;  ///< the true scene and what this job gave the leaf coverage score

  ros::NodeHandle nh_;
  std::string scene_ = "mockup_four_plants";  ///< in_process: the simulated scene
  std::string world_truth_;                   ///< ros: the sim.yaml whose world goes into summary.json
  bool world_encoders_ = true;                ///< false: its encoder errors are not in force (exact fake encoders)
  std::string audit_service_;                 ///< ~audit_service: sim_auditor's report; empty = none
  std::string score_service_;                 ///< ~score_service: sim_auditor's score_probe; empty = none
  std::string score_scene_;                   ///< ~score_scene: the true scene for the leaf coverage; empty = none
  int world_day_ = 0;                         ///< ~world_day: its day (as the sim nodes' ~day)
  double connect_timeout_s_ = 30.0;
};

/// The sim_coordinator node: a ProbeCoordinator with the simulated chamber.
class SimCoordinator {
 public:
  SimCoordinator(ros::NodeHandle& nh, ros::NodeHandle& pnh)
      : coordinator_(nh, pnh, std::make_unique<SimulatedChamberForCoordinator>(nh, pnh)) {}

 private:
  ProbeCoordinator coordinator_;
};

}  // namespace leaf_probe
