#include "leaf_probe/sim/simulated_job.h"

#include <pcl/io/pcd_io.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "leaf_probe/calibration/calibration_files.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/planning/planner_config.h"
#include "leaf_probe/planning/roadmap.h"
#include "leaf_probe/sim/ground_truth.h"
#include "leaf_probe/sim/probe_scoring.h"
#include "leaf_probe/sim/simulated_chamber.h"

namespace leaf_probe {

namespace {

constexpr double kAuditSpacingM = 0.004;  // ground-truth surface sampling for the collision audit

template <typename T>
Result<T> loadSection(const std::string& file, const std::string& section,
                      Result<T> (*loader)(const YAML::Node&, const std::string&)) {
  auto yaml = loadYamlFile(file);
  if (!yaml) return Error{yaml.error()};
  return loader((*yaml)[section], file);
}

/// Points on every surface of the scene (leaves, stems, pots, walls), at most `spacing` apart.
std::vector<Eigen::Vector3d> sampleSurfaces(const TriangleMesh& mesh, double spacing) {
  std::vector<Eigen::Vector3d> points;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3d a = mesh.vertices[tri[0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[tri[1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[tri[2]].cast<double>();
    const double longest = std::max({(b - a).norm(), (c - a).norm(), (c - b).norm()});
    const int n = std::max(1, static_cast<int>(std::ceil(longest / spacing)));
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j <= n - i; ++j) {
        points.push_back(a + (b - a) * (static_cast<double>(i) / n) + (c - a) * (static_cast<double>(j) / n));
      }
    }
  }
  return points;
}

std::string jsonNumber(double v) {
  std::ostringstream os;
  os << std::setprecision(6) << v;
  return os.str();
}

/// summary.json's "calibration" (the files the pipeline believed and how far they are from the truth) and "world"
/// (the error sources in force: the true mounts' distance from the CAD values, timing, encoders).
std::string worldSummaryJson(const WorldConfig& world, const SensingUnitFrames& cad, const SensingUnitFrames& belief,
                             const std::vector<std::string>& files) {
  std::ostringstream os;
  os << "\"calibration\": {\"files\": [";
  for (size_t i = 0; i < files.size(); ++i) os << (i ? ", " : "") << "\"" << files[i] << "\"";
  os << "], \"cad\": " << (files.empty() ? "true" : "false")
     << ", \"tcp_error_mm\": " << jsonNumber((belief.tip_in_flange_m - world.tip_in_flange_m).norm() * 1e3)
     << ", \"kinect_error_mm\": " << jsonNumber(translationError(belief.T_flange_kinect, world.T_flange_kinect) * 1e3)
     << ", \"kinect_error_deg\": " << jsonNumber(rotationErrorDeg(belief.T_flange_kinect, world.T_flange_kinect))
     << ", \"profilometer_error_mm\": "
     << jsonNumber(translationError(belief.T_flange_profilometer, world.T_flange_profilometer) * 1e3)
     << ", \"profilometer_error_deg\": "
     << jsonNumber(rotationErrorDeg(belief.T_flange_profilometer, world.T_flange_profilometer)) << "}";
  os << ", \"world\": {\"tcp_error_mm\": " << jsonNumber((cad.tip_in_flange_m - world.tip_in_flange_m).norm() * 1e3)
     << ", \"kinect_error_mm\": " << jsonNumber(translationError(cad.T_flange_kinect, world.T_flange_kinect) * 1e3)
     << ", \"kinect_error_deg\": " << jsonNumber(rotationErrorDeg(cad.T_flange_kinect, world.T_flange_kinect))
     << ", \"profilometer_error_mm\": "
     << jsonNumber(translationError(cad.T_flange_profilometer, world.T_flange_profilometer) * 1e3)
     << ", \"profilometer_error_deg\": "
     << jsonNumber(rotationErrorDeg(cad.T_flange_profilometer, world.T_flange_profilometer))
     << ", \"start_delay_s\": " << jsonNumber(world.profilometer_start_delay_s)
     << ", \"jitter_s\": " << jsonNumber(world.profilometer_jitter_s)
     << ", \"encoder_noise_rad\": " << jsonNumber(world.encoder_noise_rad)
     << ", \"encoder_offset_max_rad\": " << jsonNumber(world.encoder_offset_rad.cwiseAbs().maxCoeff())
     << ", \"controller_accel_mps2\": " << jsonNumber(world.controller_accel_mps2)
     << ", \"controller_blend_s\": " << jsonNumber(world.controller_blend_s)
     << ", \"kinect_depth_bias_mm\": " << jsonNumber(world.kinect_depth_bias_m * 1e3) << "}";
  return os.str();
}

}  // namespace

Result<SimulatedJobResult> runSimulatedJob(const SimulatedJobOptions& options) {
  const auto started = std::chrono::steady_clock::now();
  auto log_line = [&](const std::string& text) {
    if (options.progress) options.progress(text);
  };
  auto config_overrides = options.job_overrides;

  // Configuration: every file strict; the first error stops the run before the arm moves.
  auto job = [&]() -> Result<ProbeJobConfig> {
    auto yaml = loadYamlFile(options.config_dir + "/job.yaml");
    if (!yaml) return Error{yaml.error()};
    return loadProbeJobConfig(*yaml, options.config_dir + "/job.yaml");
  }();
  if (!job) return Error{job.error()};
  if (config_overrides) config_overrides(*job);
  if (options.plants > 0) job->num_plants = options.plants;
  if (!options.probe.empty()) job->probe = options.probe;
  auto probes_yaml = loadYamlFile(options.config_dir + "/probes.yaml");
  if (!probes_yaml) return Error{probes_yaml.error()};
  auto probes = loadProbeSpecs(*probes_yaml, options.config_dir + "/probes.yaml");
  if (!probes) return Error{probes.error()};
  if (!probes->count(job->probe))
    return Error{"unknown probe '" + job->probe + "' (see " + options.config_dir + "/probes.yaml)"};
  const ProbeSpec probe = probes->at(job->probe);

  RobotConfig robot;
  auto arm = CollisionModelArm::fromRobotConfigFile(options.config_dir + "/robot.yaml", &robot);
  if (!arm) return Error{arm.error()};
  std::ifstream urdf_in(robot.urdf_path);
  std::stringstream urdf_text;
  urdf_text << urdf_in.rdbuf();
  auto cad_frames = sensingUnitFromUrdf(urdf_text.str());
  if (!cad_frames) return Error{robot.urdf_path + ": " + cad_frames.error()};
  // What the pipeline believes: its calibration files over the URDF's CAD values.
  const std::string calibration_dir =
      options.calibration_dir.empty() ? options.config_dir + "/calibration" : options.calibration_dir;
  std::vector<std::string> calibration_files;
  Result<SensingUnitFrames> frames = *cad_frames;
  if (calibration_dir != "cad") {
    std::vector<std::string> warnings;
    frames = applyCalibration(*cad_frames, calibration_dir, &calibration_files, &warnings);
    if (!frames) return Error{frames.error()};
    for (const std::string& w : warnings) log_line("warning: " + w);
  }
  // What is true: the world (never read by the pipeline; used to produce data and to score).
  auto world = loadSection<WorldConfig>(options.config_dir + "/sim.yaml", "world", &loadWorldConfig);
  if (!world) return Error{world.error()};
  if (options.world_overrides) options.world_overrides(*world);
  auto planner_config = loadPlannerConfigFile(options.config_dir + "/planner.yaml");
  if (!planner_config) return Error{planner_config.error()};
  auto sweep_config = loadSection<SweepAssemblerConfig>(options.config_dir + "/perception.yaml", "sweep_assembly",
                                                        &loadSweepAssemblerConfig);
  if (!sweep_config) return Error{sweep_config.error()};
  sweep_config->T_flange_scanner = frames->T_flange_profilometer;  // the calibration, not the truth
  auto leaf_config = loadSection<LeafSegmenterConfig>(options.config_dir + "/perception.yaml", "leaf_segmentation",
                                                      &loadLeafSegmenterConfig);
  if (!leaf_config) return Error{leaf_config.error()};
  auto kinect = loadSection<KinectConfig>(options.config_dir + "/sim.yaml", "kinect", &loadKinectConfig);
  if (!kinect) return Error{kinect.error()};
  auto profilometer =
      loadSection<ProfilometerConfig>(options.config_dir + "/sim.yaml", "profilometer", &loadProfilometerConfig);
  if (!profilometer) return Error{profilometer.error()};

  const std::string scene_file = std::filesystem::exists(options.scene) ? options.scene : sceneFilePath(options.scene);
  auto scene_config = loadSceneFile(scene_file);
  if (!scene_config) return Error{scene_config.error()};
  auto scene = buildScene(*scene_config);
  if (!scene) return Error{scene.error()};
  const std::string out = options.out.empty() ? "results/" + scene_config->name : options.out;

  // Roadmap: loaded when it matches the robot model and parameters, else built once and kept.
  RoadmapBuildConfig build = planner_config->roadmap;
  build.sample_lower_rad = robot.sampling.lower;
  build.sample_upper_rad = robot.sampling.upper;
  std::string roadmap_file = planner_config->roadmap_file;
  if (options.roadmap_nodes > 0) {
    build.nodes = options.roadmap_nodes;
    roadmap_file += ".n" + std::to_string(options.roadmap_nodes);
  }
  const uint64_t hash = roadmapHash(**arm, build);
  auto roadmap = loadRoadmap(roadmap_file, hash, rebuildCommand(build, roadmap_file));
  if (!roadmap) {
    log_line("roadmap: " + roadmap.error());
    log_line("roadmap: building N=" + std::to_string(build.nodes) + " K=" + std::to_string(build.neighbours) +
             " (once; kept in " + roadmap_file + ")");
    roadmap = buildRoadmap(**arm, build, stderrProgressBar());
    if (!roadmap) return Error{"roadmap build: " + roadmap.error()};
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(roadmap_file).parent_path(), ec);
    if (auto status = saveRoadmap(*roadmap, roadmap_file); !status) log_line("warning: " + status.error());
  }
  log_line("roadmap: " + std::to_string(roadmap->nodes.size()) + " nodes, " + std::to_string(roadmap->edges.size()) +
           " edges");
  PrmcePlanner planner(**arm, std::move(*roadmap), planner_config->online);

  auto truth = GroundTruth::create(*scene);
  if (!truth) return Error{"ground truth: " + truth.error()};
  const std::vector<Eigen::Vector3d> surface_points = sampleSurfaces(scene->mesh, kAuditSpacingM);
  const ObstaclePoints true_surfaces(surface_points);
  auto all_surfaces = GroundTruth::create(*scene, true);  // to name what an audited contact touches
  if (!all_surfaces) return Error{"ground truth: " + all_surfaces.error()};
  const PathValidator audit(**arm);
  auto hardware =
      SimulatedChamber::create(*scene, *frames, *world, *kinect, *profilometer, robot.home_rad, robot.limits);
  if (!hardware) return Error{hardware.error()};
  auto log = ResultsLog::open(out, options.resume);
  if (!log) return Error{log.error()};
  log_line("scene " + scene_config->name + ": " + std::to_string(scene->plant_count) + " plants; results in " + out);

  JobAudit totals;
  ProbeJobHooks hooks;
  hooks.progress = log_line;
  hooks.executing = [&](const std::vector<JointVector>& path, const std::string& what) {
    const ValidationReport report = audit.validate(path, true_surfaces);
    ++totals.paths;
    totals.samples += report.samples;
    if (!report.ok()) {
      ++totals.colliding_paths;
      std::string detail;
      std::vector<Obb> boxes;
      for (const JointVector& q : path) {
        (*arm)->boxesInBase(q, boxes);
        for (size_t b = 0; b < boxes.size() && detail.empty(); ++b) {
          if (!true_surfaces.anyInside(boxes[b])) continue;
          detail = "; the box on DH frame " + std::to_string((*arm)->boxes()[b].frame);
          for (const Eigen::Vector3d& p : surface_points) {
            if (!boxes[b].contains(p)) continue;
            const SurfaceQuery hit = (*all_surfaces)->closest(p, 0.01);
            detail += " touches " + (hit.found ? (*all_surfaces)->labels()[hit.label].name : std::string("?")) +
                      " at (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " + std::to_string(p.z()) +
                      ")";
            break;
          }
        }
        if (!detail.empty()) break;
      }
      log_line("AUDIT: " + what + " touches the true scene (" + std::to_string(report.obstacle_collisions) + " of " +
               std::to_string(report.samples) + " samples)" + detail);
    }
  };
  SimulatedChamber& chamber = **hardware;
  hooks.score = [&](ProbeAttempt& attempt, const JointVector&) {
    // Where the probe really was when the instrument fired (true joints, true tip), not where the job thinks.
    if (!chamber.lastMeasurement()) return;
    scoreAgainstGroundTruth(attempt, chamber.lastMeasurement()->T_base_flange, world->tip_in_flange_m, probe, **truth);
  };

  SweepAssembler assembler(*sweep_config);
  LeafSegmenter segmenter(*leaf_config);
  ProbeJob probe_job(*job, probe, **arm, robot.sampling, *frames, planner, assembler, segmenter, **hardware, *log,
                     hooks);
  auto summary = probe_job.run();
  if (!summary) {
    return Error{summary.error() + " (rows recorded so far are in " + log->path() + "; --resume goes on)"};
  }

  // Clouds and ground truth beside the rows, so every run can be inspected and scored again.
  for (const PlantResult& plant : summary->plants) {
    if (plant.segmentation.cloud && !plant.segmentation.cloud->empty()) {
      pcl::io::savePCDFileBinary(out + "/plant_" + std::to_string(plant.box.id) + "_scan.pcd",
                                 *plant.segmentation.cloud);
    }
  }
  if (auto status = exportGroundTruth(*scene, out + "/ground_truth"); !status) log_line("warning: " + status.error());
  totals.hardware_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  const std::string report = formatJobReport(*summary, totals, scene_config->name, job->probe);
  std::ofstream(out + "/summary.txt") << report;
  if (auto status = writeJobSummaryJson(*summary, totals, out + "/summary.json",
                                        worldSummaryJson(*world, *cad_frames, *frames, calibration_files));
      !status) {
    log_line("warning: " + status.error());
  }
  SimulatedJobResult result;
  result.summary = std::move(*summary);
  result.audit = totals;
  result.report = report;
  result.results_dir = out;
  result.calibration_files = calibration_files;
  result.world = *world;
  return result;
}

}  // namespace leaf_probe
