#include "leaf_probe/sim/simulated_job.h"

#include <pcl/io/pcd_io.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "leaf_probe/calibration/calibration_files.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/probing/job_setup.h"
#include "leaf_probe/sim/ground_truth.h"
#include "leaf_probe/sim/motion_audit.h"
#include "leaf_probe/sim/probe_scoring.h"
#include "leaf_probe/sim/simulated_chamber.h"

namespace leaf_probe {

namespace {

constexpr double kAuditSpacingM = 0.004;  // ground-truth surface sampling for the collision audit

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
  // Until the results folder is open, lines go to the caller only; then also to job.log.
  std::function<void(const std::string&)> log_line = [&](const std::string& text) {
    if (options.progress) options.progress(text);
  };
  // What is true: the world (never read by the pipeline; used to produce data and to score).
  auto world = loadSection<WorldConfig>(options.config_dir + "/sim.yaml", "world", &loadWorldConfig);
  if (!world) return Error{world.error()};
  if (options.world_overrides) options.world_overrides(*world);
  if (options.day) world->day = *options.day;
  const std::string scene_file = std::filesystem::exists(options.scene) ? options.scene : sceneFilePath(options.scene);
  auto scene_config = loadSceneFile(scene_file);
  if (!scene_config) return Error{scene_config.error()};
  *scene_config = sceneOnDay(*scene_config, *world);  // world.day: plants aged, pots turned and moved
  auto scene = buildScene(*scene_config);
  if (!scene) return Error{scene.error()};

  JobSetupOptions setup_options;
  setup_options.config_dir = options.config_dir;
  setup_options.out = options.out.empty() ? "results/" + scene_config->name : options.out;
  setup_options.resume = options.resume;
  setup_options.probe = options.probe;
  setup_options.order = options.order;
  setup_options.calibration_dir = options.calibration_dir;
  setup_options.plants = options.plants;
  setup_options.roadmap_nodes = options.roadmap_nodes;
  setup_options.world = scene_config->name;
  setup_options.job_overrides = options.job_overrides;
  setup_options.progress = options.progress;
  setup_options.report = options.report;
  setup_options.study = options.study;
  setup_options.chamber = options.chamber;
  setup_options.revisit = options.revisit;
  setup_options.strict = options.strict;
  auto setup = prepareJob(setup_options);
  if (!setup) return Error{setup.error()};
  log_line = setup->progress;
  const std::string& out = setup->out;

  auto kinect = loadSection<KinectConfig>(options.config_dir + "/sim.yaml", "kinect", &loadKinectConfig);
  if (!kinect) return Error{kinect.error()};
  auto profilometer =
      loadSection<ProfilometerConfig>(options.config_dir + "/sim.yaml", "profilometer", &loadProfilometerConfig);
  if (!profilometer) return Error{profilometer.error()};
  const CollisionModelArm& arm = *setup->arm;

  auto truth = GroundTruth::create(*scene);
  if (!truth) return Error{"ground truth: " + truth.error()};
  auto true_surfaces = TrueSurfaces::create(*scene, kAuditSpacingM);  // every surface, named in a contact
  if (!true_surfaces) return Error{true_surfaces.error()};
  // The audit checks the true robot geometry (the sensing unit at the world's mounts), not the pipeline's model.
  std::ifstream urdf_file(setup->robot.urdf_path);
  std::stringstream urdf_text;
  urdf_text << urdf_file.rdbuf();
  auto true_arm = trueArmModel(urdf_text.str(), *world, setup->robot.limits);
  if (!true_arm) return Error{true_arm.error()};
  const PathValidator audit(**true_arm);
  auto devices = SimulatedChamber::create(*scene, setup->frames, *world, *kinect, *profilometer, setup->robot.home_rad,
                                          setup->robot.limits);
  if (!devices) return Error{devices.error()};
  LocalChamberHardware hardware(**devices, arm, setup->localMapping(), *setup->assembler);
  log_line("scene " + scene_config->name + ": " + std::to_string(scene->plant_count) + " plants; results in " + out);

  JobRunContext context;
  context.transport = "in_process";
  JobAudit& totals = context.audit;
  ProbeJobHooks hooks;
  hooks.progress = log_line;
  hooks.stage = options.stage;
  hooks.executing = [&](const std::vector<JointVector>& path, const std::string& what) {
    const ValidationReport report = audit.validate(path, (*true_surfaces)->points());
    ++totals.paths;
    totals.samples += report.samples;
    if (!report.ok()) {
      ++totals.colliding_paths;
      std::string detail;
      for (const JointVector& q : path) {
        detail = (*true_surfaces)->describeContact(**true_arm, q);
        if (!detail.empty()) {
          detail = "; " + detail;
          break;
        }
      }
      log_line("AUDIT: " + what + " touches the true scene (" + std::to_string(report.obstacle_collisions) + " of " +
               std::to_string(report.samples) + " samples)" + detail);
    }
  };
  SimulatedChamber& chamber = **devices;
  const ProbeSpec probe = setup->probe;
  // The instrument reads the true leaf under the true tip; each leaf's age is its plant's on the world's day.
  const LeafInstrument instrument(**truth, world->seed);
  chamber.setInstrument(&instrument, [&](const std::string& label) { return leafAgeDays(*scene, label); });
  hooks.score = [&](ProbeAttempt& attempt, const JointVector&) {
    // Where the probe really was when the instrument fired (true joints, true tip), not where the job thinks.
    if (!chamber.lastMeasurement()) return;
    scoreAgainstGroundTruth(attempt, chamber.lastMeasurement()->T_base_flange, world->tip_in_flange_m, probe, **truth);
    const TrueMeasurement& m = *chamber.lastMeasurement();
    auto leaf = instrument.leafUnderTip(m.tip_m, m.T_base_flange.linear().col(2), probe.standoff_m);
    if (leaf) attempt.true_leaf = leaf->label_name;
  };

  hooks.plants_found = options.observers.plants_found;
  hooks.plant_segmented = options.observers.plant_segmented;
  hooks.attempt_recorded = options.observers.attempt_recorded;
  if (options.observers.executing) {
    hooks.executing = [audit_path = hooks.executing, observer = options.observers.executing](
                          const std::vector<JointVector>& path, const std::string& what) {
      audit_path(path, what);
      observer(path, what);
    };
  }
  std::unique_ptr<MotionPlanner> motion_planner;
  if (options.motion_planner) {
    motion_planner = options.motion_planner(*setup->planner);
    setup->motion_planner = motion_planner.get();
  }
  if (options.hardware_ready) options.hardware_ready(&hardware);
  context.summary_json_extra =
      worldSummaryJson(*world, setup->cad_frames, setup->frames, setup->calibration_files, setup->sweep.time_offset_s);
  auto run = runJob(*setup, hardware, hooks, context);
  if (options.hardware_ready) options.hardware_ready(nullptr);
  if (!run) return Error{run.error()};
  if (auto status = exportGroundTruth(*scene, out + "/ground_truth"); !status) log_line("warning: " + status.error());
  SimulatedJobResult result;
  result.outliers = run->outliers;
  result.report_tables = run->report_tables;
  result.calibration_files = setup->calibration_files;
  result.world = *world;
  result.summary = std::move(run->summary);
  result.audit = totals;
  result.report = run->report;
  result.results_dir = out;
  return result;
}

}  // namespace leaf_probe
