// The production arm (URDF collision model) behind the planner's ArmModel seam: same frames and self-collision
// as the robot model, and the grown-box self-collision test along edges is conservative against a dense sampling.
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/common/package_paths.h"

#include <gtest/gtest.h>

#include <random>

#include "leaf_probe/planning/swept_volume.h"

namespace leaf_probe {
namespace {

class CollisionModelArmTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto arm = CollisionModelArm::fromRobotConfigFile(packageDir() + "/config/robot.yaml", &robot_);
    ASSERT_TRUE(arm.ok()) << arm.error();
    arm_ = std::move(arm).value();
  }
  JointVector sample(std::mt19937& rng) const {
    JointVector q;
    for (int j = 0; j < kNumJoints; ++j) {
      q[j] = std::uniform_real_distribution<double>(robot_.sampling.lower[j], robot_.sampling.upper[j])(rng);
    }
    return q;
  }
  RobotConfig robot_;
  std::unique_ptr<CollisionModelArm> arm_;
};

TEST_F(CollisionModelArmTest, MatchesTheRobotModel) {
  std::mt19937 rng(1);
  std::vector<Obb> ours, theirs;
  ASSERT_EQ(arm_->boxes().size(), arm_->model().movingBoxes().size());
  for (int i = 0; i < 200; ++i) {
    const JointVector q = sample(rng);
    arm_->boxesInBase(q, ours);
    arm_->model().movingBoxesInBase(q, theirs);
    ASSERT_EQ(ours.size(), theirs.size());
    for (size_t b = 0; b < ours.size(); ++b) EXPECT_TRUE(ours[b].center.isApprox(theirs[b].center, 1e-12));
    EXPECT_EQ(arm_->inSelfCollision(q), arm_->model().inSelfCollision(q));
    EXPECT_EQ(arm_->inSelfCollision(ours), arm_->model().inSelfCollision(q));
    EXPECT_TRUE(arm_->referencePoints(q)[5].isApprox(arm_->model().kinematics().forward(q).translation()));
  }
  EXPECT_NE(arm_->identity().find("<robot"), std::string::npos);  // the URDF text is hashed into roadmaps
}

TEST_F(CollisionModelArmTest, ASelfClearanceKeepsLinksApartInEveryTest) {
  // A configuration just free of self-collision (the boundary, found by bisection from a free sample to a colliding
  // one): with a 3 mm clearance it is refused by every test, while configurations far from any contact are not.
  std::mt19937 rng(5);
  JointVector free_q, hit_q;
  bool found = false;
  for (int i = 0; i < 2000 && !found; ++i) {
    free_q = sample(rng);
    hit_q = sample(rng);
    found = !arm_->inSelfCollision(free_q) && arm_->inSelfCollision(hit_q);
  }
  ASSERT_TRUE(found);
  for (int i = 0; i < 60; ++i) {
    const JointVector mid = 0.5 * (free_q + hit_q);
    (arm_->inSelfCollision(mid) ? hit_q : free_q) = mid;
  }
  ASSERT_FALSE(arm_->inSelfCollision(free_q));
  const std::string identity_without = arm_->identity();
  const JointVector home = robot_.home_rad;
  arm_->setSelfClearance(0.003);
  EXPECT_NE(arm_->identity(), identity_without) << "a roadmap built without the clearance must not be reused";
  EXPECT_TRUE(arm_->inSelfCollision(free_q)) << "within 3 mm of a contact";
  std::vector<Obb> boxes;
  arm_->boxesInBase(free_q, boxes);
  EXPECT_TRUE(arm_->inSelfCollision(boxes));
  EXPECT_FALSE(arm_->describeSelfCollision(free_q).empty());
  const MotionBound bound(*arm_);
  std::vector<Obb> scratch;
  EXPECT_TRUE(arm_->inSelfCollisionNear(free_q, JointVector::Zero(), bound, scratch));
  EXPECT_FALSE(arm_->edgeSelfCollisionFree(free_q, free_q, 1, bound, scratch));
  EXPECT_FALSE(arm_->edgeSelfCollisionFreeSkipping(free_q, free_q, 1, bound, scratch));
  EXPECT_FALSE(arm_->inSelfCollision(home)) << "home stays free";
  EXPECT_TRUE(arm_->edgeSelfCollisionFree(home, home, 1, bound, scratch));
  arm_->setSelfClearance(0.0);
  EXPECT_EQ(arm_->identity(), identity_without);
  EXPECT_FALSE(arm_->inSelfCollision(free_q));
}

// A configuration just free of a fixed part (the mobile base, a chamber wall: bisection from a free sample to one
// whose first contact is with a fixed part): the fixed parts' clearance refuses it in every test, and is part of the
// identity; the links' own clearance then no longer applies to the fixed parts.
TEST_F(CollisionModelArmTest, AFixedPartsClearanceKeepsTheArmOffTheBaseAndWalls) {
  std::mt19937 rng(7);
  const auto fixedContact = [this](const JointVector& q) {
    const auto pair = arm_->model().firstCollision(q);
    if (!pair) return false;
    for (const std::string& name : {pair->first, pair->second}) {
      if (name.find("mobile_base") != std::string::npos || name.find("chamber") != std::string::npos) return true;
    }
    return false;
  };
  JointVector free_q, hit_q;
  bool found = false;
  for (int i = 0; i < 20000 && !found; ++i) {
    free_q = sample(rng);
    hit_q = sample(rng);
    found = !arm_->inSelfCollision(free_q) && fixedContact(hit_q);
  }
  ASSERT_TRUE(found);
  for (int i = 0; i < 60; ++i) {
    const JointVector mid = 0.5 * (free_q + hit_q);
    (arm_->inSelfCollision(mid) ? hit_q : free_q) = mid;
  }
  ASSERT_FALSE(arm_->inSelfCollision(free_q));
  if (!fixedContact(hit_q)) GTEST_SKIP() << "the boundary found is between two links";
  const std::string identity_without = arm_->identity();
  arm_->setFixedClearance(0.002);
  EXPECT_NE(arm_->identity(), identity_without);
  EXPECT_TRUE(arm_->inSelfCollision(free_q)) << "within 2 mm of a fixed part";
  const MotionBound bound(*arm_);
  std::vector<Obb> scratch;
  EXPECT_TRUE(arm_->inSelfCollisionNear(free_q, JointVector::Zero(), bound, scratch));
  EXPECT_FALSE(arm_->edgeSelfCollisionFree(free_q, free_q, 1, bound, scratch));
  EXPECT_FALSE(arm_->edgeSelfCollisionFreeSkipping(free_q, free_q, 1, bound, scratch));
  EXPECT_FALSE(arm_->describeSelfCollision(free_q).empty());
  EXPECT_FALSE(arm_->inSelfCollision(robot_.home_rad)) << "home stays free";
  arm_->setFixedClearance(0.0);
  EXPECT_FALSE(arm_->inSelfCollision(free_q));
}

TEST_F(CollisionModelArmTest, EdgeSelfCollisionTestIsConservative) {
  std::mt19937 rng(2);
  const SweptVolumeConfig config;
  EdgeChecker checker(*arm_, config);
  GridConfig g;
  OccupancyGrid empty{GridGeometry(g)};
  std::vector<Obb> scratch;
  int colliding_edges = 0;
  for (int i = 0; i < 400; ++i) {
    const JointVector a = sample(rng);
    JointVector dq;
    for (int j = 0; j < kNumJoints; ++j) dq[j] = std::uniform_real_distribution<double>(-0.5, 0.5)(rng);
    const JointVector b = a + dq;
    bool dense_hit = false;
    for (int s = 0; s <= 1000 && !dense_hit; ++s) dense_hit = arm_->inSelfCollision(a + dq * (s / 1000.0));
    const EdgeChecker::Verdict v = checker.checkEdge(a, b, empty, scratch);
    if (dense_hit) {
      ++colliding_edges;
      EXPECT_EQ(v, EdgeChecker::Verdict::kSelfCollision) << "edge " << i << " collides between samples";
    }
  }
  EXPECT_GT(colliding_edges, 10);  // the test exercised collisions
}

TEST_F(CollisionModelArmTest, SkippingSamplesGivesTheVerdictOfTestingEverySample) {
  // The pair gap only decides which samples are skipped; a skipped sample could not have collided. So the
  // verdict equals that of the base implementation, which tests every sample with inSelfCollisionNear().
  std::mt19937 rng(5);
  const MotionBound bound(*arm_);
  std::vector<Obb> scratch;
  int colliding = 0;
  for (int i = 0; i < 300; ++i) {
    const JointVector a = sample(rng);
    JointVector dq;
    for (int j = 0; j < kNumJoints; ++j) dq[j] = std::uniform_real_distribution<double>(-1.0, 1.0)(rng);
    const int segments = 1 + static_cast<int>(bound.maxMotion(dq) / 0.01);
    const bool skipping = arm_->edgeSelfCollisionFree(a, a + dq, segments, bound, scratch);
    const bool every = arm_->ArmModel::edgeSelfCollisionFree(a, a + dq, segments, bound, scratch);
    EXPECT_EQ(skipping, every) << "edge " << i;
    colliding += !every;
  }
  EXPECT_GT(colliding, 10);
  EXPECT_LT(colliding, 290);
}

}  // namespace
}  // namespace leaf_probe
