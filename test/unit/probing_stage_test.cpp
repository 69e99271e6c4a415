// ProbingStage over fake hardware and a fake planner: candidate order, the two passes, attempt rows and their
// outcomes, skipped rows, an unavailable planner and a failed execution stopping the stage, the tour.
#include "leaf_probe/probing/probing_stage.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <limits>

#include "job_fakes.h"

namespace leaf_probe {
namespace {

using job_fakes::FakeArm;
using job_fakes::FakeChamberHardware;
using job_fakes::FakePlanner;

const Eigen::Vector3d kTipInFlange(0.0, 0.0, 0.06);

std::string dirOf(const std::string& name) {
  // Per process: another checkout's run of this test (a worktree, CI beside a developer) must not share it.
  return ::testing::TempDir() + "/probing_stage_test_" + std::to_string(::getpid()) + "_" + name;
}

std::string freshDir(const std::string& name) {
  const std::string dir = dirOf(name);
  std::filesystem::remove_all(dir);
  return dir;
}

struct Rig {
  /// `resume`: the results folder of `name` is kept and its rows read back (an earlier run's).
  explicit Rig(const std::string& name, VisitOrderKind order = VisitOrderKind::kPaper,
               JointLimits preferred = FakeArm().limits(), bool resume = false)
      : log_result(ResultsLog::open(resume ? dirOf(name) : freshDir(name), resume)), log(*log_result) {
    config.order = order;
    motion.setHome(hardware.joints());
    stage = std::make_unique<ProbingStage>(config, probe, preferred, kTipInFlange, motion, log, events);
  }
  ProbeJobConfig config;
  ProbeSpec probe;  // 90 deg, 6 mm
  FakeArm arm;
  FakePlanner planner;
  FakeChamberHardware hardware;
  Result<ResultsLog> log_result;
  ResultsLog& log;
  std::vector<JobStageEvent> stages;
  std::vector<std::string> details;
  std::vector<std::string> said;
  JobEvents events{[this] {
    ProbeJobHooks h;
    h.progress = [this](const std::string& s) { said.push_back(s); };
    h.stage = [this](const JobStageEvent& e) { stages.push_back(e); };
    h.detail = [this](const std::string& s) { details.push_back(s); };
    return h;
  }()};
  ArmMotion motion{config, arm, kTipInFlange, planner, hardware, events};
  std::unique_ptr<ProbingStage> stage;
};

ProbeTarget target(uint32_t segment, const Eigen::Vector3d& p, double rms_m) {
  ProbeTarget t;
  t.segment = segment;
  t.position = p;
  t.normal = Eigen::Vector3d::UnitZ();
  t.rms_m = rms_m;
  return t;
}

/// A plant whose segments and candidates are given; the rest of the segmentation is empty.
PlantResult plantWith(int id, const std::vector<uint32_t>& segments, const std::vector<ProbeTarget>& candidates) {
  PlantResult plant;
  plant.box.id = id;
  for (uint32_t s : segments) {
    LeafSegmentInfo info;
    info.id = s;
    plant.segmentation.segments.push_back(info);
  }
  plant.segmentation.candidates = candidates;
  return plant;
}

const Eigen::Vector3d kReachable(0.60, 0.15, 0.25);
const Eigen::Vector3d kFar(3.0, 0.0, 0.25);

TEST(ProbingStage, CandidatesLowestRmsFirstCappedAndOfTheirSegmentOnly) {
  Rig rig("candidates");
  rig.config.max_candidates_per_segment = 2;
  const PlantResult plant = plantWith(1, {7, 8},
                                      {target(7, kReachable, 0.0003), target(8, kReachable, 0.0001),
                                       target(7, kReachable, 0.0001), target(7, kReachable, 0.0002)});
  const auto candidates = rig.stage->segmentCandidates(plant.segmentation, 0);
  ASSERT_EQ(candidates.size(), 2u);
  EXPECT_EQ(candidates[0], &plant.segmentation.candidates[2]);
  EXPECT_EQ(candidates[1], &plant.segmentation.candidates[3]);
}

TEST(ProbingStage, PaperOrderProbesEverySegmentAndRecordsEachAttempt) {
  Rig rig("paper");
  ProbeJobSummary summary;
  summary.plants.push_back(plantWith(
      1, {0, 1}, {target(0, kReachable, 0.0001), target(1, kReachable + Eigen::Vector3d(0.05, 0.0, 0.0), 0.0001)}));
  ASSERT_TRUE(rig.stage->run(summary));
  EXPECT_EQ(summary.segments, 2u);
  EXPECT_EQ(summary.segments_probed, 2u);
  EXPECT_EQ(summary.order, VisitOrderKind::kPaper);
  ASSERT_EQ(rig.log.attempts().size(), 2u);
  EXPECT_EQ(rig.hardware.measurements, 2);
  const UrKinematics& k = rig.motion.kinematics();
  for (size_t i = 0; i < 2; ++i) {
    const ProbeAttempt& a = rig.log.attempts()[i];
    const ProbeTarget& c = summary.plants[0].segmentation.candidates[i];
    EXPECT_EQ(a.plant_id, 1);
    EXPECT_EQ(a.segment_id, static_cast<int>(i));
    EXPECT_EQ(a.candidate_id, static_cast<int>(i));
    EXPECT_EQ(a.outcome, ProbeOutcome::kProbed) << a.reason;
    EXPECT_EQ(a.target_m, c.position);
    EXPECT_EQ(a.normal, c.normal);
    ASSERT_TRUE(a.joint_goal.has_value());
    // The tip 6 mm above the target along its normal, the probe axis against it.
    const Isometry T = k.forward(*a.joint_goal);
    EXPECT_NEAR((T * kTipInFlange - (c.position + 0.006 * c.normal)).norm(), 0.0, 1e-6);
    EXPECT_NEAR(T.linear().col(2).dot(-c.normal), 1.0, 1e-6);
    EXPECT_GT(a.tool_travel_m, 0.0);
    EXPECT_EQ(a.reason.rfind("probed; planned path of 2 waypoints (direct)", 0), 0u) << a.reason;
  }
  // Each probe: the planned move, the approach and the retreat, the last two dense.
  ASSERT_EQ(rig.hardware.kinds.size(), 6u);
  EXPECT_EQ(rig.hardware.kinds[0], PathKind::kPlanned);
  EXPECT_EQ(rig.hardware.kinds[1], PathKind::kDense);
  EXPECT_EQ(rig.hardware.kinds[2], PathKind::kDense);
  ASSERT_FALSE(rig.stages.empty());
  EXPECT_EQ(rig.stages.back().stage, JobStageEvent::Stage::kProbing);
  EXPECT_EQ(rig.stages.back().segments_total, 2u);
  EXPECT_EQ(rig.stages.back().target, 2);
  EXPECT_EQ(rig.stages.back().attempted, 1u);
  EXPECT_EQ(rig.events.attempted(), 2u);
}

TEST(ProbingStage, AFailedCandidateIsRecordedAsSkippedWhenAnotherProbesTheSegment) {
  Rig rig("skipped");
  ProbeJobSummary summary;
  summary.plants.push_back(plantWith(2, {5}, {target(5, kFar, 0.0001), target(5, kReachable, 0.0002)}));
  ASSERT_TRUE(rig.stage->run(summary));
  ASSERT_EQ(rig.log.attempts().size(), 2u);
  EXPECT_EQ(rig.log.attempts()[0].candidate_id, 1);
  EXPECT_EQ(rig.log.attempts()[0].outcome, ProbeOutcome::kProbed);
  EXPECT_EQ(rig.log.attempts()[1].candidate_id, 0);
  EXPECT_EQ(rig.log.attempts()[1].outcome, ProbeOutcome::kSkipped);
  EXPECT_EQ(rig.log.attempts()[1].reason.rfind("not needed: the segment was probed from another candidate", 0), 0u);
  EXPECT_EQ(summary.segments_probed, 1u);
  EXPECT_EQ(rig.hardware.measurements, 1);
}

TEST(ProbingStage, AnUnreachableSegmentGetsItsSecondPassAndOneRowPerCandidate) {
  Rig rig("unreachable");
  ProbeJobSummary summary;
  summary.plants.push_back(plantWith(1, {0}, {target(0, kFar, 0.0001), target(0, kFar, 0.0002)}));
  ASSERT_TRUE(rig.stage->run(summary));
  ASSERT_EQ(rig.log.attempts().size(), 2u);
  for (const ProbeAttempt& a : rig.log.attempts()) {
    EXPECT_EQ(a.outcome, ProbeOutcome::kUnreachable);
    EXPECT_FALSE(a.reason.empty());
    EXPECT_FALSE(a.joint_goal.has_value());
  }
  EXPECT_EQ(summary.segments, 1u);
  EXPECT_EQ(summary.segments_probed, 0u);
  EXPECT_EQ(rig.hardware.measurements, 0);
  EXPECT_TRUE(rig.hardware.paths.empty());
}

TEST(ProbingStage, PosesOutsideThePreferredRangesAreTriedInPassTwo) {
  // Preferred ranges no probing pose fits (the base turned the other way): pass 1 finds none, pass 2 probes.
  JointLimits preferred = FakeArm().limits();
  preferred.lower[0] = -0.5;
  preferred.upper[0] = 0.5;
  Rig rig("preferred", VisitOrderKind::kPaper, preferred);
  ProbeJobSummary summary;
  summary.plants.push_back(plantWith(1, {0}, {target(0, kReachable, 0.0001)}));
  const ProbeAttempt first = rig.stage->attemptCandidate(summary.plants[0], summary.plants[0].segmentation.segments[0],
                                                         0, summary.plants[0].segmentation.candidates[0], true);
  EXPECT_EQ(first.outcome, ProbeOutcome::kUnreachable);
  ASSERT_TRUE(rig.stage->run(summary));
  ASSERT_EQ(rig.log.attempts().size(), 1u);
  EXPECT_EQ(rig.log.attempts()[0].outcome, ProbeOutcome::kProbed);
  EXPECT_EQ(summary.segments_probed, 1u);
}

/// A planner answer that refuses every query with `status` and `message`.
PlanResult refusal(PlanStatus status, const std::string& message) {
  PlanResult r;
  r.status = status;
  r.message = message;
  return r;
}

TEST(ProbingStage, NoPathIsRecordedWithThePosesTried) {
  Rig rig("nopath");
  rig.planner.answer = [](const JointVector&, const JointVector&) { return refusal(PlanStatus::kNoPath, "blocked"); };
  ProbeJobSummary summary;
  summary.plants.push_back(plantWith(1, {0}, {target(0, kReachable, 0.0001)}));
  ASSERT_TRUE(rig.stage->run(summary));
  ASSERT_EQ(rig.log.attempts().size(), 1u);
  const ProbeAttempt& a = rig.log.attempts()[0];
  EXPECT_EQ(a.outcome, ProbeOutcome::kNoPath);
  EXPECT_EQ(a.reason.rfind("no path: blocked (", 0), 0u) << a.reason;
  EXPECT_NE(a.reason.find("probing poses tried)"), std::string::npos);
  EXPECT_TRUE(a.joint_goal.has_value());
}

TEST(ProbingStage, AnApproachPoseThePlannerHoldsOccupiedGetsALongerApproach) {
  Rig rig("longer_approach");
  // The planner's coarse cells hold everything up to 20 cm above the leaf: approach poses below are refused.
  rig.planner.answer = [&rig](const JointVector& start, const JointVector& goal) {
    const double tip_z = (rig.motion.kinematics().forward(goal) * kTipInFlange).z();
    if (tip_z < kReachable.z() + 0.20) return refusal(PlanStatus::kGoalInCollision, "goal touches occupied cells");
    return FakePlanner::straight(start, goal);
  };
  ProbeJobSummary summary;
  summary.plants.push_back(plantWith(1, {0}, {target(0, kReachable, 0.0001)}));
  ASSERT_TRUE(rig.stage->run(summary));
  ASSERT_EQ(rig.log.attempts().size(), 1u);
  const ProbeAttempt& a = rig.log.attempts()[0];
  EXPECT_EQ(a.outcome, ProbeOutcome::kProbed) << a.reason;
  // 0.10 m (the default) + 0.10 m: the first extension whose approach pose the planner takes; the log line gives
  // the approach's tool travel.
  const double approach_m = rig.config.pose_search.approach_distance_m + rig.config.approach_extensions_m.at(0);
  ASSERT_NEAR(approach_m, 0.20, 1e-12);
  EXPECT_NE(a.reason.find(" s 0.200 m"), std::string::npos) << a.reason;

  // Refused at every height: no path, and the reason counts the longer approaches tried.
  Rig never("longer_approach_refused");
  never.planner.answer = [](const JointVector&, const JointVector&) {
    return refusal(PlanStatus::kGoalInCollision, "goal touches occupied cells");
  };
  ProbeJobSummary refused;
  refused.plants.push_back(plantWith(1, {0}, {target(0, kReachable, 0.0001)}));
  ASSERT_TRUE(never.stage->run(refused));
  ASSERT_EQ(never.log.attempts().size(), 1u);
  EXPECT_EQ(never.log.attempts()[0].outcome, ProbeOutcome::kNoPath);
  EXPECT_NE(never.log.attempts()[0].reason.find("with longer approaches"), std::string::npos)
      << never.log.attempts()[0].reason;
}

// The planner's coarse cells cut off every pose with the tip less than 20 cm above the leaves: the end of a retreat
// (10.6 cm above the last leaf: the stand-off and the approach distance) among them. Home too, with `home_too`, once
// the first leaf is probed.
std::function<PlanResult(const JointVector&, const JointVector&)> cutOffNearLeaves(Rig& rig, bool home_too) {
  const JointVector home = rig.hardware.joints();
  return [&rig, home, home_too](const JointVector& start, const JointVector& goal) {
    const bool at_home = (start - home).cwiseAbs().maxCoeff() < 1e-9;
    const bool low = (rig.motion.kinematics().forward(start) * kTipInFlange).z() < kReachable.z() + 0.20;
    if ((at_home && home_too && rig.hardware.measurements > 0) || (!at_home && low)) {
      return refusal(PlanStatus::kStartNotConnected, "start not connected");
    }
    return FakePlanner::straight(start, goal);
  };
}

PlantResult leavesApart(int leaves) {
  std::vector<uint32_t> segments;
  std::vector<ProbeTarget> candidates;
  for (int i = 0; i < leaves; ++i) {
    segments.push_back(static_cast<uint32_t>(i));
    candidates.push_back(target(static_cast<uint32_t>(i), kReachable + Eigen::Vector3d(0.05 * i, 0.0, 0.0), 0.0001));
  }
  return plantWith(1, segments, candidates);
}

bool saidSomething(const Rig& rig, const std::string& text) {
  return std::any_of(rig.said.begin(), rig.said.end(),
                     [&](const std::string& s) { return s.find(text) != std::string::npos; });
}

/// Two leaves probed, the planner cutting off the starts near them (cutOffNearLeaves): both probed, seven motions
/// (move, approach and retreat for each, and the one that unsticks the start between them).
void probeTwoLeavesCutOffNearThem(Rig& rig, bool home_too) {
  rig.planner.answer = cutOffNearLeaves(rig, home_too);
  ProbeJobSummary summary;
  summary.plants.push_back(leavesApart(2));
  ASSERT_TRUE(rig.stage->run(summary));
  ASSERT_EQ(rig.log.attempts().size(), 2u);
  for (const ProbeAttempt& a : rig.log.attempts()) EXPECT_EQ(a.outcome, ProbeOutcome::kProbed) << a.reason;
  ASSERT_EQ(rig.hardware.kinds.size(), 7u);
}

TEST(ProbingStage, AStartThePlannerCutsOffAfterARetreatGoesBackTheWayItCame) {
  Rig rig("way_back");
  const JointVector home = rig.hardware.joints();
  probeTwoLeavesCutOffNearThem(rig, false);
  if (HasFatalFailure()) return;
  // Move, approach, retreat; back along the planned move to its start (home, which the planner plans on from: not
  // down to the leaf again), then the second probe from there.
  EXPECT_EQ(rig.hardware.kinds[3], PathKind::kPlanned);
  EXPECT_EQ(rig.hardware.paths[3].size(), 2u);
  EXPECT_LT((rig.hardware.paths[3].back() - home).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_TRUE(saidSomething(rig, "going back the way it came"));
}

TEST(ProbingStage, AStartCutOffWithNoWayBackBacksOffAlongTheRetreatOnce) {
  Rig rig("back_off");
  probeTwoLeavesCutOffNearThem(rig, true);
  if (HasFatalFailure()) return;
  // Move, approach, retreat; the back-off (dense, straight up the probe axis by the first extension, 0.10 m), then
  // the second probe from there.
  EXPECT_EQ(rig.hardware.kinds[3], PathKind::kDense);
  EXPECT_EQ(rig.hardware.kinds[4], PathKind::kPlanned);
  const std::vector<JointVector>& back_off = rig.hardware.paths.at(3);
  const UrKinematics& k = rig.motion.kinematics();
  const Eigen::Vector3d from = k.forward(back_off.front()) * kTipInFlange;
  const Eigen::Vector3d to = k.forward(back_off.back()) * kTipInFlange;
  EXPECT_NEAR((to - from).z(), rig.config.approach_extensions_m.at(0), 1e-3);
  EXPECT_NEAR((to - from).head<2>().norm(), 0.0, 1e-3);
  EXPECT_TRUE(saidSomething(rig, "backing the tool off 0.10 m further along the retreat"));

  // Cut off at every height: one back-off after the retreat, then no path, and no more motion for the third leaf.
  Rig never("back_off_refused");
  const JointVector never_home = never.hardware.joints();
  never.planner.answer = [&never, never_home](const JointVector& start, const JointVector& goal) {
    if ((start - never_home).cwiseAbs().maxCoeff() > 1e-9 || never.hardware.measurements > 0) {
      return refusal(PlanStatus::kStartNotConnected, "start not connected");
    }
    return FakePlanner::straight(start, goal);
  };
  ProbeJobSummary refused;
  refused.plants.push_back(leavesApart(3));
  ASSERT_TRUE(never.stage->run(refused));
  ASSERT_EQ(never.log.attempts().size(), 3u);
  EXPECT_EQ(never.log.attempts()[0].outcome, ProbeOutcome::kProbed);
  EXPECT_EQ(never.log.attempts()[1].outcome, ProbeOutcome::kNoPath);
  EXPECT_EQ(never.log.attempts()[2].outcome, ProbeOutcome::kNoPath);
  EXPECT_EQ(never.hardware.kinds.size(), 4u);  // move, approach, retreat, one back-off
}

TEST(ProbingStage, AnUnavailablePlannerStopsTheStageWithoutARow) {
  Rig rig("unavailable");
  rig.planner.unavailable = true;
  ProbeJobSummary summary;
  summary.plants.push_back(plantWith(3, {4, 5}, {target(4, kReachable, 0.0001), target(5, kReachable, 0.0001)}));
  const Status status = rig.stage->run(summary);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error(),
            "planner unavailable (the planner node does not answer); plant 3 segment 4 and the rest were not tried, "
            "--resume continues there");
  EXPECT_TRUE(rig.log.attempts().empty());
  EXPECT_EQ(rig.planner.queries.size(), 1u);
}

TEST(ProbingStage, AFailedExecutionIsRecordedAndStopsTheStage) {
  Rig rig("execution");
  rig.hardware.fail_execute_after = 1;  // the move reaches the approach pose, the approach fails
  ProbeJobSummary summary;
  summary.plants.push_back(plantWith(1, {0, 1}, {target(0, kReachable, 0.0001), target(1, kReachable, 0.0001)}));
  const Status status = rig.stage->run(summary);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error(), "execution failed: protective stop");
  ASSERT_EQ(rig.log.attempts().size(), 1u);
  EXPECT_EQ(rig.log.attempts()[0].outcome, ProbeOutcome::kExecutionFailed);
  EXPECT_EQ(rig.hardware.measurements, 0);
}

TEST(ProbingStage, AFailedInstrumentIsRecordedTheArmRetreatsAndTheStageGoesOn) {
  Rig rig("instrument");
  rig.hardware.instrument_fails = true;
  ProbeJobSummary summary;
  PlantResult plant = plantWith(
      1, {0, 1}, {target(0, kReachable, 0.0001), target(1, kReachable + Eigen::Vector3d(0.05, 0.0, 0.0), 0.0001)});
  plant.leaf_ids = {{0, 41}, {1, 42}};  // a study's leaf ids reach the rows and the instrument
  summary.plants.push_back(plant);
  ASSERT_TRUE(rig.stage->run(summary));
  ASSERT_EQ(rig.log.attempts().size(), 2u) << "the job went on to the second segment";
  for (const ProbeAttempt& a : rig.log.attempts()) {
    EXPECT_EQ(a.outcome, ProbeOutcome::kInstrumentFailed);
    EXPECT_NE(a.reason.find("no answer within 30 s"), std::string::npos) << a.reason;
    EXPECT_EQ(a.leaf_id, 41 + a.segment_id);
  }
  ASSERT_EQ(rig.hardware.requests.size(), 2u);
  EXPECT_EQ(rig.hardware.requests[0].leaf_id, 41);
  EXPECT_EQ(rig.hardware.requests[0].probe, rig.config.probe);
  // Move, approach and retreat each time: the arm left the leaf.
  EXPECT_EQ(rig.hardware.kinds.size(), 6u);
  EXPECT_EQ(rig.events.warnings().size(), 2u) << "each failure is a warning of a degraded job";
}

TEST(ProbingStage, RevisitVisitsOnlyLastTimesLeavesAtTheirSpot) {
  Rig rig("revisit");
  ProbeJobSummary summary;
  const Eigen::Vector3d spot = kReachable + Eigen::Vector3d(0.05, 0.0, 0.0);
  PlantResult plant =
      plantWith(1, {0, 1},
                {target(0, kReachable, 0.0001), target(1, spot + Eigen::Vector3d(0.02, 0.0, 0.0), 0.0001),
                 target(1, spot + Eigen::Vector3d(0.003, 0.0, 0.0), 0.0009)});
  plant.visit = std::map<uint32_t, std::optional<Eigen::Vector3d>>{{1, spot}};
  plant.visit_tolerance_m = 0.005;
  summary.plants.push_back(plant);
  ASSERT_TRUE(rig.stage->run(summary));
  EXPECT_EQ(summary.segments, 1u) << "segment 0 was not probed last time";
  ASSERT_EQ(rig.log.attempts().size(), 1u);
  const ProbeAttempt& a = rig.log.attempts()[0];
  EXPECT_EQ(a.segment_id, 1);
  EXPECT_EQ(a.outcome, ProbeOutcome::kProbed) << a.reason;
  // The candidate 3 mm from last time's spot, although another has the lower plane-fit RMS (it is 2 cm away).
  EXPECT_LT((a.target_m - spot).norm(), 0.005);
}

TEST(ProbingStage, ARevisitWhoseSpotIsBlockedTodayProbesTheLeafElsewhereAndSaysSo) {
  Rig rig("revisit_fallback");
  ProbeJobSummary summary;
  // Last time's spot is out of reach today (kFar: no IK); the leaf's other candidate, 3 cm off it, is not.
  const Eigen::Vector3d spot = kFar;
  PlantResult plant =
      plantWith(1, {1}, {target(1, kReachable, 0.0001), target(1, spot + Eigen::Vector3d(0.002, 0.0, 0.0), 0.0009)});
  plant.visit = std::map<uint32_t, std::optional<Eigen::Vector3d>>{{1, spot}};
  plant.visit_tolerance_m = 0.005;
  summary.plants.push_back(plant);
  ASSERT_TRUE(rig.stage->run(summary));
  // Both rows: the one at the spot (tried first, then recorded as skipped once the other probed the leaf).
  ASSERT_EQ(rig.log.attempts().size(), 2u);
  const bool spot_first = (rig.log.attempts()[0].target_m - spot).norm() < 0.005;
  const ProbeAttempt& near = rig.log.attempts()[spot_first ? 0 : 1];
  const ProbeAttempt& fallback = rig.log.attempts()[spot_first ? 1 : 0];
  EXPECT_LT((near.target_m - spot).norm(), 0.005);
  EXPECT_NE(near.outcome, ProbeOutcome::kProbed);
  EXPECT_EQ(near.candidate_id, 1) << "the spot's candidate, although its plane-fit RMS is the higher";
  EXPECT_EQ(fallback.outcome, ProbeOutcome::kProbed) << fallback.reason;
  EXPECT_EQ((fallback.target_m - kReachable).norm(), 0.0);
  EXPECT_NE(fallback.reason.find("outside the 5.0 mm tolerance"), std::string::npos) << fallback.reason;
  EXPECT_NE(near.reason.find("revisit: 2.0 mm from last time's spot"), std::string::npos) << near.reason;
}

/// A flat leaf of 120 x 40 mm (1 mm samples) centred at kReachable, segmented by the real segmenter: its candidates
/// and the spot tester of its segmentation.
PlantResult segmentedLeaf() {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (double x = -0.0595; x < 0.06; x += 0.001) {
    for (double y = -0.0195; y < 0.02; y += 0.001) {
      cloud.push_back(pcl::PointXYZ(static_cast<float>(kReachable.x() + x), static_cast<float>(kReachable.y() + y),
                                    static_cast<float>(kReachable.z())));
    }
  }
  LeafSegmenterConfig config;
  config.threads = 1;
  auto seg = LeafSegmenter(config).segment(cloud);
  EXPECT_TRUE(seg.ok()) << seg.error();
  PlantResult plant;
  plant.box.id = 1;
  plant.segmentation = std::move(*seg);
  EXPECT_EQ(plant.segmentation.segments.size(), 1u);
  return plant;
}

/// Points of a horizontal plate `height_m` above the leaf over x in [x_min, x_max] (base_link), wider than the leaf:
/// a grown neighbour leaf overhanging part of it.
std::vector<Eigen::Vector3d> overhang(double x_min, double x_max, double height_m) {
  std::vector<Eigen::Vector3d> points;
  for (double x = x_min; x <= x_max; x += 0.002) {
    for (double y = -0.08; y <= 0.08; y += 0.002) points.emplace_back(x, kReachable.y() + y, kReachable.z() + height_m);
  }
  return points;
}

/// Runs the stage on `plant`, revisiting `spot` on its first segment (5 mm tolerance) with `obstacles` in the way.
Status runRevisit(Rig& rig, PlantResult plant, const Eigen::Vector3d& spot,
                  const std::vector<Eigen::Vector3d>& obstacles) {
  rig.motion.setObstacles(obstacles);
  plant.visit = std::map<uint32_t, std::optional<Eigen::Vector3d>>{{plant.segmentation.segments[0].id, spot}};
  plant.visit_tolerance_m = 0.005;
  ProbeJobSummary summary;
  summary.plants.push_back(plant);
  return rig.stage->run(summary);
}

TEST(ProbingStage, ARevisitWhoseCandidatesAreAllCoveredProbesTheLeafAtAFreeSpotOfItsExposedPart) {
  // The leaf spans x = kReachable.x() -/+ 60 mm. A plate 45 mm above it covers x up to kReachable.x() + 10 mm: the
  // flange and tool box (6 cm wide, 3 mm clearance) clears it only beyond ~ +43 mm. The segmenter's candidates on
  // the covered part are kept (on the mock-up, every candidate the segmenter gives such a leaf is covered).
  PlantResult plant = segmentedLeaf();
  ASSERT_TRUE(plant.segmentation.spot_tester);
  const double covered_to_x = kReachable.x() + 0.010;
  std::vector<ProbeTarget>& own = plant.segmentation.candidates;
  own.erase(std::remove_if(own.begin(), own.end(), [&](const ProbeTarget& c) { return c.position.x() > covered_to_x; }),
            own.end());
  ASSERT_GE(own.size(), 2u);
  std::vector<Eigen::Vector3d> obstacles = overhang(kReachable.x() - 0.1, covered_to_x, 0.045);
  for (const auto& p : *plant.segmentation.cloud) obstacles.push_back(p.getVector3fMap().cast<double>());
  // Last time's spot on the exposed end, 50 mm from the centre: no candidate of the segmenter's within 5 mm.
  const Eigen::Vector3d spot = kReachable + Eigen::Vector3d(0.050, 0.0005, 0.0);
  for (const ProbeTarget& c : own) ASSERT_GT((c.position - spot).norm(), 0.03);
  {
    // Without a revisit the leaf cannot be probed: every candidate of the segmenter's is covered.
    Rig rig("revisit_covered_plain");
    rig.motion.setObstacles(obstacles);
    ProbeJobSummary summary;
    summary.plants.push_back(plant);
    ASSERT_TRUE(rig.stage->run(summary));
    ASSERT_EQ(rig.log.attempts().size(), std::min<size_t>(own.size(), rig.config.max_candidates_per_segment));
    for (const ProbeAttempt& a : rig.log.attempts()) EXPECT_EQ(a.outcome, ProbeOutcome::kUnreachable) << a.reason;
  }
  Rig rig("revisit_covered");
  ASSERT_TRUE(runRevisit(rig, plant, spot, obstacles));
  const auto probed = std::find_if(rig.log.attempts().begin(), rig.log.attempts().end(),
                                   [](const ProbeAttempt& a) { return a.outcome == ProbeOutcome::kProbed; });
  ASSERT_NE(probed, rig.log.attempts().end()) << "the exposed part holds a free spot";
  EXPECT_LT((probed->target_m - spot).norm(), 0.005) << probed->reason;
  EXPECT_GT(probed->target_m.x(), covered_to_x + 0.03) << "on the exposed part";
  EXPECT_NEAR(probed->target_m.z(), kReachable.z(), 1e-6) << "a point of the leaf";
  EXPECT_GE(probed->candidate_id, static_cast<int>(own.size())) << "a candidate evaluated at the spot";
  EXPECT_EQ(probed->reason.rfind("revisit: ", 0), 0u) << probed->reason;
  EXPECT_NE(probed->reason.find("evaluated there"), std::string::npos) << probed->reason;
  EXPECT_EQ(rig.hardware.requests.size(), 1u) << "one probe, at the spot";
  // The job log says what the revisit found on the leaf.
  EXPECT_TRUE(std::any_of(rig.details.begin(), rig.details.end(), [](const std::string& d) {
    return d.find("revisit: plant 1 segment") != std::string::npos &&
           d.find("have a collision-free probing pose") != std::string::npos;
  }));
}

TEST(ProbingStage, ARevisitWhoseSpotIsCoveredProbesTheNearestFreeSpotAndSaysHowFar) {
  // Last time's spot is under the plate now; the nearest free part of the leaf is ~33 mm beyond the plate's edge.
  PlantResult plant = segmentedLeaf();
  const double covered_to_x = kReachable.x() + 0.0;
  const std::vector<Eigen::Vector3d> obstacles = overhang(kReachable.x() - 0.1, covered_to_x, 0.045);
  const Eigen::Vector3d spot = kReachable + Eigen::Vector3d(-0.0205, 0.0005, 0.0);
  Rig rig("revisit_spot_covered");
  ASSERT_TRUE(runRevisit(rig, plant, spot, obstacles));
  // The job log says the candidate at the spot has no collision-free pose, and how far the nearest free one is.
  EXPECT_TRUE(std::any_of(rig.details.begin(), rig.details.end(), [](const std::string& d) {
    return d.find("revisit: plant 1 segment") != std::string::npos && d.find("the nearest (0.") != std::string::npos;
  })) << "a line on what is in the way at the spot";
  const auto probed = std::find_if(rig.log.attempts().begin(), rig.log.attempts().end(),
                                   [](const ProbeAttempt& a) { return a.outcome == ProbeOutcome::kProbed; });
  ASSERT_NE(probed, rig.log.attempts().end());
  const double off_m = (probed->target_m - spot).norm();
  EXPECT_GT(probed->target_m.x(), covered_to_x + 0.03);
  EXPECT_LT(probed->target_m.x(), covered_to_x + 0.03 + 2.0 * plant.segmentation.spot_tester->patchRadius())
      << "the nearest free spot, not any";
  EXPECT_NE(probed->reason.find("revisit: " + std::to_string(static_cast<int>(off_m * 1e3))), std::string::npos)
      << probed->reason;
  EXPECT_NE(probed->reason.find("outside the 5.0 mm tolerance"), std::string::npos) << probed->reason;
}

TEST(ProbingStage, ARevisitOfAFreeLeafProbesAtLastTimesSpotEvenFarFromEverySupervoxelCandidate) {
  PlantResult plant = segmentedLeaf();
  // The point of the leaf (a patch radius and 1 mm inside its edge) farthest from every candidate of the segmenter.
  const double inset = plant.segmentation.spot_tester->patchRadius() + 0.001;
  Eigen::Vector3d spot = kReachable;
  double farthest = 0.0;
  for (const auto& p : *plant.segmentation.cloud) {
    const Eigen::Vector3d q = p.getVector3fMap().cast<double>();
    if (std::abs(q.x() - kReachable.x()) > 0.06 - inset || std::abs(q.y() - kReachable.y()) > 0.02 - inset) continue;
    double nearest = std::numeric_limits<double>::infinity();
    for (const ProbeTarget& c : plant.segmentation.candidates) nearest = std::min(nearest, (c.position - q).norm());
    if (nearest > farthest) {
      farthest = nearest;
      spot = q;
    }
  }
  ASSERT_GT(farthest, 0.005) << "no supervoxel candidate within the tolerance of the spot";
  spot.z() += 0.0008;  // last time's leaf, mapped into today's frame, is not exactly on today's samples
  Rig rig("revisit_free_spot");
  ProbeJobSummary summary;
  plant.visit = std::map<uint32_t, std::optional<Eigen::Vector3d>>{{plant.segmentation.segments[0].id, spot}};
  plant.visit_tolerance_m = 0.005;
  summary.plants.push_back(plant);
  ASSERT_TRUE(rig.stage->run(summary));
  ASSERT_EQ(rig.log.attempts().size(), 1u);
  const ProbeAttempt& a = rig.log.attempts()[0];
  EXPECT_EQ(a.outcome, ProbeOutcome::kProbed) << a.reason;
  EXPECT_LT((a.target_m - spot).norm(), 0.001) << a.reason;
  EXPECT_EQ(a.reason.rfind("revisit: 0.", 0), 0u) << a.reason;
  EXPECT_EQ(a.reason.find("outside"), std::string::npos) << a.reason;
}

TEST(ProbingStage, AResumePlacesEarlierRowsByWhereTheyWereTakenNotByTheirNumbers) {
  // The earlier run probed the leaf at leaf_b, then numbered segment 0. Today's rescan numbers it 1, and segment 0
  // is the leaf at leaf_a, never probed.
  const Eigen::Vector3d leaf_a = kReachable, leaf_b = kReachable + Eigen::Vector3d(0.05, 0.0, 0.0);
  {
    auto earlier = ResultsLog::open(freshDir("resume_by_position"), false);
    ASSERT_TRUE(earlier.ok()) << earlier.error();
    ProbeAttempt row;
    row.plant_id = 1;
    row.segment_id = 0;
    row.candidate_id = 0;
    row.target_m = leaf_b;
    row.outcome = ProbeOutcome::kProbed;
    ASSERT_TRUE(earlier->append(row));
    // Then leaf_a, cut short while the arm moved (a cancel): tried again today.
    row.segment_id = 1;
    row.target_m = leaf_a;
    row.outcome = ProbeOutcome::kExecutionFailed;
    ASSERT_TRUE(earlier->append(row));
  }
  Rig rig("resume_by_position", VisitOrderKind::kPaper, FakeArm().limits(), true);
  ASSERT_EQ(rig.log.earlierRows(), 2u);
  ProbeJobSummary summary;
  PlantResult plant =
      plantWith(1, {0, 1}, {target(0, leaf_a, 0.0001), target(1, leaf_b + Eigen::Vector3d(0.0005, 0, 0), 0.0001)});
  // Today's scan: a patch of points around each leaf's spot, 1 mm apart, each patch its segment.
  plant.segmentation.cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (int s = 0; s < 2; ++s) {
    const Eigen::Vector3d centre = s == 0 ? leaf_a : leaf_b;
    for (int i = -3; i <= 3; ++i) {
      for (int j = -3; j <= 3; ++j) {
        plant.segmentation.segments[s].indices.push_back(static_cast<int>(plant.segmentation.cloud->size()));
        const Eigen::Vector3d p = centre + Eigen::Vector3d(0.001 * i, 0.001 * j, 0.0);
        plant.segmentation.cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      }
    }
  }
  summary.plants.push_back(plant);
  ASSERT_TRUE(rig.stage->run(summary));
  ASSERT_EQ(rig.log.attempts().size(), 3u) << "two rows of the earlier run, one of today";
  const ProbeAttempt& today = rig.log.attempts()[2];
  EXPECT_EQ(today.segment_id, 0) << "today's segment 0 (leaf_a) was never probed";
  EXPECT_EQ(today.outcome, ProbeOutcome::kProbed) << today.reason;
  EXPECT_LT((today.target_m - leaf_a).norm(), 1e-9);
  bool said = false;
  for (const std::string& line : rig.said) said |= line.find("2 earlier rows placed") != std::string::npos;
  EXPECT_TRUE(said);
}

TEST(ProbingStage, TheShortestOrderVisitsEverySegmentOnceWithItsChoice) {
  Rig rig("shortest", VisitOrderKind::kShortest);
  ProbeJobSummary summary;
  // Listed far, near, middle from where the arm is: the tour should not take the paper's order.
  summary.plants.push_back(plantWith(
      1, {0, 1, 2},
      {target(0, Eigen::Vector3d(0.75, 0.30, 0.25), 0.0001), target(1, Eigen::Vector3d(0.55, 0.16, 0.25), 0.0001),
       target(2, Eigen::Vector3d(0.65, 0.22, 0.25), 0.0001)}));
  const auto order = rig.stage->visitOrder(summary);
  ASSERT_EQ(order.size(), 3u);
  std::vector<size_t> segments;
  for (const auto& [p, s] : order) segments.push_back(s);
  EXPECT_EQ(segments, (std::vector<size_t>{1, 2, 0}));
  EXPECT_EQ(summary.order_unplaced, 0u);
  EXPECT_EQ(rig.stage->orderHints().size(), 3u);
  ASSERT_TRUE(rig.stage->run(summary));
  ASSERT_EQ(rig.log.attempts().size(), 3u);
  EXPECT_EQ(rig.log.attempts()[0].segment_id, 1);
  EXPECT_EQ(rig.log.attempts()[1].segment_id, 2);
  EXPECT_EQ(rig.log.attempts()[2].segment_id, 0);
  EXPECT_EQ(summary.segments_probed, 3u);
}

TEST(ProbingStage, LongMoveReasons) {
  Rig rig("long");
  JointVector a = job_fakes::homeJoints(), b = a;
  b[5] += 2.0;
  PlanResult plan;
  plan.detour = PlanDetour::kViaHome;
  plan.message = "the planner's text, not read";
  const std::string why = rig.stage->longMoveReason({a, b}, plan);
  EXPECT_NE(why.find("via home (start or goal not connected to the roadmap)"), std::string::npos) << why;
  EXPECT_NE(why.find("wrist 3 turns 2.00 rad"), std::string::npos) << why;
  EXPECT_EQ(why.find("retreat"), std::string::npos) << why;
  plan.detour = PlanDetour::kOverTheTop;
  plan.retreat_waypoints = 1;
  plan.message = "via home";  // text alone says nothing
  const std::string over = rig.stage->longMoveReason({a, b}, plan);
  EXPECT_NE(over.find("over the top"), std::string::npos) << over;
  EXPECT_NE(over.find("via a retreat waypoint"), std::string::npos) << over;
  EXPECT_EQ(over.find("via home"), std::string::npos) << over;
  plan = PlanResult{};
  plan.direct = true;
  EXPECT_EQ(rig.stage->longMoveReason({a, a}, plan), "the target is 0.00 m from the previous pose");
}

}  // namespace
}  // namespace leaf_probe
