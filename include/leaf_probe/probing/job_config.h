// The settings of a probing job (config/job.yaml `job:`), read strictly: unknown keys and values out of range are
// errors that name the file and key (docs/architecture.md section 9).
#pragma once

#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/chamber_mapper.h"
#include "leaf_probe/perception/plant_clustering.h"
#include "leaf_probe/perception/plant_separation.h"
#include "leaf_probe/perception/scan_coverage.h"
#include "leaf_probe/perception/view_gain.h"
#include "leaf_probe/planning/motion_time.h"
#include "leaf_probe/probing/probe_pose_search.h"
#include "leaf_probe/probing/visit_order.h"

namespace leaf_probe {

/// A Kinect imaging pose given as where the camera is and what it looks at (base_link).
struct ImagingView {
  Eigen::Vector3d eye_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
};

struct ProbeJobConfig {
  /// The user's plant count (`--plants`); 0 = not given: connectivity counts the pots, k-means cannot run.
  int num_plants = 4;
  std::string probe = "raman_6mm";
  int max_candidates_per_segment = 8;  ///< attempts on one leaf segment before moving on
  int probes_per_segment = 1;          ///< successful probes wanted per segment
  int poses_per_candidate = 4;         ///< best-ranked probing poses tried with the planner per candidate
  /// When the planner takes no approach pose (it lies in cells its occupancy holds, or no roadmap edge from it is
  /// free): the same poses with the straight approach this much longer, in this order (pose_search).
  std::vector<double> approach_extensions_m{0.10, 0.20};
  /// Exact collision tests (probing poses, approaches, sweeps) keep the robot's boxes this far from every point:
  /// points sample surfaces ~1-2 mm apart, and a box can graze a surface between two samples.
  double clearance_m = 0.003;
  /// Probing poses and their approaches keep the arm's links (and the sensing unit on the flange) this far apart
  /// (pose_search.self_clearance_m): the model's sensing unit stands where the calibration put it, the true one within
  /// the calibration's residual, and among the many poses of a leaf the search can afford a margin that the fixed
  /// sweeps cannot (robot.yaml's self_collision_clearance_m stays 0 for them). With 0, a second-pass pose of the
  /// mock-up put the true forearm against the true Kinect over ROS (the pose search ranks by cost, and the best
  /// pose can lie on the boundary of the valid ones). 1 mm is ten times the simulated model's error (hand-eye
  /// residual 0.11 mm, encoder offsets 6e-5 rad) and keeps the mock-up's 31 of 41 (2 mm: 30); on the robot the
  /// URDF's boxes also enclose the links.
  double probe_self_clearance_m = 0.001;

  // Mapping (paper: three views from about 1.3 m, 2 mm voxel grid).
  std::vector<ImagingView> views;
  ChamberMapperConfig mapper;        ///< depth filter, 2 mm voxel map, self-filter, OctoMap (also kinect_mapper's)
  PlantClusteringConfig plants;      ///< crop box, k-means, box quantile (`plant_separation`)
  PlantSeparationConfig separation;  ///< `plant_separation.method` and `plant_separation.connectivity`

  // Scanning (paper: 0.1 m/s sweeps at 2000 Hz from above).
  double scan_canopy_range_m = 0.25;  ///< profilometer range to the canopy top under a pass (map points)
  /// A pass whose sweep is blocked (the arm or the sensing unit would touch the map, or no IK / path) is raised in
  /// steps of scan_raise_step_m up to this range to the canopy top; above it the top would leave the scanner's
  /// useful depth (profilometer 0.155..0.445 m), so the plant is reported as not sweepable.
  double scan_max_canopy_range_m = 0.37;
  double scan_raise_step_m = 0.03;
  double scan_speed_mps = 0.1;
  /// Lines may lie at most this far apart along a sweep. A profilometer driver that delivers fewer lines a second
  /// than speed / spacing (keyence_experimental polls at 200 Hz to 1 kHz) gets slower sweeps: the first sweep that
  /// measures such a line period is taken again at max_line_spacing_m / period, and so is every later one.
  double scan_max_line_spacing_m = 0.0005;
  double scan_accel_mps2 = 0.5;
  double scan_margin_m = 0.03;         ///< sweeps start and end this far beyond the plant box
  double scan_line_coverage_m = 0.14;  ///< usable line width at the canopy; more passes for wider plants
  /// A pass whose sweep lost more than this share of its lines (a saturated link, a stalled driver: the map would
  /// have a gap the planner takes for free space) is swept again, up to scan_sweep_retries times; the most complete
  /// sweep is kept, and a pass still short of lines is reported.
  double scan_max_missing_fraction = 0.02;
  int scan_sweep_retries = 2;
  /// A scan still degraded after the retries (a pass short of lines, a plant with unobserved stretches: the stage's
  /// warnings) stops the job, the arm sent home, instead of probing a map that is partly filled-in guesses
  /// (`scanning.strict`, `probe_job --strict`).
  bool scan_strict = false;
  /// Space of a plant's region that no placed line observed (lines lost after the retries, passes not swept) is
  /// filled with obstacle points: unobserved is not free (perception/scan_coverage.h).
  ScanCoverageConfig coverage;
  /// Extra views after a plant's top passes (scanning.extra_views; probing/plant_scanning.h): sweeps tilted by
  /// +-extra_view_tilt_deg about the sweep direction and passes lowered by extra_view_lowering_m, ranked by the map
  /// area only the Kinect saw (no scan point within extra_view_seen_within_m) that each would see per second of
  /// motion, while the plant's budget of robot motion lasts and a sweep would see at least extra_view_min_area_m2.
  double extra_views_budget_s = 0.0;  ///< per plant; 0 = the top passes only (the paper's scan, the default)
  double extra_view_tilt_deg = 30.0;
  double extra_view_lowering_m = 0.08;
  double extra_view_min_area_m2 = 0.0005;
  double extra_view_seen_within_m = 0.03;
  double extra_view_voxel_m = 0.01;
  /// On a revisit day, a pass under which a leaf probed last time lies beyond the line's range is swept again lowered
  /// (up to extra_view_lowering_m; PlantScanner::reachLeaves), whatever the budget above. False: the top passes only.
  bool reach_revisited_leaves = true;
  /// The profilometer's field of view as the pipeline believes it (scanning.profilometer; the data sheet).
  ProfilometerFan profilometer;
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

}  // namespace leaf_probe
