#include "leaf_probe/probing/probe_pose_search.h"
#include "leaf_probe/common/package_paths.h"

#include <gtest/gtest.h>

#include <random>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/robot/robot_config.h"

namespace leaf_probe {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

class ProbePoseSearchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto robot = loadRobotConfigFile(packageDir() + "/config/robot.yaml");
    ASSERT_TRUE(robot.ok()) << robot.error();
    limits_ = robot->limits;
    home_ = robot->home_rad;
  }
  Eigen::Vector3d tipOf(const JointVector& q) const { return kinematics_.forward(q) * config_.tip_in_flange_m; }
  Eigen::Vector3d axisOf(const JointVector& q) const { return kinematics_.forward(q).linear().col(2); }

  UrKinematics kinematics_;
  JointLimits limits_;
  JointVector home_;
  ProbePoseSearchConfig config_;
  const ProbePoseSearch::ValidityCheck always_valid_ = [](const JointVector&) { return true; };
};

TEST_F(ProbePoseSearchTest, PerpendicularProbePlacesTheTipAtTheStandOffAlongTheNormal) {
  ProbePoseSearch search(kinematics_, limits_, config_);
  const Eigen::Vector3d target(0.85, -0.15, -0.12);
  const Eigen::Vector3d normal = Eigen::Vector3d(0.2, -0.1, 1.0).normalized();
  ProbeSpec raman;  // 90 deg, 6 mm
  ProbePoseSearchStats stats;
  auto pose = search.find(target, normal, raman, home_, always_valid_, &stats);
  ASSERT_TRUE(pose.ok()) << pose.error();
  EXPECT_EQ(stats.poses_tried, 36);  // 10 deg steps about the probe axis
  EXPECT_LT((tipOf(pose->q_probe) - (target + raman.standoff_m * normal)).norm(), 1e-9);
  EXPECT_NEAR(axisOf(pose->q_probe).dot(-normal), 1.0, 1e-12);
  // The approach configuration backs the tip off along the normal, on the same IK branch.
  EXPECT_LT((tipOf(pose->q_approach) - (target + (raman.standoff_m + config_.approach_distance_m) * normal)).norm(),
            1e-9);
  EXPECT_LT((pose->q_approach - pose->q_probe).cwiseAbs().maxCoeff(), 1.0);
  // The approach path runs from the approach pose to the probing pose along the normal, 5 mm a step.
  ASSERT_EQ(pose->approach_path.size(), 21u);
  EXPECT_EQ(pose->approach_path.front(), pose->q_approach);
  EXPECT_EQ(pose->approach_path.back(), pose->q_probe);
  for (size_t i = 0; i < pose->approach_path.size(); ++i) {
    const Eigen::Vector3d offset = tipOf(pose->approach_path[i]) - target;
    EXPECT_NEAR(offset.cross(normal).norm(), 0.0, 1e-9);  // on the probe axis
    EXPECT_NEAR(offset.dot(normal), raman.standoff_m + config_.approach_distance_m * (20.0 - i) / 20.0, 1e-9);
  }
  EXPECT_TRUE(limits_.contains(pose->q_probe));
}

TEST_F(ProbePoseSearchTest, ALongerApproachContinuesTheStraightLineUpTheProbeAxis) {
  ProbePoseSearch search(kinematics_, limits_, config_);
  const Eigen::Vector3d target(0.85, -0.15, -0.12);
  const Eigen::Vector3d normal = Eigen::Vector3d(0.2, -0.1, 1.0).normalized();
  ProbeSpec raman;
  auto pose = search.find(target, normal, raman, home_, always_valid_);
  ASSERT_TRUE(pose.ok()) << pose.error();
  auto longer = search.extendApproach(*pose, 0.10, always_valid_);
  ASSERT_TRUE(longer.has_value());
  // 20 more steps of 5 mm above the old approach pose; the probing pose and the old line are kept.
  ASSERT_EQ(longer->approach_path.size(), pose->approach_path.size() + 20u);
  EXPECT_EQ(longer->q_probe, pose->q_probe);
  EXPECT_EQ(longer->approach_path.back(), pose->q_probe);
  EXPECT_EQ(longer->q_approach, longer->approach_path.front());
  const double total_m = raman.standoff_m + config_.approach_distance_m + 0.10;
  EXPECT_LT((tipOf(longer->q_approach) - (target + total_m * normal)).norm(), 1e-9);
  for (size_t i = 1; i < longer->approach_path.size(); ++i) {
    const Eigen::Vector3d offset = tipOf(longer->approach_path[i]) - target;
    EXPECT_NEAR(offset.cross(normal).norm(), 0.0, 1e-9);  // on the probe axis
    EXPECT_LT((longer->approach_path[i] - longer->approach_path[i - 1]).cwiseAbs().maxCoeff(), 0.2) << "one IK branch";
  }
  // A step above the old approach pose that collides: no longer approach.
  const double blocked_above_m = raman.standoff_m + config_.approach_distance_m + 0.05;
  const ProbePoseSearch::ValidityCheck blocked = [&](const JointVector& q) {
    return (tipOf(q) - target).dot(normal) < blocked_above_m;
  };
  EXPECT_FALSE(search.extendApproach(*pose, 0.10, blocked).has_value());
  EXPECT_TRUE(search.extendApproach(*pose, 0.04, blocked).has_value());
}

TEST_F(ProbePoseSearchTest, SeparatedResultsAreDistinctChoicesOfTheSameTarget) {
  ProbePoseSearch search(kinematics_, limits_, config_);
  const Eigen::Vector3d target(0.8, 0.15, -0.1), normal = Eigen::Vector3d::UnitZ();
  constexpr double kSeparationRad = 0.3;
  auto close = search.findRanked(target, normal, ProbeSpec{}, home_, always_valid_, 5);
  auto apart = search.findRanked(target, normal, ProbeSpec{}, home_, always_valid_, 5, nullptr, false, kSeparationRad);
  ASSERT_TRUE(close.ok() && apart.ok());
  ASSERT_EQ(apart->size(), 5u);
  // The best is the same; without separation the next ones are its 10 deg neighbours about the probe axis.
  EXPECT_EQ(apart->front().q_probe, close->front().q_probe);
  EXPECT_LE(((*close)[1].q_probe - (*close)[0].q_probe).cwiseAbs().maxCoeff(), kSeparationRad);
  for (size_t a = 0; a < apart->size(); ++a) {
    EXPECT_LT((tipOf((*apart)[a].q_probe) - (target + ProbeSpec{}.standoff_m * normal)).norm(), 1e-9);
    for (size_t b = 0; b < a; ++b) {
      EXPECT_GT(((*apart)[a].q_probe - (*apart)[b].q_probe).cwiseAbs().maxCoeff(), kSeparationRad) << a << " " << b;
    }
  }
}

TEST_F(ProbePoseSearchTest, ChoosesTheLeastTravelWithinTheWristBand) {
  ProbePoseSearch search(kinematics_, limits_, config_);
  const Eigen::Vector3d target(0.8, 0.15, -0.1), normal = Eigen::Vector3d::UnitZ();
  auto best = search.find(target, normal, ProbeSpec{}, home_, always_valid_);
  ASSERT_TRUE(best.ok()) << best.error();
  // Brute force over every candidate and IK solution: nothing in the wrist band makes the DH frame origins
  // travel less (up to the small wrist tie-break).
  auto travel = [&](const JointVector& q) {
    const auto a = kinematics_.frameOrigins(q), b = kinematics_.frameOrigins(home_);
    double d = 0.0;
    for (int f = 0; f < kNumFrames; ++f) d += (a[f] - b[f]).norm();
    return d;
  };
  double min_travel = 1e9;
  for (const ProbePose& p : search.candidatePoses(target, normal, ProbeSpec{})) {
    auto solutions = kinematics_.inverse(p.T_base_flange, limits_);
    if (!solutions) continue;
    for (const auto& q : *solutions) {
      if (std::abs(q[5] - home_[5]) <= config_.max_wrist_rotation_rad) min_travel = std::min(min_travel, travel(q));
    }
  }
  EXPECT_LE(travel(best->q_probe), min_travel + 0.01 * M_PI);
  EXPECT_LE(std::abs(best->q_probe[5] - home_[5]), config_.max_wrist_rotation_rad);

  // Forbid that solution's wrist angle: the search must move on to another one, still exact.
  const double banned_q6 = best->q_probe[5];
  auto check = [&](const JointVector& q) { return std::abs(q[5] - banned_q6) > 0.05; };
  auto second = search.find(target, normal, ProbeSpec{}, home_, check);
  ASSERT_TRUE(second.ok()) << second.error();
  EXPECT_GT(std::abs(second->q_probe[5] - banned_q6), 0.05);
  EXPECT_LT((tipOf(second->q_probe) - (target + 0.006 * normal)).norm(), 1e-9);

  // A narrow wrist band is honoured.
  ProbePoseSearchConfig narrow = config_;
  narrow.max_wrist_rotation_rad = 0.2;
  auto banded = ProbePoseSearch(kinematics_, limits_, narrow).find(target, normal, ProbeSpec{}, home_, always_valid_);
  ASSERT_TRUE(banded.ok()) << banded.error();
  EXPECT_LE(std::abs(banded->q_probe[5] - home_[5]), 0.2);
}

TEST_F(ProbePoseSearchTest, ObliqueProbeKeepsItsApproachAngleToTheLeafPlane) {
  ProbePoseSearch search(kinematics_, limits_, config_);
  ProbeSpec clip;
  clip.approach_angle_deg = 60.0;
  clip.standoff_m = 0.008;
  const Eigen::Vector3d target(0.85, 0.45, -0.1), normal = Eigen::Vector3d(0.0, 0.3, 1.0).normalized();
  ProbePoseSearchStats stats;
  auto pose = search.find(target, normal, clip, home_, always_valid_, &stats);
  ASSERT_TRUE(pose.ok()) << pose.error();
  EXPECT_EQ(stats.poses_tried, 36 * 12);  // 10 deg rotations x 30 deg lean directions
  const Eigen::Vector3d axis = axisOf(pose->q_probe);
  // Angle between the axis and the leaf plane = 90 deg - angle between the axis and the normal.
  EXPECT_NEAR(std::asin(std::abs(axis.dot(normal))), 60.0 * kDegToRad, 1e-9);
  // The tip sits on the probe axis, stand-off away from the leaf point.
  EXPECT_LT((tipOf(pose->q_probe) + clip.standoff_m * axis - target).norm(), 1e-9);
}

TEST_F(ProbePoseSearchTest, SaysWhyThereIsNoPose) {
  ProbePoseSearch search(kinematics_, limits_, config_);
  auto far = search.find({3.0, 0.0, 0.0}, Eigen::Vector3d::UnitZ(), ProbeSpec{}, home_, always_valid_);
  ASSERT_FALSE(far.ok());
  EXPECT_NE(far.error().find("unreachable"), std::string::npos) << far.error();

  auto blocked = search.find({0.85, 0.0, -0.1}, Eigen::Vector3d::UnitZ(), ProbeSpec{}, home_,
                             [](const JointVector&) { return false; });
  ASSERT_FALSE(blocked.ok());
  EXPECT_NE(blocked.error().find("in collision"), std::string::npos) << blocked.error();

  EXPECT_FALSE(
      search.find({0.85, 0.0, std::nan("")}, Eigen::Vector3d::UnitZ(), ProbeSpec{}, home_, always_valid_).ok());
  EXPECT_FALSE(search.find({0.85, 0.0, -0.1}, Eigen::Vector3d::Zero(), ProbeSpec{}, home_, always_valid_).ok());
}

TEST_F(ProbePoseSearchTest, ApproachMustBeCollisionFreeAllTheWay) {
  ProbePoseSearch search(kinematics_, limits_, config_);
  const Eigen::Vector3d target(0.85, -0.15, -0.1), normal = Eigen::Vector3d::UnitZ();
  // An obstacle 5 cm above the leaf: probing poses themselves are fine, but every approach passes the tip
  // through it, so there is no pose.
  auto check = [&](const JointVector& q) {
    const double tip_height = tipOf(q).z() - target.z();
    return tip_height < 0.04 || tip_height > 0.06;
  };
  auto pose = search.find(target, normal, ProbeSpec{}, home_, check);
  ASSERT_FALSE(pose.ok());
  EXPECT_NE(pose.error().find("approach"), std::string::npos) << pose.error();
}

TEST_F(ProbePoseSearchTest, AShapeFoundCollidingIsTestedOnce) {
  // The 2 pi variants of one arm shape collide alike: an unreachable target tests each shape once, not each of its
  // up to 32 variants, and still reports every solution as tried.
  ProbePoseSearch search(kinematics_, limits_, config_);
  const Eigen::Vector3d target(0.85, 0.0, -0.1), normal = Eigen::Vector3d::UnitZ();
  std::vector<JointVector> tested;
  auto blocked = [&](const JointVector& q) {
    tested.push_back(q);
    return false;
  };
  ProbePoseSearchStats stats;
  auto none = search.findRanked(target, normal, ProbeSpec{}, home_, blocked, 1, &stats);
  ASSERT_FALSE(none.ok());
  const size_t invalid = static_cast<size_t>(stats.invalid_solutions);
  ASSERT_GT(invalid, 1000u) << "the joint limits give many variants per shape";
  EXPECT_LT(tested.size() * 4, invalid) << "variants were tested again";
  // No two tests were of one shape.
  for (size_t a = 0; a < tested.size(); ++a) {
    for (size_t b = a + 1; b < tested.size(); ++b) {
      JointVector d = tested[a] - tested[b];
      for (int j = 0; j < kNumJoints; ++j) d[j] = std::remainder(d[j], 2.0 * M_PI);
      ASSERT_GT(d.cwiseAbs().maxCoeff(), 1e-6) << "shape tested twice: " << a << " and " << b;
    }
  }
  EXPECT_NE(none.error().find("all " + std::to_string(stats.invalid_solutions) + " IK solutions"), std::string::npos)
      << none.error();
}

TEST(ProbeSpecs, ShippedFileLoadsAndBadValuesAreNamed) {
  const std::string file = packageDir() + "/config/probes.yaml";
  auto yaml = loadYamlFile(file);
  ASSERT_TRUE(yaml.ok()) << yaml.error();
  auto specs = loadProbeSpecs(*yaml, file);
  ASSERT_TRUE(specs.ok()) << specs.error();
  EXPECT_DOUBLE_EQ(specs->at("mini_pam_clip").approach_angle_deg, 60.0);
  EXPECT_DOUBLE_EQ(specs->at("raman_15mm").standoff_m, 0.015);

  auto bad = loadProbeSpecs(YAML::Load("probes: {x: {standoff_m: 0.5, stand_off: 1}}"), "p.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("probes.x.standoff_m"), std::string::npos) << bad.error();
  EXPECT_NE(bad.error().find("unknown key 'probes.x.stand_off'"), std::string::npos) << bad.error();
  EXPECT_FALSE(loadProbeSpecs(YAML::Load("probes: {}"), "p.yaml").ok());
}

TEST_F(ProbePoseSearchTest, MotionTimeWeightNeverPicksASlowerMoveFromTheReference) {
  // The weighted ranking minimises cost + w * time: its winner cannot need more joint motion time than the
  // unweighted winner (else the unweighted one would have cost less in the weighted sum too).
  ProbePoseSearchConfig weighted = config_;
  weighted.motion_time_weight_m_per_s = 2.0;
  ProbePoseSearch plain(kinematics_, limits_, config_), timed(kinematics_, limits_, weighted);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> x(0.7, 1.0), y(-0.5, 0.5), z(-0.2, 0.0), tilt(-0.4, 0.4);
  ProbeSpec raman;
  int faster = 0, compared = 0;
  for (int i = 0; i < 30; ++i) {
    const Eigen::Vector3d target(x(rng), y(rng), z(rng));
    const Eigen::Vector3d normal = Eigen::Vector3d(tilt(rng), tilt(rng), 1.0).normalized();
    auto a = plain.find(target, normal, raman, home_, always_valid_);
    auto b = timed.find(target, normal, raman, home_, always_valid_);
    if (!a.ok() || !b.ok()) continue;
    ++compared;
    const double ta = moveTime(home_, a->q_probe, weighted.motion), tb = moveTime(home_, b->q_probe, weighted.motion);
    EXPECT_LE(tb, ta + 1e-9) << "target " << i;
    faster += tb < ta - 1e-6;
  }
  EXPECT_GT(compared, 20);
  EXPECT_GT(faster, 0);  // the weight changed some choices
}

}  // namespace
}  // namespace leaf_probe
