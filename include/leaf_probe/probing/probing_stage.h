// Stage 5 of a probing job (ProbeJob): every leaf segment in the visit order (the paper's, or a tour by motion time
// that also chooses each target's probing pose), its candidates lowest plane-fit RMS first: probing-pose search,
// plan, exact validation, execute, approach, measure, retreat. Pass 1 keeps to probing poses inside the roadmap's
// ranges; pass 2 (segments pass 1 could not probe) allows any IK branch. Every candidate is one row of the results
// log, written at once.
#pragma once

#include <chrono>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/probing/arm_motion.h"
#include "leaf_probe/probing/job_config.h"
#include "leaf_probe/probing/job_events.h"
#include "leaf_probe/probing/probe_pose_search.h"
#include "leaf_probe/probing/probe_spec.h"
#include "leaf_probe/probing/results_log.h"

namespace leaf_probe {

class ProbingStage {
 public:
  /// `preferred`: the roadmap's sampling ranges; probing poses inside them are preferred.
  ProbingStage(const ProbeJobConfig& config, const ProbeSpec& probe, const JointLimits& preferred,
               const Eigen::Vector3d& tip_in_flange_m, ArmMotion& motion, ResultsLog& log, JobEvents& events);
  ProbingStage(const ProbingStage&) = delete;  // valid_at_leaf_ holds `this`
  ProbingStage& operator=(const ProbingStage&) = delete;

  /// Probes every segment of summary.plants (summary.segments, segments_probed, order, order_unplaced, order_ms,
  /// probing_s). Fails when the job cannot go on: an execution failure, a failed write, an unavailable planner.
  Status run(ProbeJobSummary& summary);
  /// Probes one target as run() probes a candidate: first with poses inside the roadmap ranges, then with any IK
  /// branch. The attempt says what happened.
  ProbeAttempt probeTarget(const ProbeTarget& target);

  /// (plant index, segment index) in the order they are probed: the paper's, or a tour by motion time between
  /// one probing configuration per segment (targets without one are visited last, and reported).
  std::vector<std::pair<size_t, size_t>> visitOrder(ProbeJobSummary& summary);
  /// Indices into `targets` ((plant index, segment index)) in the order of a tour from the current joints that
  /// chooses each target's probing pose with the order (order_choices_per_target collision-checked poses, inside
  /// the roadmap ranges with `preferred_only`); the choices go to orderHints(). Targets without a choice come last
  /// (to `unplaced` and the log).
  std::vector<size_t> choiceTour(const std::vector<std::pair<size_t, size_t>>& targets, const ProbeJobSummary& summary,
                                 bool preferred_only, const std::string& what, std::vector<size_t>* unplaced);
  /// A segment's candidates in the order they are tried (lowest plane-fit RMS first), at most
  /// max_candidates_per_segment.
  std::vector<const ProbeTarget*> segmentCandidates(const LeafSegmentation& seg, size_t segment_index) const;
  /// Revisit: `spots` first (candidates evaluated at last time's spot and around it on today's leaf, nearest
  /// first; see revisitSpotCandidates), then the segmenter's candidates by distance from the spot (those within
  /// plant.visit_tolerance_m first), so that the leaf's series goes on when that spot is blocked today (a grown leaf
  /// above it, the pot turned); up to 3x max_candidates_per_segment in all besides the spots. Returns the spot
  /// (nullopt: not a revisit, candidates unchanged).
  std::optional<Eigen::Vector3d> revisitSpot(const PlantResult& plant, size_t segment_index,
                                             std::vector<const ProbeTarget*>& candidates,
                                             const std::vector<const ProbeTarget*>& spots = {}) const;
  /// Revisit: candidates made and tested as the segmenter makes its own (LeafSegmentation::spot_tester) at every
  /// sample of today's segment within plant.visit_tolerance_m of last time's spot, then on rings a patch radius apart
  /// across the whole leaf, nearest first; of those, the nearest one and the nearest probes_per_segment + 2 that have
  /// a collision-free probing pose (on any IK branch) are kept. `note` says what was found (for the job log). Empty
  /// when the segment is not revisited or the segmentation has no spot tester.
  std::vector<ProbeTarget> revisitSpotCandidates(const PlantResult& plant, size_t segment_index,
                                                 std::string* note = nullptr) const;
  /// Why a probe move is long (via home, IK branch change, wrist turn, detour), for the log.
  std::string longMoveReason(const std::vector<JointVector>& path, const PlanResult& plan) const;
  /// Pose search, planning and (on success) execution for one candidate; the attempt says what happened.
  /// `hint`: the probing configuration the tour chose; the pose search ranks near it instead of near the arm.
  ProbeAttempt attemptCandidate(const PlantResult& plant, const LeafSegmentInfo& segment, size_t index,
                                const ProbeTarget& candidate, bool preferred_only, const JointVector* hint = nullptr);

  /// The shortest order's choice per (plant index, segment index): candidate index and probing configuration.
  using OrderHints = std::map<std::pair<size_t, size_t>, std::pair<size_t, JointVector>>;
  const OrderHints& orderHints() const { return order_hints_; }
  /// The motion of the latest attemptCandidate (attempt_recorded).
  const AttemptMotion& lastMotion() const { return last_motion_; }

 private:
  using Clock = std::chrono::steady_clock;
  /// One leaf segment on its way through the two passes.
  struct SegmentWork {
    size_t plant = 0, segment = 0;
    std::vector<const ProbeTarget*> candidates;
    std::optional<Eigen::Vector3d> revisit_spot;  ///< revisit: where the leaf was probed last time (today's frame)
    int probed = 0;
    bool second_pass = false;
    bool reported = false;               ///< its line of the terminal stream was printed
    std::vector<ProbeAttempt> deferred;  ///< pass-1 failures, recorded by pass 2 or as skipped
  };
  /// The segments in the visit order, the tour's choice first among each one's candidates.
  std::vector<SegmentWork> planWork(ProbeJobSummary& summary);
  /// Revisit: each revisited segment's candidates at and around last time's spot (spots_) and its candidate list
  /// (revisit_lists_), before the tour chooses among them.
  void prepareRevisits(const ProbeJobSummary& summary);
  /// The candidates of (plant index, segment index) in the order they are tried: the revisit list, or
  /// segmentCandidates.
  std::vector<const ProbeTarget*> candidatesOf(const ProbeJobSummary& summary, size_t plant, size_t segment) const;
  /// A candidate's number in the plant's results rows: its index in the segmentation's candidates, or after them
  /// for a revisit spot (spots_); and back.
  size_t candidateIndex(const ProbeJobSummary& summary, size_t plant, const ProbeTarget* candidate) const;
  const ProbeTarget* candidateAt(const ProbeJobSummary& summary, size_t plant, size_t index) const;
  /// Puts the candidate the tour chose for w first.
  void hintedFirst(SegmentWork& w, const ProbeJobSummary& summary) const;
  /// Pass 1 (`preferred_only`) records successes and defers failures; pass 2 records every attempt.
  Status runPass(SegmentWork& w, const ProbeJobSummary& summary, bool preferred_only);
  /// Resume: places the earlier run's rows on today's segments (earlier_): by study leaf id when both have one, else
  /// on the segment holding today's scan point nearest the row's target (within kEarlierRowPlaceM); says how many.
  void placeEarlierRows(const ProbeJobSummary& summary);
  /// What an earlier run (resume) probed on w's leaf.
  int earlierProbes(const SegmentWork& w) const;
  /// An earlier run tried this spot of w's leaf (a row within kSameSpotM of the candidate, not cut short).
  bool triedEarlier(const SegmentWork& w, const ProbeTarget& candidate) const;
  /// Writes one attempt's row, tells the observers and the detail log.
  Status record(const ProbeAttempt& attempt);
  /// Pass-1 failures of a segment pass 2 never saw become skipped rows; counts the segment if probed.
  Status finishSegment(SegmentWork& w, ProbeJobSummary& summary);
  /// The segment's line of the terminal stream, once.
  void segmentDone(SegmentWork& w, const ProbeJobSummary& summary, size_t segments, Clock::time_point started);
  /// Pass 1 along the tour, then the segments that need other IK branches in a tour of their own.
  Status runTour(std::vector<SegmentWork>& work, ProbeJobSummary& summary, Clock::time_point started);
  /// Of the ranked poses the planner reaches, the one whose path costs least (ArmMotion::pathCost); the first
  /// pose with its failed move when none is reached. Adds every query's times to `planning`.
  const ProbePose* choosePose(const std::vector<ProbePose>& poses, PlannedMove& move, PlanningStageTimes& planning);
  /// choosePose, then (goal cut off) the same poses with longer approaches (config.approach_extensions_m).
  const ProbePose* choosePoseOrExtended(const std::vector<ProbePose>& poses, PlannedMove& move,
                                        PlanningStageTimes& planning, std::vector<ProbePose>& extended);
  /// The start of every plan is cut off: back the way the arm came to a waypoint the planner plans on from to `goal`
  /// (ArmMotion::backUntilPlannable), else backOffFromLastLeaf. True when the arm moved; an error when the hardware
  /// did not execute the motion.
  Result<bool> unstickStart(const JointVector& goal);
  /// The start of every plan is cut off (the arm where the last probe's retreat ended, among leaves the planner's
  /// grid holds around it): backs the tool further off that leaf along the retreat's line, by the first of
  /// config.approach_extensions_m whose straight line is free, else lifts it (ArmMotion::liftTool). Once per retreat.
  /// True when the arm moved; an error when the hardware did not execute the motion (the job stops).
  Result<bool> backOffFromLastLeaf();
  /// Moves, approaches, measures and retreats for a planned attempt; fills the outcome and reason.
  void executeAttempt(ProbeAttempt& attempt, const ProbePose& pose, const PlannedMove& move,
                      const ProbeTarget& candidate);

  const ProbeJobConfig& config_;
  ProbeSpec probe_;
  Eigen::Vector3d tip_in_flange_m_;
  ArmMotion& motion_;
  ResultsLog& log_;
  JobEvents& events_;
  ProbePoseSearch pose_search_;
  /// Every probing pose and approach the stage searches is tested by this (ArmMotion::isValidAtLeaf).
  const ProbePoseSearch::ValidityCheck valid_at_leaf_;
  OrderHints order_hints_;
  /// Resume: the earlier run's rows on today's segments (plant index, segment index), placed by the leaf's study id
  /// or by where they were taken, never by their numbers (the rescan numbers segments anew).
  std::map<std::pair<size_t, size_t>, std::vector<const ProbeAttempt*>> earlier_;
  /// Revisit: per plant index, the candidates evaluated at and around last time's spots (every revisited segment's,
  /// filled before any pointer into them is taken), and per (plant index, segment index) the list tried.
  std::map<size_t, std::vector<ProbeTarget>> spots_;
  std::map<std::pair<size_t, size_t>, std::vector<const ProbeTarget*>> revisit_lists_;
  std::map<std::pair<size_t, size_t>, std::optional<Eigen::Vector3d>> revisit_spots_;
  AttemptMotion last_motion_;
  /// Set by a retreat while the arm stays where it ended: the retreat's direction (base_link, unit), for
  /// backOffFromLastLeaf.
  std::optional<Eigen::Vector3d> retreat_direction_;
  size_t attempt_number_ = 0;                      ///< attempts recorded by the current run()
  ErrorCode execution_code_ = ErrorCode::kFailed;  ///< why the last execution failure ended the job
};

}  // namespace leaf_probe
