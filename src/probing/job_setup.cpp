#include "leaf_probe/probing/job_setup.h"

#include <pcl/io/pcd_io.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <optional>
#include <random>
#include <sstream>

#include "leaf_probe/calibration/calibration_files.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/planning/planner_config.h"
#include "leaf_probe/planning/roadmap.h"
#include "leaf_probe/probing/report_script.h"

namespace leaf_probe {

namespace {

std::string fixedText(double v, int precision) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", precision, v);
  return text;
}

constexpr const char* kIdentityFile = "job_identity.yaml";

std::string readText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

/// FNV-1a over the configuration files that decide what a job does: a resumed job must be the same job.
std::string configurationHash(const std::string& config_dir) {
  uint64_t h = 1469598103934665603ull;
  for (const char* name : {"job.yaml", "probes.yaml", "perception.yaml", "planner.yaml", "robot.yaml"}) {
    for (const unsigned char c : readText(config_dir + "/" + name)) {
      h ^= c;
      h *= 1099511628211ull;
    }
  }
  std::ostringstream os;
  os << std::hex << h;
  return os.str();
}

/// A job as its folder records it: job_identity.yaml holds what it ran against (checked on resume) and its own id and
/// start time (kept by a resume).
struct JobRun {
  std::string job_id;
  std::string started_utc;
};

/// A new job's id: its start in UTC and a random suffix, so that two jobs started in the same second differ.
std::string newJobId(const std::string& started_utc) {
  std::string compact;
  for (char c : started_utc.substr(0, 19)) {
    if (c != '-' && c != ':') compact += c;
  }
  std::random_device device;
  char suffix[8];
  std::snprintf(suffix, sizeof(suffix), "%04x", static_cast<unsigned>(device() & 0xFFFFu));
  return compact + "Z-" + suffix;
}

/// The identity of a job: what it ran against, with which probe and configuration. Written when a job starts; a
/// resume of another job is refused.
Result<JobRun> checkOrWriteIdentity(const std::string& out, bool resume,
                                    const std::map<std::string, std::string>& identity, const std::string& study) {
  const std::string file = out + "/" + kIdentityFile;
  JobRun run;
  if (resume && std::filesystem::exists(file)) {
    auto yaml = loadYamlFile(file);
    if (!yaml) return Error{yaml.error()};
    for (const auto& [key, value] : identity) {
      const YAML::Node recorded = (*yaml)[key];
      const std::string was = recorded ? recorded.as<std::string>() : "(not recorded)";
      if (was != value) {
        return Error{"--resume refused: " + out + " holds another job (" + key + " was '" + was + "', now '" + value +
                         "'); use a new results folder",
                     ErrorCode::kInvalidInput};
      }
    }
    // Folders of older versions have no id of their own: the resumed job gets one now.
    run.started_utc = (*yaml)["started_utc"] ? (*yaml)["started_utc"].as<std::string>() : utcNow();
    run.job_id = (*yaml)["job_id"] ? (*yaml)["job_id"].as<std::string>() : newJobId(run.started_utc);
    if ((*yaml)["job_id"]) return run;
  } else {
    run.started_utc = utcNow();
    run.job_id = newJobId(run.started_utc);
  }
  const std::string partial = file + ".tmp";
  {
    std::ofstream os(partial);
    for (const auto& [key, value] : identity) os << key << ": \"" << value << "\"\n";
    os << "job_id: \"" << run.job_id << "\"\nstarted_utc: \"" << run.started_utc << "\"\n";
    // Not part of the identity (the configuration hash): where the job's leaves and readings went, for the report.
    if (!study.empty()) {
      std::error_code ec;
      const std::filesystem::path absolute = std::filesystem::absolute(study, ec);
      os << "study: \"" << (ec ? study : absolute.lexically_normal().string()) << "\"\n";
    }
    if (!os) return Error{file + ": cannot write"};
  }
  std::error_code ec;
  std::filesystem::rename(partial, file, ec);
  if (ec) return Error{file + ": cannot write: " + ec.message()};
  return run;
}

/// A short, stable name of a job's identity, stamped on every row of its results log.
std::string jobId(const std::map<std::string, std::string>& identity) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (const auto& [key, value] : identity) {
    for (const unsigned char c : key + "=" + value + ";") {
      h ^= c;
      h *= 1099511628211ull;
    }
  }
  std::ostringstream os;
  os << std::hex << std::setw(16) << std::setfill('0') << h;
  return os.str().substr(0, 12);
}

/// The options' own checks, before any file is opened.
Status checkJobOptions(const JobSetupOptions& options) {
  if (options.out.empty()) return Error{"a results folder must be given (a job never writes where it was not told)"};
  // Refused before anything else opens (the study, the roadmap): a folder holding a job is only ever resumed.
  if (!options.resume && std::filesystem::exists(options.out + "/probe_attempts.csv")) {
    return Error{options.out +
                     " holds a job (probe_attempts.csv): resume it or choose another results folder "
                     "(nothing is overwritten)",
                 ErrorCode::kInvalidInput};
  }
  if (options.plants && *options.plants < 1) {
    return Error{"the number of plants must be at least 1 (got " + std::to_string(*options.plants) + ")"};
  }
  if (options.roadmap_nodes && *options.roadmap_nodes < 1) {
    return Error{"the roadmap needs at least 1 node (got " + std::to_string(*options.roadmap_nodes) + ")"};
  }
  return Status::Ok();
}

/// job.yaml with the options' overrides, and the probe it names from probes.yaml.
Status loadJobAndProbe(const JobSetupOptions& options, JobSetup& setup) {
  const std::string& dir = options.config_dir;
  auto job = [&]() -> Result<ProbeJobConfig> {
    auto yaml = loadYamlFile(dir + "/job.yaml");
    if (!yaml) return Error{yaml.error()};
    return loadProbeJobConfig(*yaml, dir + "/job.yaml");
  }();
  if (!job) return Error{job.error()};
  setup.job = *job;
  if (options.job_overrides) options.job_overrides(setup.job);
  if (options.plants) setup.job.num_plants = *options.plants;
  if (!options.probe.empty()) setup.job.probe = options.probe;
  if (options.strict) setup.job.scan_strict = true;
  if (!options.order.empty()) {
    auto order = visitOrderFromString(options.order);
    if (!order) return Error{order.error()};
    setup.job.order = *order;
  }
  auto probes_yaml = loadYamlFile(dir + "/probes.yaml");
  if (!probes_yaml) return Error{probes_yaml.error()};
  auto probes = loadProbeSpecs(*probes_yaml, dir + "/probes.yaml");
  if (!probes) return Error{probes.error()};
  if (!probes->count(setup.job.probe)) {
    std::string known;
    for (const auto& [name, spec] : *probes) known += (known.empty() ? "" : ", ") + name;
    return Error{"unknown probe '" + setup.job.probe + "' (" + dir + "/probes.yaml has: " + known + ")"};
  }
  setup.probe = probes->at(setup.job.probe);
  return Status::Ok();
}

/// The arm, the sweep assembler and the leaf segmenter; returns planner.yaml (its roadmap is loaded next).
Result<PlannerConfig> loadArmAndPerception(const JobSetupOptions& options, JobSetup& setup) {
  const std::string& dir = options.config_dir;
  const auto& say = setup.progress;
  // What the pipeline believes: its calibration files over the URDF's CAD values, in its tf and its boxes alike.
  const std::string calibration_dir = options.calibration_dir.empty() ? dir + "/calibration" : options.calibration_dir;
  std::vector<std::string> warnings;
  auto arm = pipelineArmModel(dir + "/robot.yaml", calibration_dir, &setup.robot, &setup.frames,
                              &setup.calibration_files, &warnings);
  if (!arm) return Error{arm.error()};
  setup.arm = std::move(*arm);
  for (const std::string& w : warnings) say("warning: " + w);
  auto cad = sensingUnitFromUrdf(readText(setup.robot.urdf_path));
  if (!cad) return Error{setup.robot.urdf_path + ": " + cad.error()};
  setup.cad_frames = *cad;
  auto planner_config = loadPlannerConfigFile(dir + "/planner.yaml");
  if (!planner_config) return Error{planner_config.error()};
  auto sweep = loadSection<SweepAssemblerConfig>(dir + "/perception.yaml", "sweep_assembly", &loadSweepAssemblerConfig);
  if (!sweep) return Error{sweep.error()};
  setup.sweep = *sweep;
  setup.sweep.T_flange_scanner = setup.frames.T_flange_profilometer;  // the calibration, not the truth
  if (auto offset = profilometerTimeOffset(calibration_dir); !offset) {
    return Error{offset.error()};
  } else {
    setup.sweep.time_offset_s = *offset;  // the profilometer's calibrated start delay (0 when not calibrated)
  }
  setup.job.scan_voxel_size_m = setup.sweep.voxel_size_m;
  setup.assembler = std::make_unique<SweepAssembler>(setup.sweep);
  auto leaf = loadSection<LeafSegmenterConfig>(dir + "/perception.yaml", "leaf_segmentation", &loadLeafSegmenterConfig);
  if (!leaf) return Error{leaf.error()};
  setup.segmenter = std::make_unique<LeafSegmenter>(*leaf);
  return std::move(*planner_config);
}

/// Roadmap: loaded when it matches the robot model and parameters, else built once and kept.
Result<Roadmap> loadOrBuildRoadmap(const JobSetup& setup, const PlannerConfig& planner_config,
                                   const std::optional<int>& roadmap_nodes,
                                   const std::function<void(const std::string&)>& say) {
  RoadmapBuildConfig build = planner_config.roadmap;
  build.sample_lower_rad = setup.robot.sampling.lower;
  build.sample_upper_rad = setup.robot.sampling.upper;
  std::string roadmap_file = planner_config.roadmap_file;
  if (roadmap_nodes) {
    build.nodes = *roadmap_nodes;
    roadmap_file += ".n" + std::to_string(*roadmap_nodes);
  }
  const uint64_t hash = roadmapHash(*setup.arm, build);
  auto roadmap = loadRoadmap(roadmap_file, hash, rebuildCommand(build, roadmap_file));
  if (!roadmap) {
    say("roadmap: " + roadmap.error());
    say("roadmap: building N=" + std::to_string(build.nodes) + " K=" + std::to_string(build.neighbours) +
        " (once; kept in " + roadmap_file + ")");
    roadmap = buildRoadmap(*setup.arm, build, stderrProgressBar());
    if (!roadmap) return Error{"roadmap build: " + roadmap.error()};
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(roadmap_file).parent_path(), ec);
    if (auto status = saveRoadmap(*roadmap, roadmap_file); !status) say("warning: " + status.error());
  }
  say("roadmap: " + std::to_string(roadmap->nodes.size()) + " nodes, " + std::to_string(roadmap->edges.size()) +
      " edges");
  return roadmap;
}

/// The results folder: created, and its identity checked (a resume) or written (a new job).
Status openResultsFolder(const JobSetupOptions& options, const std::string& dir, JobSetup& setup) {
  // The identity is checked before the log is opened: a refused resume leaves the folder as it was.
  const std::map<std::string, std::string> identity = {{"world", options.world},
                                                       {"probe", setup.job.probe},
                                                       {"num_plants", std::to_string(setup.job.num_plants)},
                                                       {"configuration", configurationHash(dir)}};
  if (options.revisit && options.study.empty()) {
    return Error{"--revisit needs a study (--study FILE): the leaves of last time are in it", ErrorCode::kInvalidInput};
  }
  std::error_code ec;
  std::filesystem::create_directories(options.out, ec);
  if (ec) return Error{options.out + ": cannot create results folder: " + ec.message()};
  if (options.resume && !std::filesystem::exists(options.out + "/probe_attempts.csv")) {
    return Error{
        "nothing to resume in " + options.out + " (no probe_attempts.csv): check the folder, or start a new job",
        ErrorCode::kInvalidInput};
  }
  setup.config_hash = jobId(identity);
  if (options.resume || !std::filesystem::exists(options.out + "/probe_attempts.csv")) {
    auto run = checkOrWriteIdentity(options.out, options.resume, identity, options.study);
    if (!run) return Error{run.error()};
    setup.job_id = run->job_id;
    setup.started_utc = run->started_utc;
  }
  return Status::Ok();
}

/// The study the job is recorded in (options.study is not empty).
Status openStudy(const JobSetupOptions& options, JobSetup& setup) {
  StudyRecorderConfig study;
  study.chamber = options.chamber.empty() ? options.world : options.chamber;
  study.job_id = setup.job_id;
  study.config_hash = setup.config_hash;
  study.started_utc = setup.started_utc;
  study.resume = options.resume;
  study.revisit = options.revisit;
  study.revisit_tolerance_m = options.revisit_tolerance_m;
  setup.revisit = options.revisit;
  auto recorder = StudyRecorder::open(options.study, study);
  if (!recorder) return Error{recorder.error(), recorder.code()};
  setup.study = std::move(*recorder);
  setup.progress("study: " + options.study + " (job " + setup.job_id +
                 (options.revisit ? ", revisiting last time's leaves" : "") + ")");
  return Status::Ok();
}

/// The caller's hooks with the job's progress and detail (both into job.log) and, with a study, its identification
/// of the plants and leaves.
ProbeJobHooks jobHooks(JobSetup& setup, const ProbeJobHooks& caller_hooks) {
  ProbeJobHooks hooks = caller_hooks;
  hooks.progress = setup.progress;
  hooks.detail = [log = setup.job_log](const std::string& text) { log->write(text); };
  if (setup.study) {
    hooks.identify = [&setup](std::vector<PlantResult>& plants) -> Status {
      const auto t = std::chrono::steady_clock::now();
      if (auto status = setup.study->identify(plants); !status) return status;
      for (const PlantIdentity& p : setup.study->identities()) {
        setup.progress("study: plant " + std::to_string(p.plant_box_id) + " is study plant " +
                       std::to_string(p.study_plant) + (p.new_plant ? " (new)" : "") + ": " +
                       std::to_string(p.matched) + " leaves known, " + std::to_string(p.new_leaves) + " new, " +
                       std::to_string(p.missing) + " missing (turn " + fixedText(p.turn_deg, 1) + " deg, fit " +
                       fixedText(p.fitness_rms_m * 1e3, 2) + " mm, " + fixedText(p.matching_ms, 0) + " ms)" +
                       (p.refusal.empty() ? "" : "; warning: " + p.refusal));
      }
      setup.progress("study: leaves identified in " +
                     fixedText(std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(), 2) + " s");
      return Status::Ok();
    };
    hooks.leaves_to_reach = [&setup](const PlantBox& box) { return setup.study->leavesToReach(box); };
  }
  return hooks;
}

/// A job that stopped: said in job.log, its study closed as cancelled or failed; the error to return.
Error jobStopped(JobSetup& setup, const std::string& error, ErrorCode code) {
  const std::string why = error + " (rows recorded so far are in " + setup.log->path() + "; resume goes on)";
  setup.job_log->write("job stopped: " + why);
  if (setup.study) {
    const bool cancelled = code == ErrorCode::kCancelled;
    if (auto status = setup.study->finish(cancelled ? "cancelled" : "failed", ""); !status) {
      setup.job_log->write("warning: " + status.error());
    }
  }
  return Error{why, code};
}

/// A refused registration breaks the plant's series (its leaves got new ids): the job says so at the end too.
void addStudyWarnings(const StudyRecorder& study, ProbeJobSummary& summary) {
  for (const PlantIdentity& p : study.identities()) {
    if (!p.refusal.empty()) {
      summary.warnings.push_back("study plant " + std::to_string(p.study_plant) + ": " + p.refusal +
                                 " (today's leaves got new ids; yesterday's are marked missing)");
    }
  }
}

/// Clouds beside the rows, so every run can be inspected and scored again.
void writePlantClouds(const JobSetup& setup, const std::vector<PlantResult>& plants) {
  for (const PlantResult& plant : plants) {
    if (plant.segmentation.cloud && !plant.segmentation.cloud->empty()) {
      const std::string file = setup.out + "/plant_" + std::to_string(plant.box.id) + "_scan.pcd";
      const auto warn = [&](const std::string& why) {
        if (setup.progress) setup.progress("warning: " + file + ": not written" + why);
      };
      try {  // PCL throws when the file cannot be opened; the rows are already safe, so a failed copy only warns
        if (pcl::io::savePCDFileBinary(file, *plant.segmentation.cloud) != 0) warn("");
      } catch (const std::exception& e) {
        warn(std::string(" (") + e.what() + ")");
      }
    }
  }
}

/// summary.txt and summary.json, and the study closed with the summary in it; the report's text.
JobRunResult writeSummaries(JobSetup& setup, ProbeJobSummary& summary, const JobRunContext& context) {
  JobRunResult result;
  result.report = formatJobReport(summary, context.audit, setup.world, setup.job.probe);
  result.outliers = formatOutliers(summary.attempts);
  std::ofstream(setup.out + "/summary.txt") << result.report << result.outliers << "\n"
                                            << formatOutcomeTable(summary.attempts);
  if (auto status =
          writeJobSummaryJson(summary, context.audit, setup.out + "/summary.json", context.summary_json_extra);
      !status) {
    setup.progress("warning: " + status.error());
  }
  if (setup.study) {
    std::ifstream json(setup.out + "/summary.json");
    const std::string text((std::istreambuf_iterator<char>(json)), std::istreambuf_iterator<char>());
    if (auto status = setup.study->finish(summary.warnings.empty() ? "done" : "degraded", text); !status) {
      summary.warnings.push_back(status.error());
      setup.progress("warning: " + status.error());
    }
  }
  return result;
}

/// scripts/report over the results folder (report.html, figures); a failure is only a warning.
void runReport(const JobSetup& setup, JobRunResult& result) {
  auto tables = runReportScript(packageDir() + "/scripts/report", setup.out);
  if (tables) {
    result.report_tables = *tables;
    setup.progress("report: " + setup.out + "/report.html");
  } else {
    setup.progress("warning: " + tables.error());
  }
}

}  // namespace

JobLog::JobLog() : started_(std::chrono::steady_clock::now()) {}

void JobLog::open(const std::string& path) {
  out_.open(path, std::ios::app);
  for (const std::string& line : pending_) out_ << line << '\n';
  out_ << std::flush;
  pending_.clear();
}

void JobLog::write(const std::string& text) {
  // The clock time (UTC) of the lab, and the time since the job started.
  char elapsed[32];
  std::snprintf(elapsed, sizeof(elapsed), " [%7.1f s] ",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count());
  const std::string stamp = utcNow() + elapsed;
  if (out_.is_open()) {
    out_ << stamp << text << '\n' << std::flush;
  } else {
    pending_.push_back(stamp + text);
  }
}

LocalMappingConfig JobSetup::localMapping() const {
  LocalMappingConfig c;
  c.mapper = job.mapper;
  c.T_flange_camera = frames.T_flange_kinect;
  return c;
}

Result<JobSetup> prepareJob(const JobSetupOptions& options) {
  JobSetup setup;
  setup.config_dir = options.config_dir;
  setup.world = options.world;
  setup.report = options.report;
  setup.job_log = std::make_shared<JobLog>();
  setup.progress = [log = setup.job_log, progress = options.progress](const std::string& text) {
    log->write(text);
    if (progress) progress(text);
  };
  const auto& say = setup.progress;
  if (auto status = checkJobOptions(options); !status) return status.failure();
  const std::string& dir = options.config_dir;
  // Configuration: every file strict; the first error stops the run before the arm moves.
  if (auto status = loadJobAndProbe(options, setup); !status) return status.failure();
  auto planner_config = loadArmAndPerception(options, setup);
  if (!planner_config) return planner_config.failure();
  auto roadmap = loadOrBuildRoadmap(setup, *planner_config, options.roadmap_nodes, say);
  if (!roadmap) return roadmap.failure();
  setup.planner = std::make_unique<PrmcePlanner>(*setup.arm, std::move(*roadmap), planner_config->online);
  if (auto status = openResultsFolder(options, dir, setup); !status) return status.failure();
  // A study is opened (and refused: another chamber, a newer schema, another writer) before the arm moves.
  if (!options.study.empty()) {
    if (auto status = openStudy(options, setup); !status) return status.failure();
  }
  auto log = ResultsLog::open(options.out, options.resume, {setup.job.probe, setup.job_id});
  if (!log) return Error{log.error()};
  setup.log = std::make_unique<ResultsLog>(std::move(*log));
  if (setup.study)
    setup.log->setMirror([study = setup.study.get()](const ProbeAttempt& a) { return study->record(a); });
  setup.out = options.out;
  setup.job_log->open(options.out + "/job.log");
  return setup;
}

Result<std::unique_ptr<CollisionModelArm>> pipelineArmModel(const std::string& robot_yaml,
                                                            const std::string& calibration_dir, RobotConfig* robot_out,
                                                            SensingUnitFrames* frames_out,
                                                            std::vector<std::string>* calibration_files,
                                                            std::vector<std::string>* warnings) {
  auto robot = loadRobotConfigFile(robot_yaml);
  if (!robot) return Error{robot.error()};
  const std::string urdf_xml = readText(robot->urdf_path);
  if (urdf_xml.empty()) return Error{robot_yaml + ": cannot read URDF " + robot->urdf_path};
  auto frames = sensingUnitFromUrdf(urdf_xml);
  if (!frames) return Error{robot->urdf_path + ": " + frames.error()};
  std::string urdf = urdf_xml;
  if (calibration_dir != "cad") {
    auto calibrated = applyCalibration(*frames, calibration_dir, calibration_files, warnings);
    if (!calibrated) return Error{calibrated.error()};
    *frames = *calibrated;
    auto calibrated_urdf = urdfWithCalibration(urdf_xml, *frames);
    if (!calibrated_urdf) return Error{robot->urdf_path + " with " + calibration_dir + ": " + calibrated_urdf.error()};
    urdf = *calibrated_urdf;
  }
  auto model = CollisionModel::fromUrdfString(urdf);
  if (!model) return Error{robot->urdf_path + ": " + model.error()};
  if (robot_out) *robot_out = *robot;
  if (frames_out) *frames_out = *frames;
  auto arm = std::make_unique<CollisionModelArm>(std::move(*model), urdf, robot->limits);
  arm->setSelfClearance(robot->self_collision_clearance_m);
  arm->setFixedClearance(robot->fixed_parts_clearance_m);
  return arm;
}

Result<JobRunResult> runJob(JobSetup& setup, ChamberHardware& hardware, const ProbeJobHooks& caller_hooks,
                            JobRunContext& context) {
  const ProbeJobHooks hooks = jobHooks(setup, caller_hooks);
  InProcessMotionPlanner local_planner(*setup.planner);
  InProcessLeafSegmentation local_segmentation(*setup.segmenter);
  MotionPlanner& planner = setup.motion_planner ? *setup.motion_planner : local_planner;
  // Another process's segmentation carries no spot tester; a revisit day rebuilds it here (in process it is built).
  std::optional<WithSpotTester> with_spot_tester;
  if (setup.leaf_segmentation && setup.revisit) with_spot_tester.emplace(*setup.leaf_segmentation, *setup.segmenter);
  LeafSegmentationProvider& segmentation = with_spot_tester          ? *with_spot_tester
                                           : setup.leaf_segmentation ? *setup.leaf_segmentation
                                                                     : local_segmentation;
  ProbeJob probe_job(setup.job, setup.probe, *setup.arm, setup.robot.sampling, setup.frames, planner, segmentation,
                     hardware, *setup.log, hooks);
  const double clock_start_s = context.clock_s ? context.clock_s() : 0.0;
  const auto wall_start = std::chrono::steady_clock::now();
  auto summary = probe_job.run();
  if (context.clock_s) context.audit.clock_seconds = context.clock_s() - clock_start_s;
  const double job_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (!summary) return jobStopped(setup, summary.error(), summary.code());
  summary->transport = context.transport;
  if (setup.study) addStudyWarnings(*setup.study, *summary);
  if (context.finish_audit) context.finish_audit(context.audit);
  writePlantClouds(setup, summary->plants);
  context.audit.hardware_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - setup.started).count();
  if (context.clock_s && job_wall_s > 0.0) {
    setup.progress("clock: " + std::to_string(context.audit.clock_seconds) + " s on the hardware's clock in " +
                   std::to_string(job_wall_s) + " s wall (real-time factor " +
                   std::to_string(context.audit.clock_seconds / job_wall_s) + ")");
  }
  JobRunResult result = writeSummaries(setup, *summary, context);
  if (setup.report) runReport(setup, result);
  result.summary = std::move(*summary);
  return result;
}

}  // namespace leaf_probe
