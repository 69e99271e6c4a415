#include "leaf_probe/probing/probing_stage.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <sstream>

#include <pcl/kdtree/kdtree_flann.h>

#include "leaf_probe/common/format.h"
#include "leaf_probe/common/parallel.h"
#include "leaf_probe/common/stopwatch.h"
#include "leaf_probe/planning/motion_time.h"
#include "leaf_probe/planning/path_validator.h"
#include "leaf_probe/probing/job_report.h"

namespace leaf_probe {

namespace {

constexpr int kElbowFrame = 2;  // DH frame 2 sits at the elbow joint

/// Resume: an earlier row belongs to the segment of today's scan point nearest its target, if that is this close
/// (the target is a point of the leaf's surface; a rescan samples it again within a few mm).
constexpr double kEarlierRowPlaceM = 0.005;
/// ... and it tried a candidate of today's if their targets are this close (the same spot of the leaf).
constexpr double kSameSpotM = 0.002;

/// One probing-pose choice of a tour target.
struct TourChoice {
  size_t candidate;
  JointVector q_probe, q_approach;
  Eigen::Vector3d tip;
};

/// A lower bound on the joint motion time of the probe moves over these choices, whatever the order: every placed
/// target is reached once, at best by its cheapest arrival (from the start or from another target's choice).
/// `placed` receives the targets that have a choice.
double motionLowerBound(const ClusteredVisitProblem& problem, const std::vector<TourChoice>& nodes,
                        const JointVector& q_now, const MotionLimits& motion, std::vector<size_t>& placed) {
  double bound_s = 0.0;
  for (size_t t = 0; t + 1 < problem.first_node.size(); ++t) {
    if (problem.first_node[t + 1] == problem.first_node[t]) continue;
    placed.push_back(t);
    double arrival = std::numeric_limits<double>::infinity();
    for (size_t b = problem.first_node[t]; b < problem.first_node[t + 1]; ++b) {
      arrival = std::min(arrival, moveTime(q_now, nodes[b].q_approach, motion));
      for (size_t a = 0; a < nodes.size(); ++a) {
        if (a < problem.first_node[t] || a >= problem.first_node[t + 1]) {
          arrival = std::min(arrival, moveTime(nodes[a].q_approach, nodes[b].q_approach, motion));
        }
      }
    }
    bound_s += arrival;
  }
  return bound_s;
}

}  // namespace

ProbingStage::ProbingStage(const ProbeJobConfig& config, const ProbeSpec& probe, const JointLimits& preferred,
                           const Eigen::Vector3d& tip_in_flange_m, ArmMotion& motion, ResultsLog& log,
                           JobEvents& events)
    : config_(config),
      probe_(probe),
      tip_in_flange_m_(tip_in_flange_m),
      motion_(motion),
      log_(log),
      events_(events),
      pose_search_(motion.kinematics(), motion.arm().limits(),
                   [&] {
                     ProbePoseSearchConfig c = config.pose_search;
                     c.tip_in_flange_m = tip_in_flange_m;
                     c.preferred = preferred;
                     c.motion = config.motion;
                     return c;
                   }()),
      valid_at_leaf_([this](const JointVector& q) { return motion_.isValidAtLeaf(q); }) {}

ProbeAttempt ProbingStage::attemptCandidate(const PlantResult& plant, const LeafSegmentInfo& segment, size_t index,
                                            const ProbeTarget& candidate, bool preferred_only,
                                            const JointVector* hint) {
  last_motion_ = {};
  ProbeAttempt attempt;
  attempt.plant_id = plant.box.id;
  attempt.segment_id = static_cast<int>(segment.id);
  attempt.candidate_id = static_cast<int>(index);
  if (auto leaf = plant.leaf_ids.find(segment.id); leaf != plant.leaf_ids.end()) attempt.leaf_id = leaf->second;
  attempt.target_m = candidate.position;
  attempt.normal = candidate.normal;
  ProbePoseSearchStats search;
  auto poses =
      pose_search_.findRanked(candidate.position, candidate.normal, probe_, hint ? *hint : motion_.hardware().joints(),
                              valid_at_leaf_, config_.poses_per_candidate, &search, preferred_only);
  if (!poses) {
    attempt.outcome = ProbeOutcome::kUnreachable;
    attempt.reason = poses.error();
    if (search.first_rejected) {  // what is in the way, for the operator (and for a rescan from elsewhere)
      attempt.reason += "; the best-ranked one " +
                        std::string(search.first_rejected_on_approach ? "on its approach: " : "at the leaf: ") +
                        motion_.describeCollision(*search.first_rejected);
    }
    return attempt;
  }
  PlannedMove move;
  PlanningStageTimes planning;
  std::vector<ProbePose> extended;
  const ProbePose* pose = choosePoseOrExtended(*poses, move, planning, extended);
  // The same on the start's side: the arm where the last retreat ended can sit where the planner's grid cuts it off
  // (the denser the scan around a leaf, the likelier). Every later plan would fail the same way, so back off once.
  if (!motion_.plannerUnavailable() && !move.ok() && move.startCutOff()) {
    const Result<bool> moved = unstickStart(poses->front().q_approach);
    if (!moved) {
      attempt.outcome = ProbeOutcome::kExecutionFailed;
      attempt.reason = moved.error();
      execution_code_ = moved.code();
      return attempt;
    }
    if (*moved) {
      extended.clear();
      pose = choosePoseOrExtended(*poses, move, planning, extended);  // `planning` keeps both rounds' queries
    }
  }
  if (motion_.plannerUnavailable()) {
    attempt.outcome = ProbeOutcome::kExecutionFailed;  // stops the job; the row is not logged (nothing was tried)
    attempt.reason = move.error;
    return attempt;
  }
  attempt.joint_goal = pose->q_probe;
  attempt.planning = planning;  // every query of this attempt
  if (!move.ok()) {
    attempt.outcome = ProbeOutcome::kNoPath;
    attempt.reason = move.error + " (" + std::to_string(poses->size()) + " probing poses tried" +
                     (extended.empty() ? "" : ", and " + std::to_string(extended.size()) + " with longer approaches") +
                     ")";
    return attempt;
  }
  executeAttempt(attempt, *pose, move, candidate);
  return attempt;
}

const ProbePose* ProbingStage::choosePoseOrExtended(const std::vector<ProbePose>& poses, PlannedMove& move,
                                                    PlanningStageTimes& planning, std::vector<ProbePose>& extended) {
  const ProbePose* pose = choosePose(poses, move, planning);
  // The planner's occupancy is coarser than the exact tests: an approach pose among leaves can sit in a cell it
  // holds occupied (or where no roadmap edge is free). The same poses with the approach backed off further up the
  // probe axis, the straight line checked exactly, give it a goal above them.
  if (motion_.plannerUnavailable() || move.ok() ||
      (move.plan.status != PlanStatus::kGoalInCollision && move.plan.status != PlanStatus::kGoalNotConnected)) {
    return pose;
  }
  const ProbePoseSearch::ValidityCheck& valid = valid_at_leaf_;
  for (double extra_m : config_.approach_extensions_m) {
    for (const ProbePose& p : poses) {
      if (auto e = pose_search_.extendApproach(p, extra_m, valid)) extended.push_back(std::move(*e));
    }
  }
  if (extended.empty()) return pose;
  PlannedMove extended_move;
  const ProbePose* extended_pose = choosePose(extended, extended_move, planning);
  if (motion_.plannerUnavailable() || extended_move.ok()) {
    pose = extended_pose;
    move = std::move(extended_move);
  }
  return pose;
}

Result<bool> ProbingStage::unstickStart(const JointVector& goal) {
  // Back the way the arm came to where the planner plans on from (known space), else off the leaf along the retreat.
  if (motion_.backUntilPlannable(goal, "probing")) {
    retreat_direction_.reset();
    return true;
  }
  if (motion_.executionFailed()) return Error{"going back the way the arm came failed", ErrorCode::kFailed};
  return backOffFromLastLeaf();
}

Result<bool> ProbingStage::backOffFromLastLeaf() {
  if (!retreat_direction_) return false;
  const Eigen::Vector3d direction = *retreat_direction_;
  retreat_direction_.reset();  // once per retreat: a second cut-off start is not this leaf's doing
  const Result<bool> backed_off = motion_.moveToolStraight(direction, config_.approach_extensions_m, "probing",
                                                           "backing the tool off", " further along the retreat");
  if (!backed_off || *backed_off) return backed_off;
  const bool lifted = motion_.liftTool("probing");
  if (motion_.executionFailed()) return Error{"lifting the tool off the last leaf failed", ErrorCode::kFailed};
  return lifted;
}

const ProbePose* ProbingStage::choosePose(const std::vector<ProbePose>& poses, PlannedMove& move,
                                          PlanningStageTimes& planning) {
  // Of the ranked poses the planner reaches (each costs one query, ~ms), the one whose path is quickest and
  // shortest for the tool (estimated time + order_tip_weight_s_per_m x tool travel): a pose whose path swings
  // through home or another branch loses to one a little further down the ranking. A direct path ends the search.
  const ProbePose* pose = nullptr;
  double best_cost = std::numeric_limits<double>::infinity();
  for (const ProbePose& p : poses) {
    PlannedMove m = motion_.planMove(p.q_approach);
    if (motion_.plannerUnavailable()) {
      move = std::move(m);
      return nullptr;
    }
    planning.connect_ms += m.plan.connect_ms;
    planning.search_ms += m.plan.search_ms;
    planning.smoothing_ms += m.plan.smoothing_ms;
    planning.total_ms += m.plan.total_ms;
    if (!m.ok()) {
      if (!pose) {
        pose = &p;
        move = std::move(m);
      }
      continue;
    }
    const double cost = motion_.pathCost(m.path);
    const bool direct = m.plan.direct;
    if (cost < best_cost) {
      best_cost = cost;
      pose = &p;
      move = std::move(m);
    }
    if (direct) break;
  }
  return pose;
}

void ProbingStage::executeAttempt(ProbeAttempt& attempt, const ProbePose& pose, const PlannedMove& move,
                                  const ProbeTarget& candidate) {
  const PlanResult& plan = move.plan;
  std::vector<JointVector> path = move.path;
  path.insert(path.end(), pose.approach_path.begin() + 1, pose.approach_path.end());
  last_motion_ = {pose.q_approach, path};
  retreat_direction_.reset();  // the arm leaves where the last retreat ended
  attempt.tool_travel_m = motion_.toolTravel(path);
  attempt.elbow_travel_m = pointTravel(motion_.arm(), path, kElbowFrame, Eigen::Vector3d::Zero());
  attempt.motion_s = pathTime(move.path, config_.motion) + pathTime(pose.approach_path, config_.motion);
  if (attempt.tool_travel_m > config_.long_move_m) attempt.long_move = longMoveReason(move.path, plan);
  const std::string target = "plant " + std::to_string(attempt.plant_id) + " segment " +
                             std::to_string(attempt.segment_id) + " candidate " + std::to_string(attempt.candidate_id);
  Status status = motion_.execute(move.path, "move to the approach pose of " + target);
  if (status) status = motion_.execute(pose.approach_path, "final approach to " + target, PathKind::kDense);
  std::string instrument_error;
  if (status) {
    ReadingRequest request;
    request.probe = config_.probe;
    request.plant_id = attempt.plant_id;
    request.leaf_id = attempt.leaf_id;
    request.segment_id = attempt.segment_id;
    request.T_base_tip = motion_.kinematics().forward(pose.q_probe) * Eigen::Translation3d(tip_in_flange_m_);
    request.target_m = candidate.position;
    request.normal = candidate.normal;
    auto reading = motion_.hardware().measure(probe_, request);
    if (reading) {
      attempt.reading = std::move(*reading);
    } else if (reading.code() == ErrorCode::kCancelled || reading.code() == ErrorCode::kRobotLost) {
      status = reading.failure();
    } else {
      instrument_error = reading.error();  // the arm still retreats and the job goes on
    }
  }
  const std::vector<JointVector> retreat(pose.approach_path.rbegin(), pose.approach_path.rend());
  if (status) status = motion_.execute(retreat, "retreat from " + target, PathKind::kDense);
  if (status && retreat.size() > 1) {
    const auto tip = [&](const JointVector& q) { return motion_.kinematics().forward(q) * tip_in_flange_m_; };
    const Eigen::Vector3d along = tip(retreat.back()) - tip(retreat.front());
    if (along.norm() > 1e-6) retreat_direction_ = along.normalized();
  }
  if (!status) {
    attempt.outcome = ProbeOutcome::kExecutionFailed;
    attempt.reason = status.error();
    execution_code_ = status.code();  // the job ends with it (a lost robot, a cancel)
    return;
  }
  if (!instrument_error.empty()) {
    attempt.outcome = ProbeOutcome::kInstrumentFailed;
    attempt.reason = "instrument: " + instrument_error;
    events_.warn(target + ": the instrument failed (" + instrument_error + "); the arm retreated and the job goes on");
    if (events_.hooks().score) events_.hooks().score(attempt, pose.q_probe);
    return;
  }
  attempt.outcome = ProbeOutcome::kProbed;
  attempt.reason = "probed; planned path of " + std::to_string(move.path.size()) + " waypoints" +
                   (plan.direct ? " (direct)" : "") + (plan.detour == PlanDetour::kViaHome ? " (via home)" : "") +
                   (plan.detour == PlanDetour::kOverTheTop ? " (over the top)" : "") + "; move " +
                   formatFixed(pathTime(move.path, config_.motion), 2) + " s " +
                   formatFixed(motion_.toolTravel(move.path), 3) + " m, approach " +
                   formatFixed(pathTime(pose.approach_path, config_.motion), 2) + " s " +
                   formatFixed(motion_.toolTravel(pose.approach_path), 3) + " m";
  if (events_.hooks().score) events_.hooks().score(attempt, pose.q_probe);
}

Status ProbingStage::run(ProbeJobSummary& summary) {
  const auto started = Clock::now();
  attempt_number_ = 0;
  placeEarlierRows(summary);
  std::vector<SegmentWork> work = planWork(summary);
  events_.startProbing(work.size());
  if (config_.order == VisitOrderKind::kPaper) {
    // Segment by segment, both passes.
    for (SegmentWork& w : work) {
      if (auto status = runPass(w, summary, true); !status) return status;
      if (w.probed < config_.probes_per_segment) {
        if (auto status = runPass(w, summary, false); !status) return status;
      }
      if (auto status = finishSegment(w, summary); !status) return status;
      segmentDone(w, summary, work.size(), started);
    }
  } else if (auto status = runTour(work, summary, started); !status) {
    return status;
  }
  summary.probing_s = secondsSince(started);
  return Status::Ok();
}

std::vector<ProbingStage::SegmentWork> ProbingStage::planWork(ProbeJobSummary& summary) {
  prepareRevisits(summary);
  std::vector<SegmentWork> work;
  for (const auto& [plant_index, segment_index] : visitOrder(summary)) {
    SegmentWork w;
    w.plant = plant_index;
    w.segment = segment_index;
    w.candidates = candidatesOf(summary, plant_index, segment_index);
    if (const auto spot = revisit_spots_.find({plant_index, segment_index}); spot != revisit_spots_.end()) {
      w.revisit_spot = spot->second;
    }
    hintedFirst(w, summary);
    work.push_back(std::move(w));
    ++summary.segments;
  }
  return work;
}

void ProbingStage::hintedFirst(SegmentWork& w, const ProbeJobSummary& summary) const {
  const auto hint = order_hints_.find({w.plant, w.segment});
  if (hint == order_hints_.end()) return;
  const ProbeTarget* chosen = candidateAt(summary, w.plant, hint->second.first);
  std::stable_partition(w.candidates.begin(), w.candidates.end(), [&](const ProbeTarget* c) { return c == chosen; });
}

Status ProbingStage::runTour(std::vector<SegmentWork>& work, ProbeJobSummary& summary, Clock::time_point started) {
  // Pass 1 along the tour; then the segments pass 1 could not probe, which need other IK branches, in a tour of
  // their own (one swing over to those branches instead of one per segment), from where the arm is then.
  for (SegmentWork& w : work) {
    if (auto status = runPass(w, summary, true); !status) return status;
    if (w.probed >= config_.probes_per_segment || w.deferred.empty()) segmentDone(w, summary, work.size(), started);
  }
  std::vector<size_t> left;
  std::vector<std::pair<size_t, size_t>> targets;
  for (size_t i = 0; i < work.size(); ++i) {
    if (work[i].probed >= config_.probes_per_segment || work[i].deferred.empty()) continue;
    left.push_back(i);
    targets.emplace_back(work[i].plant, work[i].segment);
  }
  if (!left.empty()) {
    // Their choices on any IK branch, chosen with the order (as pass 1's), from where the arm is now.
    for (size_t k : choiceTour(targets, summary, false, "other IK branches", nullptr)) {
      SegmentWork& w = work[left[k]];
      hintedFirst(w, summary);
      if (auto status = runPass(w, summary, false); !status) return status;
      segmentDone(w, summary, work.size(), started);
    }
  }
  for (SegmentWork& w : work) {
    if (auto status = finishSegment(w, summary); !status) return status;
    segmentDone(w, summary, work.size(), started);
  }
  return Status::Ok();
}

void ProbingStage::placeEarlierRows(const ProbeJobSummary& summary) {
  earlier_.clear();
  const size_t rows = log_.earlierRows();
  if (rows == 0) return;
  // Per plant: its scan's points with the segment each belongs to (-1: none), and a tree over them.
  struct PlantPoints {
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    std::vector<int> segment_of_point;
    bool usable = false;
  };
  std::vector<PlantPoints> plants(summary.plants.size());
  for (size_t p = 0; p < summary.plants.size(); ++p) {
    const LeafSegmentation& seg = summary.plants[p].segmentation;
    if (!seg.cloud || seg.cloud->empty()) continue;
    plants[p].segment_of_point.assign(seg.cloud->size(), -1);
    for (size_t s = 0; s < seg.segments.size(); ++s) {
      for (int i : seg.segments[s].indices) plants[p].segment_of_point[static_cast<size_t>(i)] = static_cast<int>(s);
    }
    plants[p].tree.setInputCloud(seg.cloud);
    plants[p].usable = true;
  }
  // Today's segment of each study leaf id.
  std::map<int64_t, std::pair<size_t, size_t>> segment_of_leaf;
  for (size_t p = 0; p < summary.plants.size(); ++p) {
    const PlantResult& plant = summary.plants[p];
    for (size_t s = 0; s < plant.segmentation.segments.size(); ++s) {
      const auto leaf = plant.leaf_ids.find(plant.segmentation.segments[s].id);
      if (leaf != plant.leaf_ids.end()) segment_of_leaf.emplace(leaf->second, std::make_pair(p, s));
    }
  }
  size_t by_leaf = 0, by_position = 0, unplaced = 0;
  for (size_t r = 0; r < rows; ++r) {
    const ProbeAttempt& row = log_.attempts()[r];
    std::optional<std::pair<size_t, size_t>> at;
    if (const auto known = segment_of_leaf.find(row.leaf_id); row.leaf_id >= 0 && known != segment_of_leaf.end()) {
      at = known->second;
      ++by_leaf;
    } else {
      double best = kEarlierRowPlaceM * kEarlierRowPlaceM;
      pcl::Indices nearest(1);
      std::vector<float> sq(1);
      const pcl::PointXYZ q(static_cast<float>(row.target_m.x()), static_cast<float>(row.target_m.y()),
                            static_cast<float>(row.target_m.z()));
      for (size_t p = 0; p < plants.size(); ++p) {
        if (!plants[p].usable || plants[p].tree.nearestKSearch(q, 1, nearest, sq) < 1) continue;
        const int s = plants[p].segment_of_point[static_cast<size_t>(nearest[0])];
        if (s >= 0 && sq[0] <= best) {
          best = sq[0];
          at = std::make_pair(p, static_cast<size_t>(s));
        }
      }
      at ? ++by_position : ++unplaced;
    }
    if (at) earlier_[*at].push_back(&row);
  }
  events_.say("probing: resume: " + std::to_string(rows) + " earlier rows placed on today's segments (" +
              std::to_string(by_leaf) + " by leaf id, " + std::to_string(by_position) + " by position" +
              (unplaced ? ", " + std::to_string(unplaced) + " on no segment found today" : "") + ")");
}

int ProbingStage::earlierProbes(const SegmentWork& w) const {
  const auto it = earlier_.find({w.plant, w.segment});
  if (it == earlier_.end()) return 0;
  return static_cast<int>(std::count_if(it->second.begin(), it->second.end(),
                                        [](const ProbeAttempt* a) { return a->outcome == ProbeOutcome::kProbed; }));
}

bool ProbingStage::triedEarlier(const SegmentWork& w, const ProbeTarget& candidate) const {
  const auto it = earlier_.find({w.plant, w.segment});
  if (it == earlier_.end()) return false;
  // A row cut short while the arm moved said nothing about its target: tried again.
  return std::any_of(it->second.begin(), it->second.end(), [&](const ProbeAttempt* a) {
    return a->outcome != ProbeOutcome::kExecutionFailed && (a->target_m - candidate.position).norm() <= kSameSpotM;
  });
}

Status ProbingStage::runPass(SegmentWork& w, const ProbeJobSummary& summary, bool preferred_only) {
  const PlantResult& plant = summary.plants[w.plant];
  const LeafSegmentInfo& segment = plant.segmentation.segments[w.segment];
  const LeafSegmentation& seg = plant.segmentation;
  events_.report(JobStageEvent::Stage::kProbing, static_cast<int>(w.plant + 1), static_cast<int>(summary.plants.size()),
                 static_cast<int>(w.segment + 1), static_cast<int>(seg.segments.size()), plant.box.id,
                 static_cast<int>(segment.id));
  w.second_pass = w.second_pass || !preferred_only;
  // On resume, what an earlier run probed counts before anything is tried (the tour may put another candidate first
  // this time); only pass 1 counts it, once.
  if (preferred_only) w.probed += earlierProbes(w);
  for (const ProbeTarget* candidate : w.candidates) {
    if (w.probed >= config_.probes_per_segment) break;
    const size_t index = candidateIndex(summary, w.plant, candidate);
    ProbeAttempt key;
    key.plant_id = plant.box.id;
    key.segment_id = static_cast<int>(segment.id);
    key.candidate_id = static_cast<int>(index);
    if (log_.done(key) || triedEarlier(w, *candidate)) continue;  // recorded by pass 1 or by an earlier run
    // Pass 1 tries the tour's choice first (the candidate leads w.candidates), ranked near the chosen pose. Pass 2
    // ranks near where the arm is (other IK branches: a choice ranked near the tour's pose may sit a 2 pi wrist
    // turn or a base swing away from the arm when an earlier target of the tour was not probed).
    const auto hint = order_hints_.find({w.plant, w.segment});
    const bool hinted = preferred_only && hint != order_hints_.end() && hint->second.first == index;
    ProbeAttempt attempt =
        attemptCandidate(plant, segment, index, *candidate, preferred_only, hinted ? &hint->second.second : nullptr);
    if (w.revisit_spot) {
      const double off_m = (candidate->position - *w.revisit_spot).norm();
      const std::string where = "revisit: " + formatFixed(off_m * 1e3, 1) + " mm from last time's spot" +
                                (index >= seg.candidates.size() ? " (a candidate evaluated there on today's leaf)"
                                                                : " (a supervoxel candidate)");
      const bool near = off_m <= plant.visit_tolerance_m;
      attempt.reason = attempt.reason.empty() ? where : where + "; " + attempt.reason;
      if (!near && attempt.outcome == ProbeOutcome::kProbed) {
        attempt.reason += " (outside the " + formatFixed(plant.visit_tolerance_m * 1e3, 1) +
                          " mm tolerance: no candidate within it was reachable)";
      }
    }
    if (motion_.plannerUnavailable()) {
      return Error{"planner unavailable (" + motion_.plannerError() + "); plant " + std::to_string(attempt.plant_id) +
                   " segment " + std::to_string(attempt.segment_id) +
                   " and the rest were not tried, --resume continues there"};
    }
    // The arm reached the pose when it probed or the instrument failed: another IK branch would not help.
    if (preferred_only && attempt.outcome != ProbeOutcome::kProbed &&
        attempt.outcome != ProbeOutcome::kExecutionFailed && attempt.outcome != ProbeOutcome::kInstrumentFailed) {
      w.deferred.push_back(attempt);  // pass 2, if needed, tries it with every IK branch
      continue;
    }
    if (attempt.outcome == ProbeOutcome::kProbed) ++w.probed;
    if (auto status = record(attempt); !status) return status;
    if (attempt.outcome == ProbeOutcome::kExecutionFailed) {
      return Error{"execution failed: " + attempt.reason, execution_code_};
    }
  }
  return Status::Ok();
}

Status ProbingStage::record(const ProbeAttempt& attempt) {
  ++attempt_number_;
  events_.attemptRecorded();
  if (auto status = log_.append(attempt); !status) return status;
  if (events_.hooks().attempt_recorded) events_.hooks().attempt_recorded(attempt, last_motion_);
  events_.detail("probe " + std::to_string(attempt_number_) + ": plant " + std::to_string(attempt.plant_id) +
                 " segment " + std::to_string(attempt.segment_id) + " candidate " +
                 std::to_string(attempt.candidate_id) + ": " + toString(attempt.outcome) +
                 (attempt.outcome == ProbeOutcome::kProbed
                      ? " (planning " + formatFixed(attempt.planning.total_ms) + " ms, tool " +
                            formatFixed(attempt.tool_travel_m, 2) + " m, " + formatFixed(attempt.motion_s, 2) + " s)"
                      : " - " + attempt.reason) +
                 (attempt.long_move.empty() ? "" : "; long move: " + attempt.long_move));
  return Status::Ok();
}

Status ProbingStage::finishSegment(SegmentWork& w, ProbeJobSummary& summary) {
  if (!w.second_pass) {
    for (ProbeAttempt& a : w.deferred) {
      a.reason = "not needed: the segment was probed from another candidate; inside the roadmap ranges: " + a.reason;
      a.outcome = ProbeOutcome::kSkipped;
      if (auto status = log_.append(a); !status) return status;
      if (events_.hooks().attempt_recorded) events_.hooks().attempt_recorded(a, {});
      events_.detail("skipped: plant " + std::to_string(a.plant_id) + " segment " + std::to_string(a.segment_id) +
                     " candidate " + std::to_string(a.candidate_id) + ": " + a.reason);
    }
  }
  if (w.probed > 0) ++summary.segments_probed;
  return Status::Ok();
}

void ProbingStage::segmentDone(SegmentWork& w, const ProbeJobSummary& summary, size_t segments,
                               Clock::time_point started) {
  // One line per segment once it is done (the rows of each candidate go to the detail log).
  if (w.reported) return;
  w.reported = true;
  const size_t done = events_.segmentFinished(w.probed > 0);
  const PlantResult& plant = summary.plants[w.plant];
  const int segment_id = static_cast<int>(plant.segmentation.segments[w.segment].id);
  std::vector<ProbeAttempt> rows;
  for (const ProbeAttempt& r : log_.attempts()) {
    if (r.plant_id == plant.box.id && r.segment_id == segment_id) rows.push_back(r);
  }
  events_.say("probing: " + formatSegmentProgress(done, segments, plant.box.id, segment_id, rows, w.candidates.size(),
                                                  w.probed > 0, secondsSince(started)));
}

ProbeAttempt ProbingStage::probeTarget(const ProbeTarget& target) {
  PlantResult plant;
  LeafSegmentInfo segment;
  segment.id = target.segment;
  ProbeAttempt attempt = attemptCandidate(plant, segment, 0, target, true);
  if (motion_.plannerUnavailable()) return attempt;
  if (attempt.outcome == ProbeOutcome::kProbed || attempt.outcome == ProbeOutcome::kExecutionFailed ||
      attempt.outcome == ProbeOutcome::kInstrumentFailed) {
    return attempt;
  }
  return attemptCandidate(plant, segment, 0, target, false);
}

std::string ProbingStage::longMoveReason(const std::vector<JointVector>& path, const PlanResult& plan) const {
  std::vector<std::string> why;
  if (plan.detour == PlanDetour::kViaHome) why.push_back("via home (start or goal not connected to the roadmap)");
  if (plan.detour == PlanDetour::kOverTheTop)
    why.push_back("over the top (start or goal not connected to the roadmap)");
  if (plan.retreat_waypoints > 0) why.push_back("via a retreat waypoint");
  const JointVector& a = path.front();
  const JointVector& b = path.back();
  // A joint that turns by more than a quarter turn between two probing poses changes the IK branch (shoulder,
  // elbow or wrist flip) or spins the wrist.
  constexpr double kBranchChangeRad = M_PI / 2.0;
  for (int j = 0; j < kNumJoints; ++j) {
    if (std::abs(b[j] - a[j]) > kBranchChangeRad) {
      why.push_back(std::string(j >= 3 ? "wrist " + std::to_string(j - 2) : "joint " + std::to_string(j + 1)) +
                    " turns " + formatFixed(b[j] - a[j], 2) + " rad");
    }
  }
  const Eigen::Vector3d tip_a = motion_.kinematics().forward(a) * tip_in_flange_m_;
  const Eigen::Vector3d tip_b = motion_.kinematics().forward(b) * tip_in_flange_m_;
  const double straight_m = (tip_b - tip_a).norm();
  const double travel_m = motion_.toolTravel(path);
  if (!plan.direct && travel_m > 1.5 * straight_m + 0.2) {
    why.push_back("detour: " + std::to_string(path.size()) + " waypoints for a tip " + formatFixed(straight_m, 2) +
                  " m away");
  }
  if (why.empty()) why.push_back("the target is " + formatFixed(straight_m, 2) + " m from the previous pose");
  std::string out;
  for (const std::string& w : why) out += (out.empty() ? "" : "; ") + w;
  return out;
}
std::optional<Eigen::Vector3d> ProbingStage::revisitSpot(const PlantResult& plant, size_t segment_index,
                                                         std::vector<const ProbeTarget*>& candidates,
                                                         const std::vector<const ProbeTarget*>& spots) const {
  if (!plant.visit) return std::nullopt;
  const auto it = plant.visit->find(plant.segmentation.segments[segment_index].id);
  if (it == plant.visit->end() || !it->second) return std::nullopt;
  const Eigen::Vector3d spot = *it->second;
  std::vector<const ProbeTarget*> all;
  for (const ProbeTarget& c : plant.segmentation.candidates) {
    if (c.segment == it->first) all.push_back(&c);
  }
  // Nearest first puts those within the tolerance first, in order; the rest follow as the fallback.
  std::stable_sort(all.begin(), all.end(), [&](const ProbeTarget* a, const ProbeTarget* b) {
    return (a->position - spot).norm() < (b->position - spot).norm();
  });
  const size_t cap = 3 * static_cast<size_t>(std::max(1, config_.max_candidates_per_segment));
  if (all.size() > cap) all.resize(cap);
  // The candidates evaluated at and around the spot come first (nearest first, each with a collision-free pose).
  all.insert(all.begin(), spots.begin(), spots.end());
  candidates = std::move(all);
  return spot;
}

std::vector<ProbeTarget> ProbingStage::revisitSpotCandidates(const PlantResult& plant, size_t segment_index,
                                                             std::string* note) const {
  std::vector<ProbeTarget> kept;
  const LeafSegmentation& seg = plant.segmentation;
  if (!plant.visit || !seg.spot_tester) return kept;
  const uint32_t id = seg.segments[segment_index].id;
  const auto it = plant.visit->find(id);
  if (it == plant.visit->end() || !it->second) return kept;
  const auto started = Clock::now();
  const Eigen::Vector3d spot = *it->second;
  const ProbeSpotTester& tester = *seg.spot_tester;
  // Within the tolerance every sample of today's leaf, nearest first: a neighbour grown over the leaf can leave the
  // probe's wrist box inside its clearance at one point and outside it a millimetre away (the patch normal tilts
  // the box, 66 mm above the leaf, by ~1 mm per degree). Beyond, rings a patch radius apart across the whole leaf:
  // one grown over most of its surface may be free only far from the spot. The search below stops at the first
  // few with a pose.
  ProbeSpotTester::AroundCounts near_counts, counts;
  std::vector<ProbeTarget> around = tester.candidatesAround(id, spot, 0.0, plant.visit_tolerance_m, &near_counts);
  for (ProbeTarget& c :
       tester.candidatesAround(id, spot, tester.patchRadius(), std::numeric_limits<double>::infinity(), &counts)) {
    if ((c.position - spot).norm() > plant.visit_tolerance_m) around.push_back(std::move(c));
  }
  const ProbePoseSearch::ValidityCheck& valid = valid_at_leaf_;
  // The tour takes the first with a pose inside the roadmap ranges; a few more stand by for a failed plan.
  const size_t wanted = static_cast<size_t>(std::max(1, config_.probes_per_segment)) + 2;
  size_t searched = 0, free = 0;
  std::optional<double> nearest_free_m;
  std::string blocked;  // what is in the way of the nearest candidate, when it has no pose
  // In batches on every core (the validity check is thread-safe), taken in order: the result does not depend on
  // the thread count.
  const int threads = threadCount(0);
  const size_t batch = 4 * static_cast<size_t>(threads);
  const JointVector q_now = motion_.hardware().joints();
  for (size_t first = 0; first < around.size() && free < wanted; first += batch) {
    const size_t n = std::min(batch, around.size() - first);
    std::vector<std::optional<Result<std::vector<ProbePose>>>> found(n);
    std::vector<ProbePoseSearchStats> stats(n);
    parallelFor(n, threads, [&](size_t i) {
      const ProbeTarget& c = around[first + i];
      found[i] = pose_search_.findRanked(c.position, c.normal, probe_, q_now, valid, 1, &stats[i], false);
    });
    for (size_t i = 0; i < n && free < wanted; ++i) {
      const ProbeTarget& c = around[first + i];
      ++searched;
      if (*found[i]) {
        ++free;
        if (!nearest_free_m) nearest_free_m = (c.position - spot).norm();
        kept.push_back(c);
      } else if (first + i == 0) {
        kept.push_back(c);  // the nearest: its row says why the leaf is not probed at the spot
        blocked = found[i]->error();
        if (stats[i].first_rejected) blocked += " (" + motion_.describeCollision(*stats[i].first_rejected) + ")";
      }
    }
  }
  if (note) {
    const ProbeSpotTester::Spot at = tester.test(id, spot);
    std::string rejected;
    std::map<SpotRejection, size_t> why_not = near_counts.rejected;
    for (const auto& [why, n] : counts.rejected) why_not[why] += n;
    for (const auto& [why, n] : why_not) {
      rejected += (rejected.empty() ? "" : ", ") + toString(why) + " " + std::to_string(n);
    }
    *note = "revisit: plant " + std::to_string(plant.box.id) + " segment " + std::to_string(id) +
            (plant.leaf_ids.count(id) ? " (leaf " + std::to_string(plant.leaf_ids.at(id)) + ")" : "") +
            ": at last time's spot " + (at.target ? "a candidate" : toString(at.rejection)) + "; " +
            std::to_string(near_counts.spots) + " spots within " + formatFixed(plant.visit_tolerance_m * 1e3, 1) +
            " mm (" + std::to_string(near_counts.passed) + " candidates), " + std::to_string(counts.spots) + " spots " +
            formatFixed(tester.patchRadius() * 1e3, 1) + " mm apart across the leaf (" + std::to_string(counts.passed) +
            " candidates)" + (rejected.empty() ? "" : " (rejected: " + rejected + ")") + "; " + std::to_string(free) +
            " of the " + std::to_string(searched) + " nearest have a collision-free probing pose" +
            (nearest_free_m ? ", the nearest " + formatFixed(*nearest_free_m * 1e3, 1) + " mm from the spot" : "") +
            (blocked.empty() ? ""
                             : "; the nearest (" + formatFixed((around.front().position - spot).norm() * 1e3, 1) +
                                   " mm): " + blocked) +
            " (" + formatFixed(secondsSince(started) * 1e3, 0) + " ms)";
  }
  return kept;
}

void ProbingStage::prepareRevisits(const ProbeJobSummary& summary) {
  spots_.clear();
  revisit_lists_.clear();
  revisit_spots_.clear();
  // First every spot candidate (the vectors grow), then the lists that point into them.
  std::map<std::pair<size_t, size_t>, std::pair<size_t, size_t>> ranges;
  for (size_t p = 0; p < summary.plants.size(); ++p) {
    const PlantResult& plant = summary.plants[p];
    if (!plant.visit) continue;
    for (size_t s = 0; s < plant.segmentation.segments.size(); ++s) {
      if (!plant.visit->count(plant.segmentation.segments[s].id)) continue;
      std::string note;
      std::vector<ProbeTarget> found = revisitSpotCandidates(plant, s, &note);
      if (!note.empty()) events_.detail(note);
      std::vector<ProbeTarget>& all = spots_[p];
      ranges[{p, s}] = {all.size(), all.size() + found.size()};
      all.insert(all.end(), found.begin(), found.end());
    }
  }
  for (const auto& [key, range] : ranges) {
    const std::vector<ProbeTarget>& all = spots_[key.first];
    std::vector<const ProbeTarget*> spots;
    for (size_t k = range.first; k < range.second; ++k) spots.push_back(&all[k]);
    std::vector<const ProbeTarget*> list;
    const auto spot = revisitSpot(summary.plants[key.first], key.second, list, spots);
    revisit_spots_[key] = spot;
    if (spot) revisit_lists_[key] = std::move(list);
  }
}

std::vector<const ProbeTarget*> ProbingStage::candidatesOf(const ProbeJobSummary& summary, size_t plant,
                                                           size_t segment) const {
  if (const auto list = revisit_lists_.find({plant, segment}); list != revisit_lists_.end()) return list->second;
  return segmentCandidates(summary.plants[plant].segmentation, segment);
}

size_t ProbingStage::candidateIndex(const ProbeJobSummary& summary, size_t plant, const ProbeTarget* candidate) const {
  const std::vector<ProbeTarget>& own = summary.plants[plant].segmentation.candidates;
  const std::less<const ProbeTarget*> before;
  if (!before(candidate, own.data()) && before(candidate, own.data() + own.size())) {
    return static_cast<size_t>(candidate - own.data());
  }
  return own.size() + static_cast<size_t>(candidate - spots_.at(plant).data());
}

const ProbeTarget* ProbingStage::candidateAt(const ProbeJobSummary& summary, size_t plant, size_t index) const {
  const std::vector<ProbeTarget>& own = summary.plants[plant].segmentation.candidates;
  if (index < own.size()) return &own[index];
  return &spots_.at(plant).at(index - own.size());
}

std::vector<const ProbeTarget*> ProbingStage::segmentCandidates(const LeafSegmentation& seg,
                                                                size_t segment_index) const {
  const size_t id = seg.segments[segment_index].id;
  std::vector<const ProbeTarget*> candidates;
  for (const ProbeTarget& c : seg.candidates) {
    if (c.segment == id) candidates.push_back(&c);
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const ProbeTarget* a, const ProbeTarget* b) { return a->rms_m < b->rms_m; });
  if (candidates.size() > static_cast<size_t>(config_.max_candidates_per_segment)) {
    candidates.resize(config_.max_candidates_per_segment);
  }
  return candidates;
}
std::vector<size_t> ProbingStage::choiceTour(const std::vector<std::pair<size_t, size_t>>& paper,
                                             const ProbeJobSummary& summary, bool preferred_only,
                                             const std::string& what, std::vector<size_t>* unplaced) {
  // Choices per target: distinct collision-checked probing poses (inside the roadmap ranges in pass 1; any IK branch
  // in pass 2) of its first candidates that have one (lowest RMS first). The tour picks the order and one choice
  // per target together (planClusteredVisitOrder: the cost of an order is that of its best choices); the attempt
  // tries the chosen pose first. No choice at all: visited last, and reported.
  const JointVector q_now = motion_.hardware().joints();
  const Eigen::Vector3d tip_now = motion_.kinematics().forward(q_now) * tip_in_flange_m_;
  const ProbePoseSearch::ValidityCheck& valid = valid_at_leaf_;
  std::vector<TourChoice> nodes;
  ClusteredVisitProblem problem;
  problem.first_node.push_back(0);
  for (size_t t = 0; t < paper.size(); ++t) {
    order_hints_.erase(paper[t]);
    int with_pose = 0;
    for (const ProbeTarget* c : candidatesOf(summary, paper[t].first, paper[t].second)) {
      if (with_pose >= config_.order_candidates_per_target) break;
      auto poses = pose_search_.findRanked(c->position, c->normal, probe_, q_now, valid,
                                           static_cast<size_t>(config_.order_choices_per_target), nullptr,
                                           preferred_only, config_.order_choice_separation_rad);
      if (!poses) continue;
      ++with_pose;
      for (const ProbePose& p : *poses) {
        nodes.push_back({candidateIndex(summary, paper[t].first, c), p.q_probe, p.q_approach,
                         motion_.kinematics().forward(p.q_approach) * tip_in_flange_m_});
      }
    }
    problem.first_node.push_back(nodes.size());
  }
  // Cost of a move: the joint motion time between the approach configurations (where a move starts and ends) plus
  // the tip's straight distance, weighted: far targets mean roadmap paths with stops and longer tool travel.
  const double w = config_.order_tip_weight_s_per_m;
  problem.between = Eigen::MatrixXd::Zero(nodes.size(), nodes.size());
  for (size_t a = 0; a < nodes.size(); ++a) {
    problem.from_start.push_back(moveTime(q_now, nodes[a].q_approach, config_.motion) +
                                 w * (nodes[a].tip - tip_now).norm());
    problem.to_end.push_back(moveTime(nodes[a].q_approach, motion_.home(), config_.motion));
    for (size_t b = 0; b < nodes.size(); ++b) {
      problem.between(a, b) =
          moveTime(nodes[a].q_approach, nodes[b].q_approach, config_.motion) + w * (nodes[a].tip - nodes[b].tip).norm();
    }
  }
  VisitOrderConfig order_config;
  order_config.time_limit_ms = config_.order_time_limit_ms;
  auto tour = planClusteredVisitOrder(problem, order_config);
  if (!tour) {
    events_.say("order: " + what + ": " + tour.error() + "; keeping the paper's order");
    std::vector<size_t> identity(paper.size());
    for (size_t t = 0; t < paper.size(); ++t) identity[t] = t;
    return identity;
  }
  std::vector<size_t> placed;
  const double bound_s = motionLowerBound(problem, nodes, q_now, config_.motion, placed);
  double tour_motion_s = 0.0;  // the chosen tour's joint motion time alone (without the tip-distance term)
  for (size_t k = 0; k < tour->choice.size(); ++k) {
    tour_motion_s += moveTime(k == 0 ? q_now : nodes[tour->choice[k - 1]].q_approach, nodes[tour->choice[k]].q_approach,
                              config_.motion);
  }
  events_.say("order: " + what + ": " + std::to_string(tour->order.size()) + " targets, " +
              std::to_string(nodes.size()) + " probing-pose choices, estimated motion " + formatFixed(tour->cost, 1) +
              " s (nearest neighbour " + formatFixed(tour->nearest_neighbour_cost, 1) +
              " s, paper order with the best choices " + formatFixed(clusteredTourCost(problem, placed), 1) + " s), " +
              std::to_string(tour->improvements) + " improvements in " + formatFixed(tour->elapsed_ms, 1) + " ms" +
              (tour->converged ? "" : " (time limit: best tour so far)") + "; its joint motion " +
              formatFixed(tour_motion_s, 1) + " s, any order over these choices >= " + formatFixed(bound_s, 1) + " s");
  std::vector<size_t> ordered;
  for (size_t k = 0; k < tour->order.size(); ++k) {
    ordered.push_back(tour->order[k]);
    order_hints_[paper[tour->order[k]]] = {nodes[tour->choice[k]].candidate, nodes[tour->choice[k]].q_probe};
  }
  for (size_t t : tour->skipped) ordered.push_back(t);  // still attempted (and recorded)
  if (unplaced) *unplaced = tour->skipped;
  std::string names;
  for (size_t t : tour->skipped) {
    const PlantResult& plant = summary.plants[paper[t].first];
    names += " " + std::to_string(plant.box.id) + "/" + std::to_string(plant.segmentation.segments[paper[t].second].id);
  }
  if (!names.empty()) {
    events_.say("order: " + what + ": no collision-free probing pose" +
                (preferred_only ? " inside the roadmap ranges" : "") + ", visited last (plant/segment):" + names);
  }
  return ordered;
}
std::vector<std::pair<size_t, size_t>> ProbingStage::visitOrder(ProbeJobSummary& summary) {
  const auto started = Clock::now();
  summary.order = config_.order;
  std::vector<std::pair<size_t, size_t>> paper;
  for (size_t p = 0; p < summary.plants.size(); ++p) {
    const PlantResult& plant = summary.plants[p];
    for (size_t s = 0; s < plant.segmentation.segments.size(); ++s) {
      // Revisit (a study): only the leaves probed last time.
      if (plant.visit && !plant.visit->count(plant.segmentation.segments[s].id)) continue;
      paper.emplace_back(p, s);
    }
  }
  if (config_.order == VisitOrderKind::kPaper || paper.size() < 2) return paper;
  order_hints_.clear();
  std::vector<size_t> unplaced;
  std::vector<std::pair<size_t, size_t>> ordered;
  for (size_t t : choiceTour(paper, summary, true, "shortest", &unplaced)) ordered.push_back(paper[t]);
  summary.order_unplaced = unplaced.size();
  summary.order_ms = secondsSince(started) * 1e3;
  return ordered;
}

}  // namespace leaf_probe
