// Stage 3 of a probing job (ProbeJob): profilometer sweeps over each plant's top face (paper Eq. 1 and 2), one
// pass per line width, each raised while its sweep is blocked; a pass short of lines is swept again and every
// sweep's lines are merged; where no line was placed stays unobserved and becomes obstacle points at fusion
// (perception/scan_coverage.h: unobserved is not free).
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/plant_clustering.h"
#include "leaf_probe/perception/scan_coverage.h"
#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/perception/view_gain.h"
#include "leaf_probe/probing/arm_motion.h"
#include "leaf_probe/probing/job_config.h"
#include "leaf_probe/probing/job_events.h"

namespace leaf_probe {

/// One straight profilometer pass over a plant.
struct SweepPass {
  Isometry T_base_scanner = Isometry::Identity();  ///< at the start of the line
  SweepMotion motion;                              ///< T_base_flange_start is set once the start is reached
  double canopy_top_m = 0.0;                       ///< highest map point under the strip the pass covers
};

class PlantScanner {
 public:
  /// `T_flange_profilometer`: the scanner mount the pipeline believes.
  PlantScanner(const ProbeJobConfig& config, const Isometry& T_flange_profilometer, ArmMotion& motion,
               JobEvents& events);

  /// Scans every plant into summary.plants (one PlantResult per box, in order) and `scans`; stops at the first plant
  /// that cannot be scanned at all (or an unavailable planner).
  Status scanPlants(ProbeJobSummary& summary, const std::vector<PlantBox>& boxes,
                    std::vector<pcl::PointCloud<pcl::PointXYZ>>& scans);
  /// One plant: its passes (along x, else y), retries, coverage and 1 mm voxel grid into `scan`.
  Status scanPlant(PlantResult& plant, pcl::PointCloud<pcl::PointXYZ>& scan);
  /// The scans replace the Kinect points they observed and explain; space no line observed is blocked. The result
  /// becomes the obstacles of every later move (summary.fused_points, each plant's unobserved_points). What the lines
  /// saw beyond each plant's crop (a neighbour's leaf over its edge) is among the obstacles too, and so is space in
  /// the lines' shadows that no line and not the Kinect (setKinectSpace) saw through.
  void fuse(ProbeJobSummary& summary, const std::vector<Eigen::Vector3d>& map_points,
            const std::vector<pcl::PointCloud<pcl::PointXYZ>>& scans);
  /// The Kinect's seen space (this job's map), for the shadows at fusion and the extra views' unknown space; none:
  /// every shadow cell stays unknown.
  void setKinectSpace(std::optional<KinectSpace> kinect) { kinect_ = std::move(kinect); }

  /// Passes covering the plant box top, sweeping along base axis `sweep_axis` (0 = x, 1 = y), each with the
  /// scanner `raise_m` above its nominal height (scan_canopy_range_m above the canopy top under its strip).
  std::vector<SweepPass> sweepPasses(const PlantBox& box, int sweep_axis, double raise_m = 0.0) const;
  /// The box_quantile-th height of the obstacle points whose (x, y) lies in [lo, hi], or `fallback` if none.
  double canopyTopUnder(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double fallback) const;
  /// Plans to and moves to the start of `pass`, raised step by step (up to scan_max_canopy_range_m) while its
  /// sweep is blocked; the pass as reached, or the last reason.
  Result<SweepPass> reachPass(const PlantBox& box, int sweep_axis, size_t index, double first_raise_m);
  /// IK solutions of a pass's start (either line direction), nearest to the current joints first.
  std::vector<JointVector> sweepStarts(const SweepPass& pass) const;
  /// Plans to and moves to a start from which the whole sweep is collision-free.
  Result<JointVector> moveToSweepStart(const SweepPass& pass);
  /// The straight sweep from q_start stays on one IK branch and collision-free (ArmMotion::checkStraightLine).
  Status checkSweepLine(const JointVector& q_start, double length_m, const Eigen::Vector3d& direction,
                        bool* geometric = nullptr) const;
  /// Plans to a collision-free start of the straight sweep with the scanner at `T_base_scanner` (or turned half a
  /// turn about its optical axis), moves there and sweeps `motion` (its T_base_flange_start is set here).
  Result<SweepScan> sweepFrom(const Isometry& T_base_scanner, SweepMotion motion, const CropBox& crop);

  /// Candidate extra sweeps over the plant's passes along `sweep_axis`: each tilted both ways about its sweep
  /// direction (pivoting on a line 0.1 m under the canopy top, so the strip stays in view) and each lowered.
  std::vector<CandidateSweep> extraViewCandidates(const PlantBox& box, int sweep_axis) const;
  /// After the top passes: the candidates ranked by the unseen map area each would see per second of motion,
  /// swept best first while the plant's budget lasts (each planned and checked as a top pass), their points added
  /// to `scan`; plant.extra_views says what they did. Fails only when the job must stop (the robot is lost).
  Status extraViews(PlantResult& plant, int sweep_axis, const CropBox& crop, pcl::PointCloud<pcl::PointXYZ>& scan);
  /// After the top passes (and extra views): each pass along `sweep_axis` under whose strip a leaf to reach
  /// (ProbeJobHooks::leaves_to_reach) lies deeper than the pass's line reaches is swept again, lowered by
  /// extra_view_lowering_m (planned and checked against the map and the scan so far, as the extra views), its points
  /// added to `scan`; plant.reach_sweeps says what they did. The rule is the leaves' depth, not a ranking, so a leaf
  /// the grown canopy put out of range is reached on every later day alike. Fails only when the job must stop.
  Status reachLeaves(PlantResult& plant, int sweep_axis, const std::vector<LeafToReach>& leaves, const CropBox& crop,
                     pcl::PointCloud<pcl::PointXYZ>& scan);
  /// The plant's scan of its top passes alone, when extra views added to it (for the before/after figures).
  const pcl::PointCloud<pcl::PointXYZ>* topPassScan(int box_id) const;

 private:
  /// The hardware's sweep of a reached pass; its duration counts as robot motion.
  Result<SweepScan> sweepAlong(const SweepPass& pass, const CropBox& crop);
  /// The planner does not connect the arm's pose: back the way it came to the last planned pose, or else lifts the
  /// tool; true if it moved.
  bool unstick();
  /// Sweeps pass `index` (already reached) and again while it is short of lines, merging every sweep's lines into
  /// `strip`, the points into `scan` and the line count into `plant`.
  Status sweepWithRetries(const PlantBox& box, int axis, size_t index, const SweepPass& pass, const CropBox& crop,
                          SweepStrip& strip, PlantResult& plant, pcl::PointCloud<pcl::PointXYZ>& scan);

  /// True (and the sweep speed lowered for this and every later sweep) when `swept`'s lines lie farther apart than
  /// job.scanning.max_line_spacing_m at `speed_mps`.
  bool tooSparse(const SweepScan& swept, double speed_mps, const std::string& where);

  const ProbeJobConfig& config_;
  std::map<int, pcl::PointCloud<pcl::PointXYZ>> top_pass_scans_;  ///< by PlantBox::id, plants with extra sweeps
  /// By PlantBox::id: what its lines saw beyond its crop (neighbours' leaves): obstacles at fusion, not its scan.
  std::map<int, std::vector<Eigen::Vector3f>> beyond_crop_;
  int scanning_box_id_ = -1;  ///< the plant scanPlant is scanning
  Isometry T_flange_profilometer_;
  ArmMotion& motion_;
  JobEvents& events_;
  double sweep_speed_mps_;  ///< job.scanning.speed_mps, lowered when the profilometer delivers too few lines
  ObservedSpace observed_;  ///< every line's rays: behind a surface, what no ray passed through is unknown
  std::optional<KinectSpace> kinect_;
  const KinectSpace* kinect() const { return kinect_ ? &*kinect_ : nullptr; }
};

}  // namespace leaf_probe
