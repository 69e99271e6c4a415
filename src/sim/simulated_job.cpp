#include "leaf_probe/sim/simulated_job.h"

#include <pcl/io/pcd_io.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "leaf_probe/calibration/calibration_files.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/probing/job_setup.h"
#include "leaf_probe/sim/ground_truth.h"
#include "leaf_probe/sim/leaf_coverage.h"
#include "leaf_probe/sim/motion_audit.h"
#include "leaf_probe/sim/probe_scoring.h"
#include "leaf_probe/sim/simulated_chamber.h"

namespace leaf_probe {

namespace {

constexpr double kAuditSpacingM = 0.004;  // ground-truth surface sampling for the collision audit

/// What is true: the world (never read by the pipeline; used to produce data and to score) and the scene on the
/// world's day.
struct TrueWorld {
  WorldConfig world;
  SceneConfig scene_config;
  Scene scene;
};

/// The world of config/sim.yaml (with the caller's overrides and day) and the scene, built as it is on that day.
Result<TrueWorld> loadTrueWorld(const SimulatedJobOptions& options) {
  auto world = loadSection<WorldConfig>(options.config_dir + "/sim.yaml", "world", &loadWorldConfig);
  if (!world) return Error{world.error()};
  if (options.world_overrides) options.world_overrides(*world);
  if (options.day) world->day = *options.day;
  const std::string scene_file = sceneFileOf(options.scene);
  auto scene_config = loadSceneFile(scene_file);
  if (!scene_config) return Error{scene_config.error()};
  *scene_config = sceneOnDay(*scene_config, *world);  // world.day: plants aged, pots turned and moved
  auto scene = buildScene(*scene_config);
  if (!scene) return Error{scene.error()};
  return TrueWorld{std::move(*world), std::move(*scene_config), std::move(*scene)};
}

/// The caller's options for the job's setup; the results go to results/<scene> unless it names a folder.
JobSetupOptions jobSetupOptions(const SimulatedJobOptions& options, const std::string& scene_name) {
  JobSetupOptions setup_options;
  setup_options.config_dir = options.config_dir;
  setup_options.out = options.out.empty() ? "results/" + scene_name : options.out;
  setup_options.resume = options.resume;
  setup_options.probe = options.probe;
  setup_options.order = options.order;
  setup_options.calibration_dir = options.calibration_dir;
  setup_options.plants = options.plants;
  setup_options.roadmap_nodes = options.roadmap_nodes;
  setup_options.world = scene_name;
  setup_options.job_overrides = options.job_overrides;
  setup_options.progress = options.progress;
  setup_options.report = options.report;
  setup_options.study = options.study;
  setup_options.chamber = options.chamber;
  setup_options.revisit = options.revisit;
  setup_options.strict = options.strict;
  return setup_options;
}

/// The chamber as it truly is: the simulated devices every datum comes from, and what the job is audited and scored
/// against.
struct TrueChamber {
  std::unique_ptr<GroundTruth> truth;
  std::unique_ptr<TrueSurfaces> surfaces;  ///< every surface, named in a contact
  /// The true robot geometry (the sensing unit at the world's mounts), not the pipeline's model.
  std::unique_ptr<CollisionModelArm> arm;
  std::unique_ptr<SimulatedChamber> devices;
};

/// The simulated sensors of config/sim.yaml, the ground truth, the true surfaces and arm, and the devices.
Result<TrueChamber> createTrueChamber(const SimulatedJobOptions& options, const TrueWorld& true_world,
                                      const JobSetup& setup) {
  auto kinect = loadSection<KinectConfig>(options.config_dir + "/sim.yaml", "kinect", &loadKinectConfig);
  if (!kinect) return Error{kinect.error()};
  auto profilometer =
      loadSection<ProfilometerConfig>(options.config_dir + "/sim.yaml", "profilometer", &loadProfilometerConfig);
  if (!profilometer) return Error{profilometer.error()};
  TrueChamber chamber;
  auto ground_truth = GroundTruth::create(true_world.scene);
  if (!ground_truth) return Error{"ground truth: " + ground_truth.error()};
  chamber.truth = std::move(*ground_truth);
  auto surfaces = TrueSurfaces::create(true_world.scene, kAuditSpacingM);
  if (!surfaces) return Error{surfaces.error()};
  chamber.surfaces = std::move(*surfaces);
  std::ifstream urdf_file(setup.robot.urdf_path);
  std::stringstream urdf_text;
  urdf_text << urdf_file.rdbuf();
  auto arm = trueArmModel(urdf_text.str(), true_world.world, setup.robot.limits);
  if (!arm) return Error{arm.error()};
  chamber.arm = std::move(*arm);
  auto devices = SimulatedChamber::create(true_world.scene, setup.frames, true_world.world, *kinect, *profilometer,
                                          setup.robot.home_rad, setup.robot.limits);
  if (!devices) return Error{devices.error()};
  chamber.devices = std::move(*devices);
  return chamber;
}

/// The audit of every path the job executes, against the true scene: counted in `totals`; a path that touches the
/// scene is logged with the first contact along it.
std::function<void(const std::vector<JointVector>&, const std::string&)> auditHook(
    const PathValidator& audit, const TrueChamber& chamber, JobAudit& totals,
    const std::function<void(const std::string&)>& log_line) {
  return [&audit, &chamber, &totals, &log_line](const std::vector<JointVector>& path, const std::string& what) {
    const ValidationReport report = audit.validate(path, chamber.surfaces->points());
    ++totals.paths;
    totals.samples += report.samples;
    if (!report.ok()) {
      ++totals.colliding_paths;
      // The first touching sample (between waypoints as often as at one), else the first touching waypoint.
      std::string detail;
      if (report.first_obstacle_collision) {
        detail = chamber.surfaces->describeContact(*chamber.arm, *report.first_obstacle_collision);
      }
      for (size_t i = 0; i < path.size() && detail.empty(); ++i) {
        detail = chamber.surfaces->describeContact(*chamber.arm, path[i]);
      }
      if (!detail.empty()) detail = "; " + detail;
      log_line("AUDIT: " + what + " touches the true scene (" + std::to_string(report.obstacle_collisions) + " of " +
               std::to_string(report.samples) + " samples)" + detail);
    }
  };
}

/// Scores each probe against ground truth: where the probe really was when the instrument fired (true joints, true
/// tip), not where the job thinks, and the true leaf under the true tip.
/// Each probe is also kept in `scored` (the true leaf, its slant and the angle error) for the leaf coverage score.
std::function<void(ProbeAttempt&, const JointVector&)> scoreHook(const SimulatedChamber& devices,
                                                                 const WorldConfig& world, const ProbeSpec& probe,
                                                                 const GroundTruth& truth,
                                                                 const LeafInstrument& instrument,
                                                                 std::vector<ScoredProbe>& scored) {
  return [&devices, &world, &probe, &truth, &instrument, &scored](ProbeAttempt& attempt, const JointVector&) {
    if (!devices.lastMeasurement()) return;
    scoreAgainstGroundTruth(attempt, devices.lastMeasurement()->T_base_flange, world.tip_in_flange_m, probe, truth);
    const TrueMeasurement& m = *devices.lastMeasurement();
    auto leaf = instrument.leafUnderTip(m.tip_m, m.T_base_flange.linear().col(2), probe.standoff_m);
    if (!leaf) return;
    attempt.true_leaf = leaf->label_name;
    if (auto probe = scoredProbe(truth, leaf->label, attempt)) scored.push_back(*probe);
  };
}

/// The caller's display observers; its `executing` is called after the audit's own.
void addObservers(ProbeJobHooks& hooks, const ProbeJobHooks& observers) {
  hooks.plants_found = observers.plants_found;
  hooks.plant_segmented = observers.plant_segmented;
  hooks.attempt_recorded = observers.attempt_recorded;
  if (observers.executing) {
    hooks.executing = [audit_path = hooks.executing, observer = observers.executing](
                          const std::vector<JointVector>& path, const std::string& what) {
      audit_path(path, what);
      observer(path, what);
    };
  }
}

SimulatedJobResult simulatedJobResult(JobRunResult& run, const JobSetup& setup, const WorldConfig& world,
                                      const JobAudit& audit, const std::string& out) {
  SimulatedJobResult result;
  result.outliers = run.outliers;
  result.report_tables = run.report_tables;
  result.calibration_files = setup.calibration_files;
  result.world = world;
  result.summary = std::move(run.summary);
  result.audit = audit;
  result.report = run.report;
  result.results_dir = out;
  return result;
}

}  // namespace

Json worldSummaryJson(const WorldConfig& world, const SensingUnitFrames& cad, const SensingUnitFrames& belief,
                      const std::vector<std::string>& files, double time_offset_s, const std::string& controller) {
  Json calibration;
  calibration["files"] = files;
  calibration["cad"] = files.empty();
  calibration["tcp_error_mm"] = (belief.tip_in_flange_m - world.tip_in_flange_m).norm() * 1e3;
  calibration["kinect_error_mm"] = translationError(belief.T_flange_kinect, world.T_flange_kinect) * 1e3;
  calibration["kinect_error_deg"] = rotationErrorDeg(belief.T_flange_kinect, world.T_flange_kinect);
  calibration["profilometer_error_mm"] =
      translationError(belief.T_flange_profilometer, world.T_flange_profilometer) * 1e3;
  calibration["profilometer_error_deg"] = rotationErrorDeg(belief.T_flange_profilometer, world.T_flange_profilometer);
  calibration["profilometer_time_offset_s"] = time_offset_s;
  calibration["profilometer_time_offset_error_s"] = time_offset_s - world.profilometer_start_delay_s;
  Json truth;
  truth["tcp_error_mm"] = (cad.tip_in_flange_m - world.tip_in_flange_m).norm() * 1e3;
  truth["kinect_error_mm"] = translationError(cad.T_flange_kinect, world.T_flange_kinect) * 1e3;
  truth["kinect_error_deg"] = rotationErrorDeg(cad.T_flange_kinect, world.T_flange_kinect);
  truth["profilometer_error_mm"] = translationError(cad.T_flange_profilometer, world.T_flange_profilometer) * 1e3;
  truth["profilometer_error_deg"] = rotationErrorDeg(cad.T_flange_profilometer, world.T_flange_profilometer);
  truth["start_delay_s"] = world.profilometer_start_delay_s;
  truth["jitter_s"] = world.profilometer_jitter_s;
  truth["encoder_noise_rad"] = world.encoder_noise_rad;
  truth["encoder_offset_max_rad"] = world.encoder_offset_rad.cwiseAbs().maxCoeff();
  truth["controller_accel_mps2"] = controller.empty() ? Json(world.controller_accel_mps2) : Json(nullptr);
  truth["controller_blend_s"] = controller.empty() ? Json(world.controller_blend_s) : Json(nullptr);
  if (!controller.empty()) truth["controller"] = controller;
  truth["kinect_depth_bias_mm"] = world.kinect_depth_bias_m * 1e3;
  return Json{{"calibration", calibration}, {"world", truth}};
}

Result<SimulatedJobResult> runSimulatedJob(const SimulatedJobOptions& options) {
  auto true_world = loadTrueWorld(options);
  if (!true_world) return true_world.failure();
  const WorldConfig& world = true_world->world;
  const Scene& scene = true_world->scene;
  auto setup = prepareJob(jobSetupOptions(options, true_world->scene_config.name));
  if (!setup) return Error{setup.error()};
  // The results folder is open: every line goes to the caller and to job.log.
  const std::function<void(const std::string&)> log_line = setup->progress;
  const std::string& out = setup->out;
  const CollisionModelArm& arm = *setup->arm;
  auto true_chamber = createTrueChamber(options, *true_world, *setup);
  if (!true_chamber) return true_chamber.failure();
  const PathValidator audit(*true_chamber->arm);
  SimulatedChamber& chamber = *true_chamber->devices;
  LocalChamberHardware hardware(chamber, arm, setup->localMapping(), *setup->assembler);
  log_line("scene " + true_world->scene_config.name + ": " + std::to_string(scene.plant_count) +
           " plants; results in " + out);

  JobRunContext context;
  context.transport = "in_process";
  ProbeJobHooks hooks;
  hooks.progress = log_line;
  hooks.stage = options.stage;
  hooks.executing = auditHook(audit, *true_chamber, context.audit, log_line);
  const ProbeSpec probe = setup->probe;
  // The instrument reads the true leaf under the true tip; each leaf's age is its plant's on the world's day.
  const LeafInstrument instrument(*true_chamber->truth, world.seed);
  chamber.setInstrument(&instrument, [&scene](const std::string& label) { return leafAgeDays(scene, label); });
  JobCoverageInput coverage;
  hooks.score = scoreHook(chamber, world, probe, *true_chamber->truth, instrument, coverage.probes);
  addObservers(hooks, options.observers);
  hooks.plant_segmented = coverageCollector(coverage, hooks.plant_segmented);
  // Scored before the summary is written: how much of the true leaves the scans saw, candidates and probes reached.
  context.finish_audit = [&coverage, &scene, &true_chamber](JobAudit& audit) {
    audit.leaf_coverage = scoreLeafCoverage(scene, *true_chamber->truth, coverage);
  };
  std::unique_ptr<MotionPlanner> motion_planner;
  if (options.motion_planner) {
    motion_planner = options.motion_planner(*setup->planner);
    setup->motion_planner = motion_planner.get();
  }
  if (options.hardware_ready) options.hardware_ready(&hardware);
  context.summary_json_extra =
      worldSummaryJson(world, setup->cad_frames, setup->frames, setup->calibration_files, setup->sweep.time_offset_s);
  auto run = runJob(*setup, hardware, hooks, context);
  if (options.hardware_ready) options.hardware_ready(nullptr);
  if (!run) return Error{run.error()};
  if (auto status = exportGroundTruth(scene, out + "/ground_truth"); !status) log_line("warning: " + status.error());
  return simulatedJobResult(*run, *setup, world, context.audit, out);
}

}  // namespace leaf_probe
