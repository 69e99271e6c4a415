// The main job against the simulated chamber (the embedded default): loads every config file (strict), builds or
// loads the roadmap, renders the scene into the simulated sensors, runs ProbeJob, audits every executed path
// against the scene's true surfaces, scores each probe against ground truth and writes the results folder
// (probe_attempts.csv, chamber_map.pcd, plant_<i>_scan.pcd, plant_<i>_segments.pcd, segments.csv, candidates.csv,
// ground_truth_*, summary.txt with the outcome table, summary.json, job.log with every progress and detail line,
// and, from scripts/report, report.html and the figures).
// The pipeline believes its calibration files; the chamber is the world of config/sim.yaml's `world` section.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "leaf_probe/common/json.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/result.h"
#include "leaf_probe/probing/job_report.h"
#include "leaf_probe/probing/probe_job.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {

struct SimulatedJobOptions {
  std::string config_dir = packageDir() + "/config";
  std::string scene = "mockup_four_plants";  ///< config/scenes/<name>.yaml, or a path
  std::string out;                           ///< results folder; default results/<scene>
  bool resume = false;                       ///< continue the job recorded in `out`
  std::string probe;                         ///< probe spec name; default from job.yaml
  std::optional<int> plants;                 ///< number of plants (>= 1); default from job.yaml
  std::optional<int> roadmap_nodes;          ///< roadmap size (>= 1); default from planner.yaml
  std::string order;                         ///< visit order, paper|shortest; default from job.yaml
  /// The pipeline's calibration files (tcp.yaml, kinect_handeye.yaml, profilometer.yaml); default
  /// <config_dir>/calibration; "cad": none, the URDF's CAD values (to show what the calibration is worth).
  std::string calibration_dir;
  std::function<void(ProbeJobConfig&)> job_overrides;  ///< adjust job.yaml's settings (tests)
  std::function<void(WorldConfig&)> world_overrides;   ///< adjust the simulated world's truth (tests)
  std::function<void(const std::string&)> progress;
  std::function<void(const JobStageEvent&)> stage;
  /// Called with the job's hardware once it exists and with nullptr when the job has ended (abort() cancels it).
  std::function<void(ChamberHardware*)> hardware_ready;
  /// Display observers passed to the job (plants_found, plant_segmented, attempt_recorded; executing after the
  /// audit's own); its other hooks are set here.
  ProbeJobHooks observers;
  /// The job plans through this instead of the in-process planner it is given (tests: a planner that goes away).
  std::function<std::unique_ptr<MotionPlanner>(PrmcePlanner&)> motion_planner;
  bool report = true;  ///< run scripts/report at the end (report.html, figures); a failure is only a warning
  /// A study to record the job in (SQLite; created when missing), and whether to revisit last time's leaves.
  std::string study;
  bool revisit = false;
  bool strict = false;  ///< a degraded scan stops the job (JobSetupOptions::strict)
  std::string chamber;  ///< the study's chamber; empty = the scene's name
  /// The world's day (config/sim.yaml world.day): the plants that many days older, the pots turned and shifted.
  std::optional<int> day;
};

struct SimulatedJobResult {
  ProbeJobSummary summary;
  JobAudit audit;
  std::string report;
  std::string results_dir;
  std::string outliers;       ///< one line naming the flagged moves of the outcome table (in summary.txt)
  std::string report_tables;  ///< what scripts/report printed (Table 4 and 5 next to the paper's); empty if none
  std::vector<std::string> calibration_files;  ///< empty: CAD values
  WorldConfig world;
};

/// Fails for bad configuration or scene files, or when the job cannot go on (then the rows written so far stay).
Result<SimulatedJobResult> runSimulatedJob(const SimulatedJobOptions& options);

/// summary.json's "calibration" (the files the pipeline believed and how far they are from the truth) and "world"
/// (the error sources in force: the true mounts' distance from the CAD values, timing, encoders), as the members of
/// an object; also written by probe_coordinator over ROS when it is given the world (~world_truth). `controller`
/// non-empty: the arm does not follow the world's controller profile (the fake UR controller has its own), so
/// controller_accel_mps2 / controller_blend_s are null and "controller" says what moves the arm. `time_offset_s`: the
/// profilometer time offset the pipeline applies (its calibration), scored against the world's start delay.
Json worldSummaryJson(const WorldConfig& world, const SensingUnitFrames& cad, const SensingUnitFrames& belief,
                      const std::vector<std::string>& files, double time_offset_s, const std::string& controller = "");

}  // namespace leaf_probe
