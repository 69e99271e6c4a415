// What a probing job tells its callers: the summary it builds, where it is (stage events), progress text, detail
// lines and warnings (a degraded job), through the caller's ProbeJobHooks. Every stage of the job (ProbeJob) holds a
// JobEvents reference, so one place owns the hooks, the summary's warnings and the counters of the stage events.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/perception/plant_clustering.h"
#include "leaf_probe/perception/scan_coverage.h"
#include "leaf_probe/probing/results_log.h"
#include "leaf_probe/probing/visit_order.h"

namespace leaf_probe {

/// What the extra views after the top passes did for one plant (PlantScanner::extraViews).
struct ExtraViewsResult {
  size_t candidates = 0;  ///< candidate sweeps considered
  size_t tried = 0;       ///< chosen and planned
  size_t swept = 0;       ///< swept
  size_t points = 0;      ///< scan points they added (before the plant's voxel grid)
  double motion_s = 0.0;  ///< robot motion they took
  /// Map area inside the plant's region that no scan point had seen, before and after them (voxel faces).
  double unseen_before_m2 = 0.0;
  double unseen_after_m2 = 0.0;
  std::vector<std::string> sweeps;  ///< each swept one: its kind and what it was predicted to see
  /// The segmentation of the top passes alone, for the before/after figures (-1: no extra sweep, not segmented).
  int segments_before = -1;
  int segments_with_candidates_before = -1;
};

/// A leaf the plant's scan must reach down to (a revisit day: one the plant's last job probed), as that job scanned it
/// (base_link, the pot where it stood then).
struct LeafToReach {
  int64_t leaf_id = 0;
  Eigen::Vector3d centroid_m = Eigen::Vector3d::Zero();
};

/// The lowered sweeps a plant got because a leaf to reach lay beyond the top passes' range (PlantScanner::reachLeaves).
struct ReachSweepsResult {
  size_t leaves = 0;                ///< leaves to reach on the plant
  size_t too_deep = 0;              ///< of them, deeper than their pass's line reaches
  size_t swept = 0;                 ///< lowered sweeps swept for them
  size_t points = 0;                ///< scan points they added (before the plant's voxel grid)
  double motion_s = 0.0;            ///< robot motion they took
  std::vector<std::string> sweeps;  ///< each: which pass, for which leaves, what it added
};

struct PlantResult {
  PlantBox box;
  size_t scan_lines = 0;
  size_t scan_points = 0;
  PlantCoverage coverage;            ///< the passes and where their lines were placed
  double unobserved_m = 0.0;         ///< length of the passes no line covered (summed over passes)
  size_t unobserved_points = 0;      ///< obstacle points filling the space those stretches left unobserved
  size_t shadow_points = 0;          ///< obstacle points filling space behind its surfaces that no ray passed through
  size_t shadow_seen_by_kinect = 0;  ///< cells of that space left free because the Kinect's rays passed through them
  /// Stable leaf id (the study's) per leaf segment id of this job; empty without a study (ProbeJobHooks::identify).
  std::map<uint32_t, int64_t> leaf_ids;
  /// Revisit (a study): only these segments are visited, each at the spot given (base_link, today: the candidates
  /// within visit_tolerance_m of it, nearest first) or anywhere when none. Unset: every segment.
  std::optional<std::map<uint32_t, std::optional<Eigen::Vector3d>>> visit;
  double visit_tolerance_m = 0.005;
  LeafSegmentation segmentation;
  ExtraViewsResult extra_views;
  ReachSweepsResult reach_sweeps;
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
  int plant = 0;  ///< a count: the plant-th of `plants` (from 1); 0 = none. Not an id: see plant_id
  int plants = 0;
  int target = 0;  ///< a count: the target-th leaf segment of the plant being probed (from 1). Not an id
  int targets = 0;
  int plant_id = -1;    ///< the plant's id as in the results files and rviz (PlantBox::id, from 0); -1 = none
  int segment_id = -1;  ///< the leaf segment's id as in the results files and rviz (from 0); -1 = none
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
  /// Called before each plant is scanned: the leaves its scan must reach (revisit: the ones probed last time). One the
  /// canopy has grown over, beyond the range of its top pass's line, gets that pass again lowered. Unset: none.
  std::function<Result<std::vector<LeafToReach>>(const PlantBox&)> leaves_to_reach;
  std::function<void(const ProbeAttempt&, const AttemptMotion&)> attempt_recorded;
};

/// The hooks of one job, the warnings it has recorded and the counters its stage events carry. Not thread-safe.
class JobEvents {
 public:
  explicit JobEvents(ProbeJobHooks hooks = {}) : hooks_(std::move(hooks)) {}

  const ProbeJobHooks& hooks() const { return hooks_; }
  /// A progress line (the terminal).
  void say(const std::string& text) const;
  /// Per-candidate detail (the job log); to the progress stream when the caller gave no detail hook.
  void detail(const std::string& text) const;
  /// Says the warning and records it for the summary (a degraded job).
  void warn(const std::string& text);
  const std::vector<std::string>& warnings() const { return warnings_; }
  /// A stage event with the counters so far.
  void report(JobStageEvent::Stage stage, int plant = 0, int plants = 0, int target = 0, int targets = 0,
              int plant_id = -1, int segment_id = -1) const;

  /// The probing stage starts with `segments` leaf segments to visit.
  void startProbing(size_t segments);
  /// One attempt was recorded by this run.
  void attemptRecorded() { ++attempted_; }
  /// One segment was finished (probed or given up); returns how many are finished.
  size_t segmentFinished(bool probed);
  size_t attempted() const { return attempted_; }

 private:
  ProbeJobHooks hooks_;
  std::vector<std::string> warnings_;
  size_t attempted_ = 0;        ///< attempts recorded by this run
  size_t segments_probed_ = 0;  ///< segments probed by this run so far
  size_t segments_done_ = 0;    ///< segments finished by this run so far
  size_t segments_total_ = 0;   ///< segments the probing stage visits
};

}  // namespace leaf_probe
