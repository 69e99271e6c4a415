#include "leaf_probe/sim/simulated_accuracy.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>

#include "leaf_probe/common/format.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/probing/job_setup.h"
#include "leaf_probe/probing/leaf_segmentation_provider.h"
#include "leaf_probe/probing/motion_planner.h"
#include "leaf_probe/sim/simulated_chamber.h"

namespace leaf_probe {

namespace {

constexpr double kDegToRad = M_PI / 180.0;

/// The world's error sources, one at a time.
enum class Source { kNone, kTcp, kKinect, kProfilometer, kTiming, kController, kEncoders, kAll };

const char* sourceName(Source s) {
  switch (s) {
    case Source::kNone:
      return "none (perfect world)";
    case Source::kTcp:
      return "TCP (probe tip)";
    case Source::kKinect:
      return "Kinect mount";
    case Source::kProfilometer:
      return "profilometer mount";
    case Source::kTiming:
      return "profilometer start delay + jitter";
    case Source::kController:
      return "controller sweep profile";
    case Source::kEncoders:
      return "encoder offsets + noise";
    case Source::kAll:
      return "all (default world)";
  }
  return "?";
}

/// A world with only `source` from `full` (the rest exact: CAD mounts, no delays, the pipeline's own sweep profile).
WorldConfig worldWith(Source source, const WorldConfig& full, const SensingUnitFrames& cad, const ProbeJobConfig& job) {
  if (source == Source::kAll) return full;
  WorldConfig w = perfectWorld(cad.tip_in_flange_m, cad.T_flange_kinect, cad.T_flange_profilometer);
  w.seed = full.seed;
  // Without the controller source the controller moves exactly as the pipeline assumes.
  w.controller_accel_mps2 = job.scan_accel_mps2;
  w.controller_blend_s = 0.0;
  switch (source) {
    case Source::kTcp:
      w.tip_in_flange_m = full.tip_in_flange_m;
      break;
    case Source::kKinect:
      w.T_flange_kinect = full.T_flange_kinect;
      w.kinect_depth_bias_m = full.kinect_depth_bias_m;
      break;
    case Source::kProfilometer:
      w.T_flange_profilometer = full.T_flange_profilometer;
      break;
    case Source::kTiming:
      w.profilometer_start_delay_s = full.profilometer_start_delay_s;
      w.profilometer_jitter_s = full.profilometer_jitter_s;
      break;
    case Source::kController:
      w.controller_accel_mps2 = full.controller_accel_mps2;
      w.controller_blend_s = full.controller_blend_s;
      break;
    case Source::kEncoders:
      w.encoder_offset_rad = full.encoder_offset_rad;
      w.encoder_noise_rad = full.encoder_noise_rad;
      break;
    default:
      break;
  }
  return w;
}

/// What the pipeline believes when only `source` is in the world: the CAD values, or for the source's own mount
/// its calibration (a calibration of a mount that is exact would only add the calibration's own error).
SensingUnitFrames beliefWith(Source source, bool calibrated, const SensingUnitFrames& cad,
                             const SensingUnitFrames& calibration) {
  if (!calibrated) return cad;
  if (source == Source::kAll) return calibration;
  SensingUnitFrames b = cad;
  if (source == Source::kTcp) b.tip_in_flange_m = calibration.tip_in_flange_m;
  if (source == Source::kKinect) b.T_flange_kinect = calibration.T_flange_kinect;
  if (source == Source::kProfilometer) b.T_flange_profilometer = calibration.T_flange_profilometer;
  return b;
}

struct Context {
  const SimulatedAccuracyOptions& options;
  JobSetup& setup;
  AccuracyTestConfig config;
  AccuracyPlacementConfig placement;
  KinectConfig kinect;
  ProfilometerConfig profilometer;
  std::function<void(const std::string&)> say;
};

/// Every orientation x repeats against `world`, the pipeline believing `belief`.
AccuracyReport runReport(Context& c, const WorldConfig& world_in, const SensingUnitFrames& belief, double time_offset_s,
                         const std::vector<AccuracyOrientation>& orientations, int repeats, const std::string& what) {
  AccuracyReport report;
  SweepAssemblerConfig sweep = c.setup.sweep;
  sweep.T_flange_scanner = belief.T_flange_profilometer;
  sweep.time_offset_s = time_offset_s;
  if (!c.options.placement.empty()) sweep.placement = c.options.placement;
  const SweepAssembler assembler(sweep);
  LocalMappingConfig mapping = c.setup.localMapping();
  mapping.T_flange_camera = belief.T_flange_kinect;
  std::mt19937 rng(c.placement.seed);
  int trial_index = 0;
  for (const AccuracyOrientation& orientation : orientations) {
    OrientationResult result;
    result.orientation = orientation;
    for (int k = 0; k < repeats; ++k, ++trial_index) {
      const Isometry T_face = placeFace(nominalFacePose(c.config, orientation), c.placement, rng);
      SceneConfig scene_config;
      scene_config.name = "accuracy_block";
      scene_config.blocks.push_back(accuracyBlock(c.config, T_face));
      AccuracyTrial trial;
      auto scene = buildScene(scene_config);
      WorldConfig world = world_in;
      world.seed = world_in.seed + static_cast<unsigned>(trial_index);
      auto devices = scene ? SimulatedChamber::create(*scene, belief, world, c.kinect, c.profilometer,
                                                      c.setup.robot.home_rad, c.setup.robot.limits)
                           : Result<std::unique_ptr<SimulatedChamber>>(Error{scene.error()});
      if (!devices) {
        trial.error = "simulated chamber: " + devices.error();
        result.trials.push_back(trial);
        continue;
      }
      SimulatedChamber& chamber = **devices;
      LocalChamberHardware hardware(chamber, *c.setup.arm, mapping, assembler);
      ProbeJobHooks hooks;
      hooks.progress = [&](const std::string& text) { c.setup.job_log->write(text); };
      InProcessMotionPlanner planner(*c.setup.planner);
      InProcessLeafSegmentation segmentation(*c.setup.segmenter);
      ProbeJob job(c.setup.job, c.setup.probe, *c.setup.arm, c.setup.robot.sampling, belief, planner, segmentation,
                   hardware, *c.setup.log, hooks);
      AccuracyRoutine routine(c.config, c.setup.job, c.setup.probe, job);
      FaceTruth truth;
      truth.centroid_m = T_face.translation();
      truth.normal = T_face.linear().col(2);
      trial = routine.runTrial(
          orientation,
          [&]() -> std::optional<ProbeTruth> {
            if (!chamber.lastMeasurement()) return std::nullopt;
            ProbeTruth p;
            p.tip_m = chamber.lastMeasurement()->tip_m;
            p.axis = chamber.lastMeasurement()->T_base_flange.linear().col(2);
            return p;
          },
          truth);
      std::string line = what + ": " + orientation.name() + " repeat " + std::to_string(k + 1) + ": ";
      if (trial.ok() && trial.errors) {
        line += formatFixedOrDash(trial.errors->position_m * 1e3, 3) + " mm, " +
                formatFixedOrDash(trial.errors->angle_deg, 3) + " deg (face centroid " +
                (trial.face_errors ? formatFixedOrDash(trial.face_errors->position_m * 1e3, 3) + " mm, normal " +
                                         formatFixedOrDash(trial.face_errors->angle_deg, 3) + " deg off; "
                                   : std::string()) +
                std::to_string(trial.face.inliers) + " points, rms " + formatFixedOrDash(trial.face.rms_m * 1e3, 3) +
                " mm, " + formatFixedOrDash(trial.face.size_m.x() * 1e3, 1) + " x " +
                formatFixedOrDash(trial.face.size_m.y() * 1e3, 1) + " mm; " + formatFixedOrDash(trial.seconds, 1) +
                " s)";
      } else {
        line += trial.ok() ? "probed, not scored" : "FAILED: " + trial.error;
      }
      c.say(line);
      result.trials.push_back(std::move(trial));
    }
    report.orientations.push_back(std::move(result));
  }
  summarizeAccuracy(report);
  return report;
}

Json sourcesJson(const std::vector<ErrorSourceRow>& rows) {
  auto side = [&](const AccuracyReport& r) {
    double worst_mm = 0.0, worst_deg = 0.0;
    for (const auto& o : r.orientations) {
      if (o.position_mm.n == 0) continue;
      worst_mm = std::max(worst_mm, o.position_mm.mean);
      worst_deg = std::max(worst_deg, o.angle_deg.mean);
    }
    return Json{{"position_error_mm", jsonNumber(r.position_mm.mean)},
                {"angle_error_deg", jsonNumber(r.angle_deg.mean)},
                {"worst_position_error_mm", jsonNumber(worst_mm)},
                {"worst_angle_error_deg", jsonNumber(worst_deg)},
                {"scored", r.position_mm.n}};
  };
  Json out = Json::array();
  for (const ErrorSourceRow& row : rows) {
    out.push_back({{"source", row.source}, {"calibrated", side(row.calibrated)}, {"cad", side(row.cad)}});
  }
  return out;
}

}  // namespace

Isometry placeFace(const Isometry& nominal, const AccuracyPlacementConfig& placement, std::mt19937& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  Eigen::Vector3d axis(gauss(rng), gauss(rng), gauss(rng));
  if (axis.norm() < 1e-9) axis = Eigen::Vector3d::UnitZ();
  const double angle = placement.angle_sigma_deg * kDegToRad * gauss(rng);
  const Eigen::Vector3d shift(placement.position_sigma_m * gauss(rng), placement.position_sigma_m * gauss(rng),
                              placement.position_sigma_m * gauss(rng));
  Isometry T = nominal;
  T.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix() * nominal.linear();
  T.translation() += shift;
  return T;
}

BlockConfig accuracyBlock(const AccuracyTestConfig& config, const Isometry& T_face, const std::string& name) {
  BlockConfig block;
  block.name = name;
  block.size_m = Eigen::Vector3d(config.face_size_m, config.face_size_m, config.block_thickness_m);
  block.centre_m = T_face * Eigen::Vector3d(0.0, 0.0, -0.5 * config.block_thickness_m);
  block.rpy_deg = rpyFromRotation(T_face.linear()) / kDegToRad;
  return block;
}

FaceTruth blockFaceTruth(const BlockConfig& block) {
  // As buildScene turns the block: rpy about fixed axes, R = Rz * Ry * Rx.
  const Eigen::Matrix3d R = poseFromXyzRpy(Eigen::Vector3d::Zero(), block.rpy_deg * kDegToRad).linear();
  FaceTruth truth;
  truth.normal = R.col(2);
  truth.centroid_m = block.centre_m + 0.5 * block.size_m.z() * truth.normal;
  return truth;
}

Result<AccuracyPlacementConfig> loadAccuracyPlacementConfig(const YAML::Node& node, const std::string& file) {
  AccuracyPlacementConfig c;
  YamlReader r(node, file, "placement");
  r.read("position_sigma_m", c.position_sigma_m, 0.0, 0.05);
  r.read("angle_sigma_deg", c.angle_sigma_deg, 0.0, 10.0);
  r.read("seed", c.seed);
  if (auto status = r.finish(); !status) return Error{status.error()};
  return c;
}

std::string formatErrorSourceTable(const std::vector<ErrorSourceRow>& rows) {
  std::ostringstream os;
  os << "Error with each source alone (mean over every orientation, worst orientation in brackets)\n";
  os << std::left << std::setw(36) << "source" << std::setw(32) << "calibrated: mm, deg"
     << "CAD values: mm, deg\n";
  auto side = [](const AccuracyReport& r) {
    double worst_mm = 0.0, worst_deg = 0.0;
    for (const auto& o : r.orientations) {
      if (o.position_mm.n == 0) continue;
      worst_mm = std::max(worst_mm, o.position_mm.mean);
      worst_deg = std::max(worst_deg, o.angle_deg.mean);
    }
    if (r.position_mm.n == 0) return std::string("not scored");
    return formatFixedOrDash(r.position_mm.mean, 3) + " (" + formatFixedOrDash(worst_mm, 2) + "), " +
           formatFixedOrDash(r.angle_deg.mean, 3) + " (" + formatFixedOrDash(worst_deg, 2) + ")";
  };
  for (const ErrorSourceRow& row : rows) {
    os << std::left << std::setw(36) << row.source << std::setw(32) << side(row.calibrated) << side(row.cad) << "\n";
  }
  return os.str();
}

Result<SimulatedAccuracyResult> runSimulatedAccuracy(const SimulatedAccuracyOptions& options) {
  const std::string accuracy_file = options.config_dir + "/accuracy.yaml";
  auto accuracy_yaml = loadYamlFile(accuracy_file);
  if (!accuracy_yaml) return Error{accuracy_yaml.error()};
  if (!accuracy_yaml->IsMap()) return Error{accuracy_file + ": expected the sections accuracy and placement"};
  for (const auto& kv : *accuracy_yaml) {
    const std::string key = kv.first.as<std::string>();
    if (key != "accuracy" && key != "placement") return Error{accuracy_file + ": unknown section '" + key + "'"};
  }
  auto config = loadAccuracyTestConfig((*accuracy_yaml)["accuracy"], accuracy_file);
  if (!config) return Error{config.error()};
  auto placement = loadAccuracyPlacementConfig((*accuracy_yaml)["placement"], accuracy_file);
  if (!placement) return Error{placement.error()};
  if (options.repeats) {
    if (*options.repeats < 1) return Error{"repeats must be at least 1"};
    config->repeats = *options.repeats;
  }
  if (!options.orientations.empty()) config->orientations = options.orientations;

  auto world = loadSection<WorldConfig>(options.config_dir + "/sim.yaml", "world", &loadWorldConfig);
  if (!world) return Error{world.error()};
  if (options.world_overrides) options.world_overrides(*world);
  auto kinect = loadSection<KinectConfig>(options.config_dir + "/sim.yaml", "kinect", &loadKinectConfig);
  if (!kinect) return Error{kinect.error()};
  auto profilometer =
      loadSection<ProfilometerConfig>(options.config_dir + "/sim.yaml", "profilometer", &loadProfilometerConfig);
  if (!profilometer) return Error{profilometer.error()};

  JobSetupOptions setup_options;
  setup_options.config_dir = options.config_dir;
  setup_options.out = options.out;
  setup_options.probe = config->probe;
  setup_options.calibration_dir = options.calibration_dir;
  setup_options.roadmap_nodes = options.roadmap_nodes;
  setup_options.world = "accuracy_block";
  setup_options.progress = options.progress;
  setup_options.report = false;
  auto setup = prepareJob(setup_options);
  if (!setup) return Error{setup.error()};
  if (std::abs(setup->probe.approach_angle_deg - 90.0) > 1e-9) {
    return Error{"the accuracy test probes perpendicularly: probe '" + config->probe + "' approaches at " +
                 formatFixedOrDash(setup->probe.approach_angle_deg, 1) + " deg"};
  }
  if (!options.placement.empty() && options.placement != "speed_profile" && options.placement != "measured_poses") {
    return Error{"unknown sweep placement '" + options.placement + "' (speed_profile or measured_poses)"};
  }
  Context c{options, *setup, *config, *placement, *kinect, *profilometer, setup->progress};

  SimulatedAccuracyResult result;
  c.say("accuracy: " + std::to_string(config->orientations.size()) + " orientations x " +
        std::to_string(config->repeats) + " repeats, probe " + config->probe + ", calibration " +
        (setup->calibration_files.empty() ? std::string("CAD values") : setup->calibration_files.front() + " ..."));
  result.report = runReport(c, *world, setup->frames, setup->sweep.time_offset_s, config->orientations, config->repeats,
                            "accuracy");
  result.table = formatAccuracyTable(result.report);
  if (options.sources) {
    const SensingUnitFrames calibration = setup->frames;
    const std::vector<AccuracyOrientation>& source_orientations =
        options.sources_orientations.empty() ? config->orientations : options.sources_orientations;
    for (Source s : {Source::kNone, Source::kTcp, Source::kKinect, Source::kProfilometer, Source::kTiming,
                     Source::kController, Source::kEncoders, Source::kAll}) {
      ErrorSourceRow row;
      row.source = sourceName(s);
      const WorldConfig w = worldWith(s, *world, setup->cad_frames, setup->job);
      // The calibrated start delay belongs to the timing source (as the mounts to theirs).
      const double offset = (s == Source::kTiming || s == Source::kAll) ? setup->sweep.time_offset_s : 0.0;
      row.calibrated = runReport(c, w, beliefWith(s, true, setup->cad_frames, calibration), offset, source_orientations,
                                 options.sources_repeats, std::string("source ") + row.source + " (calibrated)");
      row.cad = runReport(c, w, beliefWith(s, false, setup->cad_frames, calibration), 0.0, source_orientations,
                          options.sources_repeats, std::string("source ") + row.source + " (CAD)");
      result.sources.push_back(std::move(row));
    }
    result.sources_table = formatErrorSourceTable(result.sources);
  }
  Json extra = {{"probe", config->probe},
                {"sweep_placement", options.placement.empty() ? setup->sweep.placement : options.placement},
                {"calibration", setup->calibration_files.empty() ? "cad" : "files"}};
  if (!result.sources.empty()) extra["error_sources"] = sourcesJson(result.sources);
  result.json = accuracyJson(result.report, extra);
  std::ofstream json(options.out + "/accuracy.json");
  json << result.json;
  if (!json) return Error{options.out + "/accuracy.json: cannot write"};
  std::ofstream(options.out + "/accuracy.txt")
      << result.table << (result.sources_table.empty() ? "" : "\n") << result.sources_table;
  return result;
}

}  // namespace leaf_probe
