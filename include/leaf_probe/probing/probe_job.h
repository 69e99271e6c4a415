// A whole probing job (DESIGN.md section 1), sequenced over the ChamberHardware interface so that it runs the same
// against the simulated chamber and the real robot:
//   1. map the chamber from a few Kinect views (flying-pixel filter, back-projection, 2 mm voxel grid); every view
//      is added to the planner's occupancy before the arm moves again;
//   2. find the plants (crop + k-means, one box per plant);
//   3. sweep the profilometer over each plant's top face (Eq. 1 and 2, 1 mm voxel grid) and fuse: the accurate
//      scan replaces the Kinect points it explains, the rest (what the scanner cannot see) stays;
//   4. segment leaves and extract probing candidates per plant;
//   5. for every leaf segment, try its candidates (lowest plane-fit RMS first): probing-pose search, PRMCE plan to
//      the approach pose, exact validation of the path against the fused points, execute, approach, measure,
//      retreat. Every attempt is one row of the results log, written at once.
// Moves to imaging and scanning poses are planned and validated the same way.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/chamber_mapper.h"
#include "leaf_probe/perception/depth_image.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/perception/plant_clustering.h"
#include "leaf_probe/perception/scan_coverage.h"
#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/planning/arm_model.h"
#include "leaf_probe/planning/motion_time.h"
#include "leaf_probe/planning/path_validator.h"
#include "leaf_probe/planning/prmce_planner.h"
#include "leaf_probe/probing/chamber_hardware.h"
#include "leaf_probe/probing/leaf_segmentation_provider.h"
#include "leaf_probe/probing/motion_planner.h"
#include "leaf_probe/probing/probe_pose_search.h"
#include "leaf_probe/probing/results_log.h"
#include "leaf_probe/probing/visit_order.h"
#include "leaf_probe/robot/urdf_frames.h"

namespace leaf_probe {

/// A Kinect imaging pose given as where the camera is and what it looks at (base_link).
struct ImagingView {
  Eigen::Vector3d eye_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
};

struct ProbeJobConfig {
  int num_plants = 4;
  std::string probe = "raman_6mm";
  int max_candidates_per_segment = 8;  ///< attempts on one leaf segment before moving on
  int probes_per_segment = 1;          ///< successful probes wanted per segment
  int poses_per_candidate = 4;         ///< best-ranked probing poses tried with the planner per candidate
  /// Exact collision tests (probing poses, approaches, sweeps) keep the robot's boxes this far from every point:
  /// points sample surfaces ~1-2 mm apart, and a box can graze a surface between two samples.
  double clearance_m = 0.003;

  // Mapping (paper: three views from about 1.3 m, 2 mm voxel grid).
  std::vector<ImagingView> views;
  ChamberMapperConfig mapper;  ///< depth filter, 2 mm voxel map, self-filter, OctoMap (also kinect_mapper's)
  PlantClusteringConfig plants;

  // Scanning (paper: 0.1 m/s sweeps at 2000 Hz from above).
  double scan_canopy_range_m = 0.25;  ///< profilometer range to the canopy top under a pass (map points)
  /// A pass whose sweep is blocked (the arm or the sensing unit would touch the map, or no IK / path) is raised in
  /// steps of scan_raise_step_m up to this range to the canopy top; above it the top would leave the scanner's
  /// useful depth (profilometer 0.155..0.445 m), so the plant is reported as not sweepable.
  double scan_max_canopy_range_m = 0.37;
  double scan_raise_step_m = 0.03;
  double scan_speed_mps = 0.1;
  double scan_accel_mps2 = 0.5;
  double scan_margin_m = 0.03;         ///< sweeps start and end this far beyond the plant box
  double scan_line_coverage_m = 0.14;  ///< usable line width at the canopy; more passes for wider plants
  /// A pass whose sweep lost more than this share of its lines (a saturated link, a stalled driver: the map would
  /// have a gap the planner takes for free space) is swept again, up to scan_sweep_retries times; the most complete
  /// sweep is kept, and a pass still short of lines is reported.
  double scan_max_missing_fraction = 0.02;
  int scan_sweep_retries = 2;
  /// Space of a plant's region that no placed line observed (lines lost after the retries, passes not swept) is
  /// filled with obstacle points: unobserved is not free (perception/scan_coverage.h).
  ScanCoverageConfig coverage;
  /// A Kinect point with a scanned point this close is replaced by the scan (Kinect noise is ~1 cm at 1.3 m).
  double fusion_radius_m = 0.015;
  /// Voxel grid over a plant's passes (perception.yaml sweep_assembly.voxel_size_m; not a job.yaml key).
  double scan_voxel_size_m = 0.001;

  ProbePoseSearchConfig pose_search;

  // Visit order and motion (probing/visit_order.h, planning/motion_time.h).
  VisitOrderKind order = VisitOrderKind::kShortest;  ///< paper: plant by plant, segment by segment
  double order_time_limit_ms = 200.0;                ///< the tour search is anytime
  /// Tour cost: joint motion time between probing configurations + this x the leaf points' distance.
  double order_tip_weight_s_per_m = 2.0;
  /// The shortest order's choices per target (the tour picks one with the order): up to this many collision-checked
  /// probing poses inside the roadmap ranges, pairwise more than order_choice_separation_rad apart in some joint
  /// (other rotations about the probe axis, other wrist postures), of the first order_candidates_per_target
  /// candidates that have one (1: the candidate the paper's order probes first). 1 choice = greedy continuity.
  int order_choices_per_target = 6;
  double order_choice_separation_rad = 0.3;
  int order_candidates_per_target = 1;
  double long_move_m = 1.0;  ///< probe moves with more tool travel are flagged in the log with the reason
  MotionLimits motion;       ///< the pipeline's estimate of each move's duration
};

/// Reads the `job:` section of config/job.yaml (strict).
Result<ProbeJobConfig> loadProbeJobConfig(const YAML::Node& root, const std::string& file);

struct PlantResult {
  PlantBox box;
  size_t scan_lines = 0;
  size_t scan_points = 0;
  PlantCoverage coverage;        ///< the passes and where their lines were placed
  double unobserved_m = 0.0;     ///< length of the passes no line covered (summed over passes)
  size_t unobserved_points = 0;  ///< obstacle points filling the space those stretches left unobserved
  /// Stable leaf id (the study's) per leaf segment id of this job; empty without a study (ProbeJobHooks::identify).
  std::map<uint32_t, int64_t> leaf_ids;
  /// Revisit (a study): only these segments are visited, each at the spot given (base_link, today: the candidates
  /// within visit_tolerance_m of it, nearest first) or anywhere when none. Unset: every segment.
  std::optional<std::map<uint32_t, std::optional<Eigen::Vector3d>>> visit;
  double visit_tolerance_m = 0.005;
  LeafSegmentation segmentation;
};

struct ProbeJobSummary {
  std::vector<PlantResult> plants;
  size_t map_points = 0;
  size_t fused_points = 0;
  double mapping_s = 0.0;
  double plant_separation_ms = 0.0;
  double scanning_s = 0.0;
  std::vector<double> leaf_segmentation_ms;  ///< per plant
  double probing_s = 0.0;
  size_t segments = 0;
  size_t segments_probed = 0;
  size_t validator_rejections = 0;                   ///< planned paths the exact validator refused (never executed)
  VisitOrderKind order = VisitOrderKind::kShortest;  ///< the visit order used
  size_t order_unplaced = 0;             ///< targets without a probing pose when the tour was planned (visited last)
  double order_ms = 0.0;                 ///< probing poses of the targets + tour search
  double robot_motion_s = 0.0;           ///< estimated duration of every executed path (all stages, return home)
  std::vector<ProbeAttempt> attempts;    ///< this run's and, on resume, earlier runs'
  std::string transport = "in_process";  ///< how the job reached its hardware: "in_process" or "ros"
  /// What the job lost or could not do that makes its result less than it should be (lines lost after the retries,
  /// unobserved space blocked, passes skipped, failed writes): empty when all went well. A non-empty list is a
  /// degraded job (summary.json `warnings`, the terminal, exit status 4).
  std::vector<std::string> warnings;
};

/// Where a job is, for progress displays (the coordinator's action feedback).
struct JobStageEvent {
  enum class Stage { kMapping, kSeparating, kScanning, kSegmenting, kProbing, kFinishing };
  Stage stage = Stage::kMapping;
  int plant = 0;  ///< 1-based; 0 = none
  int plants = 0;
  int target = 0;  ///< 1-based leaf segment within the plant being probed
  int targets = 0;
  size_t attempted = 0;
  size_t probed = 0;          ///< segments probed so far
  size_t segments_done = 0;   ///< leaf segments finished (probed or given up) by this run, any plant
  size_t segments_total = 0;  ///< leaf segments to visit (all plants); 0 before the probing stage
};

/// The motion of one probe attempt, for displays (ProbeJobHooks::attempt_recorded); empty when nothing was planned.
struct AttemptMotion {
  std::optional<JointVector> q_approach;  ///< the approach pose of the chosen probing pose
  std::vector<JointVector> path;          ///< the planned path to the approach pose, then the final approach
};

/// Hooks for callers: progress text, stage events, scoring of an attempt before it is written (ground truth in
/// simulation), and every path just before it is executed (independent collision audits).
struct ProbeJobHooks {
  std::function<void(const std::string&)> progress;
  std::function<void(const JobStageEvent&)> stage;
  /// Per-candidate detail (every attempt with its full reason) for a log file; unset: goes to `progress`.
  std::function<void(const std::string&)> detail;
  std::function<void(ProbeAttempt&, const JointVector& q_probe)> score;
  std::function<void(const std::vector<JointVector>& path, const std::string& what)> executing;
  /// Observers for displays (rviz), all optional: the plant boxes once found, each plant once segmented, every
  /// attempt once written to the results log (with its motion when one was planned; skipped rows have none).
  std::function<void(const std::vector<PlantBox>&)> plants_found;
  std::function<void(const PlantResult&)> plant_segmented;
  /// Called once every plant is segmented, before probing: gives the segments their stable leaf ids
  /// (PlantResult::leaf_ids; the study's leaf tracking) and may say which segments to visit (revisit: the same
  /// leaves as last time). Unset: every segment is visited, no leaf ids.
  std::function<Status(std::vector<PlantResult>&)> identify;
  std::function<void(const ProbeAttempt&, const AttemptMotion&)> attempt_recorded;
};

class ProbeJob {
 public:
  /// `preferred`: the roadmap's sampling ranges; probing poses inside them are preferred.
  ProbeJob(const ProbeJobConfig& config, const ProbeSpec& probe, const ArmModel& arm, const JointLimits& preferred,
           const SensingUnitFrames& frames, MotionPlanner& planner, LeafSegmentationProvider& segmenter,
           ChamberHardware& hardware, ResultsLog& log, ProbeJobHooks hooks = {});

  /// Runs the whole job. Fails only when the job cannot go on (no plants found, hardware failure, a write that
  /// failed); unreachable or blocked targets are recorded as attempts and the job goes on.
  Result<ProbeJobSummary> run();

  /// The fused obstacle points (base_link) after run(): what the exact validator checked against.
  const std::vector<Eigen::Vector3d>& obstaclePoints() const { return obstacles_; }

  // --- Single steps, for routines other than the whole job (probing/accuracy_test.h), planned, validated and
  // executed exactly as run() does them. ---
  /// Starts a routine at the current joints: they become home (the via-home and over-the-top fallbacks, the return).
  void beginRoutine() { home_ = hardware_.joints(); }
  /// What every later move is planned and validated against (base_link).
  void setObstacles(const std::vector<Eigen::Vector3d>& points) { rebuildObstacles(points); }
  /// Plans to a collision-free start of the straight sweep with the scanner at `T_base_scanner` (or turned half a
  /// turn about its optical axis), moves there and sweeps `motion` (its T_base_flange_start is set here).
  Result<SweepScan> sweepFrom(const Isometry& T_base_scanner, SweepMotion motion, const CropBox& crop);
  /// Probes one target as the job probes a candidate (pose search, plan, validate, approach, measure, retreat):
  /// first with poses inside the roadmap ranges, then with any IK branch. The attempt says what happened.
  ProbeAttempt probeTarget(const ProbeTarget& target);
  /// Plans and moves back to where beginRoutine() was called.
  Status goHome() { return returnHome(); }

 private:
  struct Move {
    std::vector<JointVector> path;
    PlanResult plan;
    std::string error;  ///< why there is no path (planner or validator); empty when ok
    bool ok() const { return error.empty(); }
  };
  /// Plans from the current joints with PRMCE and validates the result exactly against the obstacle points.
  Move planMove(const JointVector& goal);
  Status execute(const std::vector<JointVector>& path, const std::string& what, PathKind kind = PathKind::kPlanned);
  /// Over the given flange poses, the collision-free IK solution nearest to the current joints.
  std::optional<JointVector> nearestValidSolution(const std::vector<Isometry>& T_base_flange_candidates);
  bool isValid(const JointVector& q) const;
  /// What makes q invalid, for error messages (slow: brute force).
  std::string describeCollision(const JointVector& q) const;
  void rebuildObstacles(const std::vector<Eigen::Vector3d>& points);
  void say(const std::string& text) const;
  /// Says the warning and records it for the summary (a degraded job).
  void warn(const std::string& text);
  void report(JobStageEvent::Stage stage, int plant = 0, int plants = 0, int target = 0, int targets = 0);
  void detail(const std::string& text) const;

  // The stages of run(), in order.
  Status mapChamber(ProbeJobSummary& summary, std::vector<Eigen::Vector3d>& map_points);
  Result<std::vector<PlantBox>> separatePlants(ProbeJobSummary& summary,
                                               const std::vector<Eigen::Vector3d>& map_points);
  Status scanPlants(ProbeJobSummary& summary, const std::vector<PlantBox>& boxes,
                    std::vector<pcl::PointCloud<pcl::PointXYZ>>& scans);
  /// The scans replace the Kinect points they explain; the result is what every later move is checked against.
  void fuseScans(ProbeJobSummary& summary, const std::vector<Eigen::Vector3d>& map_points,
                 const std::vector<pcl::PointCloud<pcl::PointXYZ>>& scans);
  void segmentLeaves(ProbeJobSummary& summary, const std::vector<pcl::PointCloud<pcl::PointXYZ>>& scans);
  Status returnHome();
  struct SweepPass {
    Isometry T_base_scanner = Isometry::Identity();  ///< at the start of the line
    SweepMotion motion;                              ///< T_base_flange_start is set once the start is reached
    double canopy_top_m = 0.0;                       ///< highest map point under the strip the pass covers
  };
  /// Passes covering the plant box top, sweeping along base axis `sweep_axis` (0 = x, 1 = y), each with the
  /// scanner `raise_m` above its nominal height (scan_canopy_range_m above the canopy top under its strip).
  std::vector<SweepPass> sweepPasses(const PlantBox& box, int sweep_axis, double raise_m = 0.0) const;
  /// The box_quantile-th height of the map points whose (x, y) lies in [lo, hi], or `fallback` if there are none.
  double canopyTopUnder(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double fallback) const;
  /// Plans to and moves to the start of `pass`, raised step by step (up to scan_max_canopy_range_m) while its
  /// sweep is blocked; the pass as reached, or the last reason.
  Result<SweepPass> reachPass(const PlantBox& box, int sweep_axis, size_t index, double first_raise_m);
  /// IK solutions of a pass's start (either line direction), nearest to the current joints first.
  std::vector<JointVector> sweepStarts(const SweepPass& pass) const;
  /// Plans to and moves to a start from which the whole sweep is collision-free.
  Result<JointVector> moveToSweepStart(const SweepPass& pass);
  Status scanPlant(PlantResult& plant, pcl::PointCloud<pcl::PointXYZ>& scan);
  /// The straight sweep from q_start, sampled densely, stays on one IK branch and collision-free.
  /// `geometric` (optional) is set when the failure is a collision, the same for every 2 pi variant of q_start.
  /// `path` (optional) receives the sampled configurations, q_start first.
  Status checkSweepLine(const JointVector& q_start, double length_m, const Eigen::Vector3d& direction,
                        bool* geometric = nullptr, std::vector<JointVector>* path = nullptr) const;
  /// Lifts the tool straight up from where the arm is (the end of a sweep close to the canopy, from which the
  /// planner may not connect to its roadmap), by the first of 0.10, 0.20, 0.05 m whose straight line is free.
  bool liftTool();
  Status probeSegments(ProbeJobSummary& summary);
  /// (plant index, segment index) in the order they are probed: the paper's, or a tour by motion time between
  /// one probing configuration per segment (targets without one are visited last, and reported).
  std::vector<std::pair<size_t, size_t>> visitOrder(ProbeJobSummary& summary);
  /// Indices into `targets` ((plant index, segment index)) in the order of a tour from the current joints that
  /// chooses each target's probing pose with the order (order_choices_per_target collision-checked poses, inside
  /// the roadmap ranges with `preferred_only`); the choices go to order_hints_. Targets without a choice come last
  /// (to `unplaced` and the log).
  std::vector<size_t> choiceTour(const std::vector<std::pair<size_t, size_t>>& targets, const ProbeJobSummary& summary,
                                 bool preferred_only, const std::string& what, std::vector<size_t>* unplaced);
  /// A segment's candidates in the order they are tried (lowest plane-fit RMS first), at most
  /// max_candidates_per_segment.
  std::vector<const ProbeTarget*> segmentCandidates(const LeafSegmentation& seg, size_t segment_index) const;
  /// Why a probe move is long (via home, IK branch change, wrist turn, detour), for the log.
  std::string longMoveReason(const std::vector<JointVector>& path, const PlanResult& plan) const;
  /// Pose search, planning and (on success) execution for one candidate; the attempt says what happened.
  /// `hint`: the probing configuration the tour chose; the pose search ranks near it instead of near the arm.
  ProbeAttempt attemptCandidate(const PlantResult& plant, const LeafSegmentInfo& segment, size_t index,
                                const ProbeTarget& candidate, bool preferred_only, const JointVector* hint = nullptr);

  ProbeJobConfig config_;
  ProbeSpec probe_;
  const ArmModel& arm_;
  SensingUnitFrames frames_;
  MotionPlanner& planner_;
  LeafSegmentationProvider& segmenter_;
  ChamberHardware& hardware_;
  ResultsLog& log_;
  ProbeJobHooks hooks_;
  UrKinematics kinematics_;
  PathValidator validator_;
  ProbePoseSearch pose_search_;
  std::vector<Eigen::Vector3d> obstacles_;
  std::unique_ptr<ObstaclePoints> obstacle_index_;
  size_t validator_rejections_ = 0;
  std::vector<std::string> warnings_;  ///< warn(): the summary's warnings
  std::string planner_error_;          ///< set when the planner could not be asked (kPlannerUnavailable): the job stops
  size_t attempted_ = 0;               ///< attempts recorded by this run (stage events)
  size_t segments_probed_ = 0;         ///< segments probed by this run so far (stage events)
  size_t segments_done_ = 0;           ///< segments finished by this run so far (stage events)
  size_t segments_total_ = 0;          ///< segments the probing stage visits (stage events)
  double robot_motion_s_ = 0.0;
  JointVector home_ = JointVector::Zero();  ///< where the job started; the fallback waypoint between far poses
  AttemptMotion last_motion_;               ///< of the latest attemptCandidate (attempt_recorded)
  /// The shortest order's choice per (plant index, segment index): candidate index and probing configuration.
  std::map<std::pair<size_t, size_t>, std::pair<size_t, JointVector>> order_hints_;
};

}  // namespace leaf_probe
