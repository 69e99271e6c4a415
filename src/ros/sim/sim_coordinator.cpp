#include "leaf_probe/ros/sim/sim_coordinator.h"

#include <leaf_probe/SimAuditReport.h>
#include <leaf_probe/SimScoreProbe.h>

#include <cstdio>
#include <optional>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/sim/ground_truth.h"
#include "leaf_probe/sim/leaf_coverage.h"
#include "leaf_probe/sim/scene.h"
#include "leaf_probe/sim/simulated_job.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {

struct SimulatedChamberForCoordinator::ScoreWorld {
  Scene scene;
  std::unique_ptr<GroundTruth> truth;
  JobCoverageInput coverage;
};

SimulatedChamberForCoordinator::SimulatedChamberForCoordinator(ros::NodeHandle& nh, ros::NodeHandle& pnh) : nh_(nh) {
  scene_ = pnh.param<std::string>("scene", scene_);
  world_truth_ = pnh.param<std::string>("world_truth", "");
  pnh.param("world_encoders", world_encoders_, true);
  audit_service_ = pnh.param<std::string>("audit_service", "");
  score_service_ = pnh.param<std::string>("score_service", "");
  score_scene_ = pnh.param<std::string>("score_scene", "");
  pnh.param("world_day", world_day_, world_day_);
  pnh.param("connect_timeout_s", connect_timeout_s_, connect_timeout_s_);
}

leaf_probe::RunJobResult SimulatedChamberForCoordinator::runInProcess(const InProcessJob& job) {
  const JobSetupOptions& o = job.options;
  SimulatedJobOptions options;
  options.scene = scene_;
  options.config_dir = o.config_dir;
  options.out = o.out;
  options.resume = o.resume;
  options.probe = o.probe;
  options.plants = o.plants;
  options.roadmap_nodes = o.roadmap_nodes;
  options.order = o.order;
  options.calibration_dir = o.calibration_dir;
  options.job_overrides = o.job_overrides;
  options.progress = o.progress;
  options.report = o.report;
  options.study = o.study;
  options.revisit = o.revisit;
  options.chamber = o.chamber;
  options.stage = job.stage;
  options.observers = job.observers;
  options.hardware_ready = job.hardware_ready;
  leaf_probe::RunJobResult result;
  auto run = runSimulatedJob(options);
  if (!run) {
    result.success = false;
    result.message = run.error();
    return result;
  }
  result.attempted = static_cast<uint32_t>(run->summary.attempts.size());
  result.segments = static_cast<uint32_t>(run->summary.segments);
  result.probed = static_cast<uint32_t>(run->summary.segments_probed);
  result.summary = run->report;
  result.colliding_paths = static_cast<uint32_t>(run->audit.colliding_paths);
  result.warnings = run->summary.warnings;
  result.success = run->audit.colliding_paths == 0;
  result.message = result.success ? "done" : "an executed path touched the true scene (see the summary)";
  return result;
}

Status SimulatedChamberForCoordinator::prepareRosJob(const JobSetup& setup, RosChamberHardware& hardware,
                                                     ProbeJobHooks& hooks, JobRunContext& context) {
  std::optional<WorldConfig> world;
  if (!world_truth_.empty()) {
    // The error sources in force (the same sim.yaml as the fake controller's encoders and the sensors').
    auto sim = loadYamlFile(world_truth_);
    auto loaded = sim ? loadWorldConfig((*sim)["world"], world_truth_) : Result<WorldConfig>(Error{sim.error()});
    if (!loaded) return Error{"~world_truth: " + loaded.error(), ErrorCode::kInvalidInput};
    world = *loaded;
    WorldConfig in_force = *world;
    if (!world_encoders_) {  // the fake controller reports the true joints
      in_force.encoder_offset_rad.setZero();
      in_force.encoder_noise_rad = 0.0;
    }
    context.summary_json_extra =
        worldSummaryJson(in_force, setup.cad_frames, setup.frames, setup.calibration_files, setup.sweep.time_offset_s,
                         "fake_ur_controller (its own joint-space profile)");
  }
  if (!score_scene_.empty()) {
    if (!world) return Error{"~score_scene needs ~world_truth (the sim.yaml of the sim nodes' world)"};
    if (auto status = loadScoreWorld(*world); !status) return status;
    score_->coverage = JobCoverageInput{};
    hooks.plant_segmented = coverageCollector(score_->coverage, hooks.plant_segmented);
  }
  if (!audit_service_.empty()) {
    if (auto status = resetAudit(); !status) return status;
  }
  // Scored before the summary is written: the true arm's contacts, then (as in process) the leaf coverage.
  context.finish_audit = [this, say = setup.progress](JobAudit& audit) {
    if (!audit_service_.empty()) fetchAudit(audit, say);
    if (score_) audit.leaf_coverage = scoreLeafCoverage(score_->scene, *score_->truth, score_->coverage);
  };
  if (!score_service_.empty()) {
    RosChamberHardware* hw = &hardware;
    const ProbeSpec spec = setup.probe;
    hooks.score = [this, hw, spec](ProbeAttempt& attempt, const JointVector&) {
      scoreProbe(attempt, hw->lastMeasureStamp(), spec);
      if (!score_ || attempt.true_leaf.empty()) return;
      const std::vector<SurfaceLabel>& labels = score_->truth->labels();
      for (LabelId id = 0; id < labels.size(); ++id) {
        if (labels[id].name != attempt.true_leaf) continue;
        if (auto probe = scoredProbe(*score_->truth, id, attempt)) score_->coverage.probes.push_back(*probe);
        break;
      }
    };
  }
  return Status::Ok();
}

Status SimulatedChamberForCoordinator::loadScoreWorld(WorldConfig world) {
  if (score_) return Status::Ok();
  if (world_day_ < 0) return Error{"~world_day must be 0 or more", ErrorCode::kInvalidInput};
  world.day = world_day_;
  auto config = loadSceneFile(sceneFileOf(score_scene_));
  if (!config) return Error{"~score_scene: " + config.error(), ErrorCode::kInvalidInput};
  auto scene = buildScene(sceneOnDay(*config, world));
  if (!scene) return Error{"~score_scene: " + scene.error()};
  auto score = std::make_shared<ScoreWorld>();
  score->scene = std::move(*scene);
  auto truth = GroundTruth::create(score->scene);
  if (!truth) return Error{"~score_scene: ground truth: " + truth.error()};
  score->truth = std::move(*truth);
  score_ = std::move(score);
  return Status::Ok();
}

Status SimulatedChamberForCoordinator::resetAudit() {
  const std::string name = nh_.resolveName(audit_service_);
  if (!ros::service::waitForService(name, ros::Duration(connect_timeout_s_))) {
    return Error{"audit service " + name + " did not appear within " + std::to_string(connect_timeout_s_) +
                 " s (is sim_auditor running?)"};
  }
  leaf_probe::SimAuditReport srv;
  srv.request.reset = true;
  if (!ros::service::call(name, srv)) return Error{"audit service " + name + " failed (sim_auditor died?)"};
  return Status::Ok();
}

void SimulatedChamberForCoordinator::fetchAudit(JobAudit& audit, const std::function<void(const std::string&)>& say) {
  const std::string name = nh_.resolveName(audit_service_);
  leaf_probe::SimAuditReport srv;
  if (!ros::service::call(name, srv) || !srv.response.success) {
    say("warning: audit: " + name + " did not answer" +
        (srv.response.message.empty() ? std::string() : ": " + srv.response.message) +
        "; the summary's audit counts nothing");
    return;
  }
  const auto& r = srv.response;
  audit.paths = r.motions;
  audit.samples = r.samples;
  audit.colliding_paths = r.colliding_motions;
  for (const std::string& contact : r.contacts) say("AUDIT: the true arm touches the true scene: " + contact);
  char line[256];
  std::snprintf(line, sizeof(line),
                "audit: %u motions of the true arm, %u with a contact; %u configurations checked from %u true "
                "samples over %.1f s (largest gap %.3f s, largest step %.1f mm)",
                r.motions, r.colliding_motions, r.samples, r.true_samples, r.audited_s, r.max_gap_s,
                r.max_step_m * 1e3);
  say(line);
}

void SimulatedChamberForCoordinator::scoreProbe(ProbeAttempt& attempt, const ros::Time& stamp, const ProbeSpec& spec) {
  leaf_probe::SimScoreProbe srv;
  srv.request.stamp = stamp;
  srv.request.target.x = attempt.target_m.x();
  srv.request.target.y = attempt.target_m.y();
  srv.request.target.z = attempt.target_m.z();
  srv.request.standoff_m = spec.standoff_m;
  srv.request.approach_angle_deg = spec.approach_angle_deg;
  if (!ros::service::call(nh_.resolveName(score_service_), srv)) {
    attempt.reason += "; not scored (" + nh_.resolveName(score_service_) + " did not answer)";
    return;
  }
  attempt.true_leaf = srv.response.true_leaf;
  if (!srv.response.success) {
    attempt.reason += "; not scored: " + srv.response.message;
    return;
  }
  attempt.position_error_m = srv.response.position_error_m;
  attempt.angle_error_deg = srv.response.angle_error_deg;
}

}  // namespace leaf_probe
