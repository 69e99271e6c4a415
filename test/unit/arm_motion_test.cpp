// ArmMotion over fake hardware and a fake planner: what it plans, validates, executes and records.
#include "leaf_probe/probing/arm_motion.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <limits>

#include "job_fakes.h"
#include "leaf_probe/planning/motion_time.h"

namespace leaf_probe {
namespace {

using job_fakes::FakeArm;
using job_fakes::FakeChamberHardware;
using job_fakes::FakePlanner;
using job_fakes::homeJoints;

struct Rig {
  ProbeJobConfig config;
  FakeArm arm;
  FakePlanner planner;
  FakeChamberHardware hardware;
  std::vector<std::string> said;
  std::vector<std::string> executed;
  JobEvents events{[this] {
    ProbeJobHooks h;
    h.progress = [this](const std::string& s) { said.push_back(s); };
    h.executing = [this](const std::vector<JointVector>&, const std::string& what) { executed.push_back(what); };
    return h;
  }()};
  ArmMotion motion{config, arm, Eigen::Vector3d(0.0, 0.0, 0.06), planner, hardware, events};
  Rig() { motion.setHome(hardware.joints()); }
};

JointVector offset(const JointVector& q, int joint, double rad) {
  JointVector out = q;
  out[joint] += rad;
  return out;
}

/// A planner that plans a direct path from every start but those `cut_off` says it does not connect.
std::function<PlanResult(const JointVector&, const JointVector&)> cutOffWhere(
    std::function<bool(const JointVector&)> cut_off) {
  return [cut_off](const JointVector& from, const JointVector& goal) {
    PlanResult r;
    if (cut_off(from)) {
      r.status = PlanStatus::kStartNotConnected;
      r.message = "no collision-free edge from the start";
      return r;
    }
    r.status = PlanStatus::kSuccess;
    r.direct = true;
    r.path = {from, goal};
    return r;
  };
}

/// Connects only these starts.
std::function<PlanResult(const JointVector&, const JointVector&)> plannedOnlyFrom(std::vector<JointVector> starts) {
  return cutOffWhere([starts](const JointVector& q) {
    return std::none_of(starts.begin(), starts.end(), [&](const JointVector& s) { return (q - s).norm() < 1e-9; });
  });
}

TEST(ArmMotion, DirectMoveIsValidatedExecutedAndTimed) {
  Rig rig;
  const JointVector goal = offset(homeJoints(), 0, 0.3);
  const PlannedMove move = rig.motion.planMove(goal);
  ASSERT_TRUE(move.ok()) << move.error;
  ASSERT_EQ(move.path.size(), 2u);
  EXPECT_TRUE(move.plan.direct);
  ASSERT_TRUE(rig.motion.execute(move.path, "test move"));
  EXPECT_EQ(rig.hardware.joints(), goal);
  ASSERT_EQ(rig.executed.size(), 1u);
  EXPECT_EQ(rig.executed[0], "test move");
  EXPECT_NEAR(rig.motion.robotMotionS(), pathTime(move.path, rig.config.motion), 1e-12);
  EXPECT_GT(rig.motion.robotMotionS(), 0.0);
  EXPECT_EQ(rig.motion.validatorRejections(), 0u);
  EXPECT_FALSE(rig.motion.plannerUnavailable());
}

TEST(ArmMotion, ObstaclesReachThePlannerAndTheValidityTest) {
  Rig rig;
  const Eigen::Vector3d flange = rig.motion.kinematics().forward(homeJoints()).translation();
  EXPECT_TRUE(rig.motion.isValid(homeJoints()));
  // A point 2 mm below the flange box (6 cm long): inside the 3 mm clearance.
  rig.motion.setObstacles({flange + Eigen::Vector3d(0.0, 0.0, -0.062)});
  EXPECT_EQ(rig.planner.obstacle_sets.back(), 1u);
  EXPECT_EQ(rig.motion.obstacles().size(), 1u);
  EXPECT_FALSE(rig.motion.isValid(homeJoints()));
  const std::string why = rig.motion.describeCollision(homeJoints());
  EXPECT_NE(why.find("DH frame 6"), std::string::npos) << why;
  EXPECT_NE(why.find("within 3 mm"), std::string::npos) << why;
  // 1 cm further down it is clear.
  rig.motion.setObstacles({flange + Eigen::Vector3d(0.0, 0.0, -0.075)});
  EXPECT_TRUE(rig.motion.isValid(homeJoints()));
  EXPECT_EQ(rig.motion.describeCollision(homeJoints()), "no collision");
}

TEST(ArmMotion, OccupancyThatCannotBeSetIsAWarning) {
  Rig rig;
  rig.planner.fail_set = true;
  rig.motion.setObstacles({Eigen::Vector3d(2.0, 2.0, 2.0)});
  ASSERT_EQ(rig.events.warnings().size(), 1u);
  EXPECT_NE(rig.events.warnings()[0].find("could not be set"), std::string::npos);
}

TEST(ArmMotion, ValidatorRejectsAPlanThroughObstaclePoints) {
  Rig rig;
  const JointVector goal = offset(homeJoints(), 0, 0.6);
  // A point where the flange passes half-way along the straight joint-space line: the planner (fake) ignores it.
  const JointVector mid = offset(homeJoints(), 0, 0.3);
  rig.motion.setObstacles({rig.motion.kinematics().forward(mid).translation()});
  const PlannedMove move = rig.motion.planMove(goal);
  EXPECT_FALSE(move.ok());
  EXPECT_NE(move.error.find("validator rejected"), std::string::npos) << move.error;
  EXPECT_TRUE(move.path.empty());
  EXPECT_EQ(rig.motion.validatorRejections(), 1u);
}

TEST(ArmMotion, UnavailablePlannerStopsAndIsRemembered) {
  Rig rig;
  rig.planner.unavailable = true;
  const PlannedMove move = rig.motion.planMove(offset(homeJoints(), 0, 0.3));
  EXPECT_FALSE(move.ok());
  EXPECT_TRUE(rig.motion.plannerUnavailable());
  EXPECT_EQ(rig.motion.plannerError(), "the planner node does not answer");
  EXPECT_EQ(rig.planner.queries.size(), 1u);  // no fallback is tried
  rig.motion.setHome(offset(homeJoints(), 0, 0.5));
  const Status home = rig.motion.returnHome();
  ASSERT_FALSE(home);
  EXPECT_NE(home.error().find("the arm stays where it is"), std::string::npos);
  EXPECT_TRUE(rig.hardware.paths.empty());
}

TEST(ArmMotion, GoesViaHomeWhenStartAndGoalAreNotConnected) {
  Rig rig;
  const JointVector home = homeJoints();
  const JointVector start = offset(home, 0, 0.4), goal = offset(home, 0, -0.4);
  ASSERT_TRUE(rig.hardware.executePath({home, start}, PathKind::kPlanned));
  // Only moves to or from home are connected.
  rig.planner.answer = [&](const JointVector& a, const JointVector& b) {
    if (a == home || b == home) return FakePlanner::straight(a, b);
    PlanResult r;
    r.status = PlanStatus::kGoalNotConnected;
    r.message = "goal not connected";
    return r;
  };
  const PlannedMove move = rig.motion.planMove(goal);
  ASSERT_TRUE(move.ok()) << move.error;
  EXPECT_EQ(move.plan.message, "via home");
  EXPECT_EQ(move.plan.detour, PlanDetour::kViaHome);
  ASSERT_EQ(move.path.size(), 3u);
  EXPECT_EQ(move.path[1], home);
  EXPECT_FALSE(move.plan.direct);
}

TEST(ArmMotion, GoesOverTheTopWhenTheRoadmapPathHasManyStops) {
  Rig rig;
  const JointVector home = homeJoints();
  const JointVector start = offset(home, 0, 0.1), goal = offset(home, 0, -0.1);
  ASSERT_TRUE(rig.hardware.executePath({home, start}, PathKind::kPlanned));
  // The roadmap answer between start and goal swings the base half a turn and back; every other query is direct.
  rig.planner.answer = [&](const JointVector& a, const JointVector& b) {
    if (a != start || b != goal) return FakePlanner::straight(a, b);
    PlanResult r = FakePlanner::straight(a, b);
    r.direct = false;
    r.path = {a, offset(a, 0, 1.5), offset(a, 0, 3.0), offset(b, 0, 1.5), b};
    return r;
  };
  const PlannedMove move = rig.motion.planMove(goal);
  ASSERT_TRUE(move.ok()) << move.error;
  EXPECT_EQ(move.plan.message, "over the top");
  EXPECT_EQ(move.plan.detour, PlanDetour::kOverTheTop);
  ASSERT_EQ(move.path.size(), 4u);
  const UrKinematics& k = rig.motion.kinematics();
  // The tool is lifted straight up by the first lift (0.10 m) at both ends.
  EXPECT_NEAR(k.forward(move.path[1]).translation().z() - k.forward(start).translation().z(), 0.10, 1e-6);
  EXPECT_NEAR(k.forward(move.path[2]).translation().z() - k.forward(goal).translation().z(), 0.10, 1e-6);
  EXPECT_NEAR((k.forward(move.path[1]).translation() - k.forward(start).translation()).head<2>().norm(), 0.0, 1e-6);
  EXPECT_LT(rig.motion.pathCost(move.path), rig.motion.pathCost(rig.planner.answer(start, goal).path));
}

TEST(ArmMotion, NearestValidSolutionIsTheClosestCollisionFreeOne) {
  Rig rig;
  const Isometry T = rig.motion.kinematics().forward(homeJoints());
  const auto q = rig.motion.nearestValidSolution({T});
  ASSERT_TRUE(q.has_value());
  EXPECT_LT((*q - homeJoints()).cwiseAbs().maxCoeff(), 1e-6);
  // Out of reach: none.
  Isometry far = T;
  far.translation() = Eigen::Vector3d(3.0, 0.0, 0.5);
  EXPECT_FALSE(rig.motion.nearestValidSolution({far}).has_value());
}

TEST(ArmMotion, StraightLineAndLift) {
  Rig rig;
  std::vector<JointVector> path;
  ASSERT_TRUE(rig.motion.checkStraightLine(homeJoints(), 0.2, Eigen::Vector3d::UnitX(), nullptr, &path));
  ASSERT_EQ(path.size(), 41u);  // one sample every 5 mm, q_start first
  const UrKinematics& k = rig.motion.kinematics();
  const Eigen::Vector3d a = k.forward(path.front()).translation(), b = k.forward(path.back()).translation();
  EXPECT_NEAR((b - a - Eigen::Vector3d(0.2, 0.0, 0.0)).norm(), 0.0, 1e-6);
  // A point on the line: a collision, geometric.
  rig.motion.setObstacles({a + Eigen::Vector3d(0.1, 0.0, -0.03)});
  bool geometric = false;
  const Status blocked = rig.motion.checkStraightLine(homeJoints(), 0.2, Eigen::Vector3d::UnitX(), &geometric);
  ASSERT_FALSE(blocked);
  EXPECT_TRUE(geometric);
  EXPECT_NE(blocked.error().find("sweep line collides"), std::string::npos) << blocked.error();
  // The lift goes 0.10 m straight up as one dense path.
  rig.motion.setObstacles({});
  ASSERT_TRUE(rig.motion.liftTool());
  ASSERT_EQ(rig.hardware.kinds.size(), 1u);
  EXPECT_EQ(rig.hardware.kinds[0], PathKind::kDense);
  EXPECT_NEAR(k.forward(rig.hardware.joints()).translation().z() - a.z(), 0.10, 1e-6);
}

TEST(ArmMotion, NoPathHomeIsAWarningAndTheArmStays) {
  Rig rig;
  const JointVector away = offset(homeJoints(), 0, 0.4);
  ASSERT_TRUE(rig.hardware.executePath({homeJoints(), away}, PathKind::kPlanned));
  rig.planner.answer = [](const JointVector&, const JointVector&) {
    PlanResult r;
    r.status = PlanStatus::kNoPath;
    r.message = "blocked";
    return r;
  };
  EXPECT_TRUE(rig.motion.returnHome());
  EXPECT_EQ(rig.hardware.joints(), away);
  ASSERT_EQ(rig.events.warnings().size(), 1u);
  EXPECT_NE(rig.events.warnings()[0].find("no path back home"), std::string::npos);
}

// A sweep (dense, after a planned move to its start) ended where the planner does not connect: the arm goes back the
// way it came, every waypoint checked again, to the start the planner reached, and plans from there; a move the trail
// did not record (the hardware moved on its own) leaves no way back.
TEST(ArmMotion, GoesBackTheWayItCameToTheLastPlannedPose) {
  Rig rig;
  const JointVector start = offset(homeJoints(), 0, 0.3);
  ASSERT_TRUE(rig.motion.execute({homeJoints(), start}, "to the sweep start"));
  std::vector<JointVector> line;
  ASSERT_TRUE(rig.motion.checkStraightLine(start, 0.2, Eigen::Vector3d::UnitX(), nullptr, &line));
  ASSERT_TRUE(rig.motion.execute(line, "sweep", PathKind::kDense));
  rig.planner.answer = plannedOnlyFrom({start, homeJoints()});
  ASSERT_TRUE(rig.motion.returnHome());
  EXPECT_TRUE(rig.events.warnings().empty()) << rig.events.warnings()[0];
  EXPECT_EQ(rig.hardware.joints(), homeJoints());
  ASSERT_EQ(rig.hardware.paths.size(), 4u);  // to the start, the sweep, back the way it came, home
  EXPECT_EQ(rig.hardware.kinds[2], PathKind::kDense);
  EXPECT_EQ(rig.hardware.paths[2].size(), line.size());
  EXPECT_EQ(rig.hardware.paths[2].front(), line.back());
  EXPECT_EQ(rig.hardware.paths[2].back(), start);
  EXPECT_TRUE(std::any_of(rig.said.begin(), rig.said.end(), [](const std::string& s) {
    return s.find("going back the way it came") != std::string::npos;
  }));

  // An obstacle on the way back: no way back (the lift is tried instead), nothing moves along it.
  Rig blocked;
  ASSERT_TRUE(blocked.motion.execute({homeJoints(), start}, "to the sweep start"));
  ASSERT_TRUE(blocked.motion.execute(line, "sweep", PathKind::kDense));
  const Eigen::Vector3d middle = blocked.motion.kinematics().forward(line[line.size() / 2]).translation();
  blocked.motion.setObstacles({middle});
  EXPECT_FALSE(blocked.motion.backToPlannedPose("test"));
  EXPECT_EQ(blocked.hardware.paths.size(), 2u);

  // The hardware moved without the trail: no way back is known.
  Rig moved;
  ASSERT_TRUE(moved.motion.execute({homeJoints(), start}, "to the sweep start"));
  ASSERT_TRUE(moved.hardware.executePath({start, offset(start, 1, 0.2)}, PathKind::kPlanned));
  ASSERT_TRUE(moved.motion.execute({offset(start, 1, 0.2), offset(start, 1, 0.25)}, "dense", PathKind::kDense));
  EXPECT_FALSE(moved.motion.backToPlannedPose("test"));
}

// An approach and its retreat after a planned move to a pose the planner reached without connecting it: home is cut
// off from there and from the lift, so the arm goes back along the planned path (not down to the leaf again) to the
// waypoint from which home is planned.
TEST(ArmMotion, GoesBackAlongTheLastPlannedPathWhenNeitherTheTrailNorALiftReachesHome) {
  Rig rig;
  const JointVector mid = offset(homeJoints(), 0, 0.2);
  const JointVector away = offset(homeJoints(), 0, 0.4);
  ASSERT_TRUE(rig.motion.execute({homeJoints(), mid, away}, "to the approach pose"));
  std::vector<JointVector> down;
  ASSERT_TRUE(rig.motion.checkStraightLine(away, 0.05, -Eigen::Vector3d::UnitZ(), nullptr, &down));
  ASSERT_TRUE(rig.motion.execute(down, "approach", PathKind::kDense));
  ASSERT_TRUE(rig.motion.execute({down.rbegin(), down.rend()}, "retreat", PathKind::kDense));
  rig.planner.answer = plannedOnlyFrom({mid, homeJoints()});
  ASSERT_TRUE(rig.motion.returnHome());
  EXPECT_TRUE(rig.events.warnings().empty()) << rig.events.warnings()[0];
  EXPECT_EQ(rig.hardware.joints(), homeJoints());
  // To the approach pose, approach, retreat, the lift, down the lift, back along the planned path to mid, home.
  ASSERT_EQ(rig.hardware.kinds.size(), 7u);
  EXPECT_EQ(rig.hardware.kinds[3], PathKind::kDense);
  EXPECT_EQ(rig.hardware.kinds[4], PathKind::kDense);
  EXPECT_EQ(rig.hardware.paths[4].size(), rig.hardware.paths[3].size());  // the lift undone, nothing more
  EXPECT_LT((rig.hardware.paths[4].back() - away).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(rig.hardware.kinds[5], PathKind::kPlanned);
  EXPECT_EQ(rig.hardware.paths[5], (std::vector<JointVector>{away, mid}));
  EXPECT_TRUE(std::any_of(rig.said.begin(), rig.said.end(), [](const std::string& s) {
    return s.find("to a waypoint it plans on from") != std::string::npos;
  }));
}

// The last retreat ended where the roadmap does not reach: the tool is lifted straight up and home is planned from
// there, with no warning; a planner that cannot connect even after the lift leaves the warning.
TEST(ArmMotion, LiftsTheToolWhenHomeIsNotConnectedFromTheLastPose) {
  Rig rig;
  const JointVector away = offset(homeJoints(), 0, 0.4);
  ASSERT_TRUE(rig.hardware.executePath({homeJoints(), away}, PathKind::kPlanned));
  const double z_away = rig.motion.kinematics().forward(away).translation().z();
  // Stuck only at the pose the retreat ended in.
  rig.planner.answer = cutOffWhere([away](const JointVector& q) { return (q - away).norm() < 1e-9; });
  ASSERT_TRUE(rig.motion.returnHome());
  EXPECT_TRUE(rig.events.warnings().empty()) << rig.events.warnings()[0];
  EXPECT_EQ(rig.hardware.joints(), homeJoints());
  ASSERT_EQ(rig.hardware.kinds.size(), 3u);  // the retreat of the test, the lift, the way home
  EXPECT_EQ(rig.hardware.kinds[1], PathKind::kDense);
  EXPECT_NEAR(rig.motion.kinematics().forward(rig.hardware.paths[1].back()).translation().z() - z_away, 0.10, 1e-6);

  Rig stuck;
  ASSERT_TRUE(stuck.hardware.executePath({homeJoints(), away}, PathKind::kPlanned));
  stuck.planner.answer = cutOffWhere([](const JointVector&) { return true; });
  EXPECT_TRUE(stuck.motion.returnHome());
  ASSERT_EQ(stuck.events.warnings().size(), 1u);
  EXPECT_NE(stuck.events.warnings()[0].find("no path back home"), std::string::npos);
}

}  // namespace
/// The lowest corner of the fake arm's boxes at q (its self-collision test is a corner below its floor).
double lowestCorner(const JointVector& q) {
  std::vector<Obb> boxes;
  FakeArm().boxesInBase(q, boxes);
  double lowest = std::numeric_limits<double>::infinity();
  for (const Obb& box : boxes) {
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d s((c & 1) ? 1.0 : -1.0, (c & 2) ? 1.0 : -1.0, (c & 4) ? 1.0 : -1.0);
      lowest = std::min(lowest, (box.center + box.axes * s.cwiseProduct(box.half_extents_m)).z());
    }
  }
  return lowest;
}

TEST(ArmMotion, AtTheLeafTheLinksKeepTheProbingSelfClearance) {
  const JointVector q = homeJoints();
  for (const double below_m : {0.0004, 0.005}) {
    FakeArm arm(lowestCorner(q) - below_m);  // free, with this much to spare
    ProbeJobConfig config;
    FakePlanner planner;
    FakeChamberHardware hardware;
    JobEvents events{ProbeJobHooks{}};
    ArmMotion motion{config, arm, Eigen::Vector3d(0.0, 0.0, 0.06), planner, hardware, events};
    motion.setObstacles({});
    config.probe_self_clearance_m = 0.0;
    EXPECT_TRUE(motion.isValid(q));
    EXPECT_TRUE(motion.isValidAtLeaf(q));
    config.probe_self_clearance_m = 0.001;
    EXPECT_TRUE(motion.isValid(q)) << "the clearance is for probing poses only";
    EXPECT_EQ(motion.isValidAtLeaf(q), below_m > 0.001) << below_m * 1e3 << " mm to spare";
  }
}

}  // namespace leaf_probe
