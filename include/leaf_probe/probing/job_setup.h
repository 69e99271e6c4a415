// The composition root of a probing job, shared by every way of running one (the probe_job tool, the in-process
// simulated chamber, the ROS coordinator on mock or real hardware): loads and checks every configuration file
// before the arm moves, loads (or builds once) the roadmap, opens the results folder, and after the run writes the
// clouds and the summary beside the rows. The hardware is injected: the job never knows which it drives.
#pragma once

#include <chrono>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/planning/prmce_planner.h"
#include "leaf_probe/probing/job_report.h"
#include "leaf_probe/probing/leaf_segmentation_provider.h"
#include "leaf_probe/probing/local_chamber_hardware.h"
#include "leaf_probe/probing/motion_planner.h"
#include "leaf_probe/probing/probe_job.h"
#include "leaf_probe/probing/study_recorder.h"
#include "leaf_probe/robot/robot_config.h"

namespace leaf_probe {

struct JobSetupOptions {
  std::string config_dir = configDir();
  std::string out;      ///< results folder (required)
  bool resume = false;  ///< continue the job recorded in `out`; refused when it was another job
  std::string probe;    ///< probe spec name; empty = job.yaml
  std::string order;    ///< visit order, paper or shortest; empty = job.yaml
  /// The calibration files the pipeline believes (tcp.yaml, kinect_handeye.yaml, profilometer.yaml); empty =
  /// <config_dir>/calibration; "cad": none, the URDF's CAD values.
  std::string calibration_dir;
  std::optional<int> plants;         ///< number of plants; unset = job.yaml (must be >= 1)
  std::optional<int> roadmap_nodes;  ///< roadmap size; unset = planner.yaml (must be >= 1)
  /// What the job runs against (scene name, "robot"): recorded with the results; a resume must match it.
  std::string world;
  std::function<void(ProbeJobConfig&)> job_overrides;  ///< adjust job.yaml's settings (tests)
  std::function<void(const std::string&)> progress;
  bool report = true;  ///< run scripts/report at the end (report.html, figures); a failure is only a warning
  /// A study (SQLite file, created when missing) the job is recorded in: stable leaf ids, every attempt and reading.
  std::string study;
  /// The chamber the study belongs to (a study of another is refused); empty = `world`.
  std::string chamber;
  /// With a study: visit only the leaves probed in each plant's last job, at the spot probed then (within
  /// revisit_tolerance_m).
  bool revisit = false;
  /// A degraded scan stops the job (job.yaml scanning.strict; true here overrides a false there).
  bool strict = false;
  double revisit_tolerance_m = 0.005;
};

/// `<results>/job.log`: every progress line and every candidate's detail, stamped with the time since the job
/// started. Lines from before the folder exists wait until it does.
class JobLog {
 public:
  JobLog();
  void open(const std::string& path);
  void write(const std::string& text);

 private:
  std::chrono::steady_clock::time_point started_;
  std::ofstream out_;
  std::vector<std::string> pending_;
};

/// Everything a job needs besides its hardware.
struct JobSetup {
  std::string config_dir;
  std::string world;
  ProbeJobConfig job;
  ProbeSpec probe;
  RobotConfig robot;
  std::unique_ptr<CollisionModelArm> arm;
  SensingUnitFrames cad_frames;                ///< the URDF's CAD values
  SensingUnitFrames frames;                    ///< what the pipeline believes: the calibration over the CAD values
  std::vector<std::string> calibration_files;  ///< the files applied; empty: CAD values
  SweepAssemblerConfig sweep;
  std::unique_ptr<SweepAssembler> assembler;
  std::unique_ptr<LeafSegmenter> segmenter;
  std::unique_ptr<PrmcePlanner> planner;
  /// The job's planning and segmentation (probe_coordinator: the prmce_planner and leaf_segmenter services; not
  /// owned); null = `planner` and `segmenter` above, in this process.
  MotionPlanner* motion_planner = nullptr;
  LeafSegmentationProvider* leaf_segmentation = nullptr;
  std::string out;
  std::unique_ptr<ResultsLog> log;
  std::function<void(const std::string&)> progress;  ///< the caller's progress, also written to job.log
  std::shared_ptr<JobLog> job_log;
  bool report = true;
  std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();
  /// Unique per job (kept by a resume): <UTC start>-<random>; the configuration's hash is config_hash.
  std::string job_id;
  std::string config_hash;
  std::string started_utc;
  std::unique_ptr<StudyRecorder> study;  ///< null: no study
  bool revisit = false;                  ///< the job visits the leaves of the study's last job (JobSetupOptions)

  /// The mapping settings for a LocalChamberHardware (job.yaml mapping section, the calibrated Kinect mount).
  LocalMappingConfig localMapping() const;
};

/// Loads and checks everything; the first error stops the job before the arm moves.
Result<JobSetup> prepareJob(const JobSetupOptions& options);

/// The robot the pipeline believes: robot.yaml's URDF with the sensor mounts and probe tip of the calibration files
/// in `calibration_dir` ("cad": the URDF's own values), so its collision boxes sit where its tf says. The job
/// (prepareJob) and the prmce_planner node build their arm with this, so their roadmaps agree.
Result<std::unique_ptr<CollisionModelArm>> pipelineArmModel(const std::string& robot_yaml,
                                                            const std::string& calibration_dir,
                                                            RobotConfig* robot_out = nullptr,
                                                            SensingUnitFrames* frames_out = nullptr,
                                                            std::vector<std::string>* calibration_files = nullptr,
                                                            std::vector<std::string>* warnings = nullptr);

/// Where the job ran and what audited it, for the summary.
struct JobRunContext {
  std::string transport = "in_process";      ///< "in_process" or "ros"
  JobAudit audit;                            ///< what an independent audit found (simulation); zeros elsewhere
  Json summary_json_extra = Json::object();  ///< more top-level members for summary.json (the simulated world)
  /// Called once the job has run, before the summary is written: an audit kept outside this process (the
  /// simulation's sim_auditor node) fills `audit` here.
  std::function<void(JobAudit&)> finish_audit;
  /// The hardware's clock in seconds (ROS time: /clock in simulation); unset: the job has no clock of its own. The
  /// summary then gives the real-time factor the simulation achieved (lockstep: slower when the PC is busy).
  std::function<double()> clock_s;
};

struct JobRunResult {
  ProbeJobSummary summary;
  std::string report;         ///< the summary figures (the head of summary.txt), as printed
  std::string outliers;       ///< one line naming the flagged moves of the outcome table (in summary.txt)
  std::string report_tables;  ///< what scripts/report printed (Table 4 and 5 next to the paper's); empty if none
};

/// Runs the job on `hardware` and writes plant_<i>_scan.pcd, summary.txt and summary.json into the results folder.
/// `context` may be filled while the job runs (the hooks of an audit); its wall time is set here.
Result<JobRunResult> runJob(JobSetup& setup, ChamberHardware& hardware, const ProbeJobHooks& hooks,
                            JobRunContext& context);

}  // namespace leaf_probe
