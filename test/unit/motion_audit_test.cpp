// MotionAuditor on synthetic scenes of known geometry: flat plates placed relative to the arm's true tool, so which
// motion touches what, and how far the probe is from its stand-off, is known by construction.
#include "leaf_probe/sim/motion_audit.h"

#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <sstream>

#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/robot/robot_config.h"

namespace leaf_probe {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string readText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

/// A square plate of `half_m` around `centre`, spanned by the unit vectors u and v, with one label.
void addPlate(Scene& scene, const Eigen::Vector3d& centre, const Eigen::Vector3d& u, const Eigen::Vector3d& v,
              double half_m, SurfaceKind kind, const std::string& name) {
  const LabelId label = static_cast<LabelId>(scene.labels.size());
  scene.labels.push_back(
      SurfaceLabel{kind, kind == SurfaceKind::kLeaf ? 0 : -1, kind == SurfaceKind::kLeaf ? 0 : -1, name});
  constexpr int kRows = 9;
  std::vector<Eigen::Vector3f> grid;
  for (int r = 0; r < kRows; ++r) {
    for (int c = 0; c < kRows; ++c) {
      const double a = -half_m + 2.0 * half_m * r / (kRows - 1), b = -half_m + 2.0 * half_m * c / (kRows - 1);
      grid.push_back((centre + a * u + b * v).cast<float>());
    }
  }
  scene.mesh.addGrid(grid, kRows, kRows, label);
}

class MotionAuditTest : public testing::Test {
 protected:
  void SetUp() override {
    auto robot = loadRobotConfigFile(configDir() + "/robot.yaml");
    ASSERT_TRUE(robot.ok()) << robot.error();
    home_ = robot->home_rad;
    world_.tip_in_flange_m = Eigen::Vector3d(0.0884, 0.0249, 0.2513);
    auto arm = trueArmModel(readText(robot->urdf_path), world_, robot->limits);
    ASSERT_TRUE(arm.ok()) << arm.error();
    arm_ = std::move(*arm);
    const Isometry T = arm_->framesInBase(home_)[kNumFrames - 1];
    tip_ = T * world_.tip_in_flange_m;
    axis_ = T.linear().col(2);
    ASSERT_FALSE(arm_->inSelfCollision(home_));
  }

  /// The auditor over `scene` (kept alive by the fixture).
  MotionAuditor& auditorFor(Scene& scene) {
    // The scoring truth needs a leaf: a small one far from every motion below.
    addPlate(scene, tip_ + Eigen::Vector3d(0.0, 0.6, -0.6), Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.02,
             SurfaceKind::kLeaf, "plant9/leaf9");
    auto surfaces = TrueSurfaces::create(scene, config_.surface_spacing_m);
    EXPECT_TRUE(surfaces.ok()) << surfaces.error();
    surfaces_ = std::move(*surfaces);
    auto leaves = GroundTruth::create(scene);
    EXPECT_TRUE(leaves.ok()) << leaves.error();
    leaves_ = std::move(*leaves);
    auditor_ = std::make_unique<MotionAuditor>(config_, *arm_, *surfaces_, *leaves_, world_);
    return *auditor_;
  }

  /// Joints that move the true tool by `offset` (base frame) from home, same orientation.
  JointVector shifted(const Eigen::Vector3d& offset) const {
    Isometry T = arm_->framesInBase(home_)[kNumFrames - 1];
    T.pretranslate(offset);
    auto solutions = UrKinematics().inverse(T, arm_->limits());
    EXPECT_TRUE(solutions.ok());
    return *nearestSolution(*solutions, home_);
  }

  MotionAuditorConfig config_;
  WorldConfig world_;
  JointVector home_;
  std::unique_ptr<CollisionModelArm> arm_;
  Eigen::Vector3d tip_, axis_;
  std::unique_ptr<TrueSurfaces> surfaces_;
  std::unique_ptr<GroundTruth> leaves_;
  std::unique_ptr<MotionAuditor> auditor_;
};

TEST_F(MotionAuditTest, FreeMotionsAreCountedAndSplitAtStandstill) {
  Scene scene;
  addPlate(scene, tip_ + Eigen::Vector3d(0.0, 0.0, -0.3), Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.1,
           SurfaceKind::kFloor, "floor_test");
  MotionAuditor& auditor = auditorFor(scene);
  // Wrist 3 turns 0.5 rad and back, with a 0.5 s rest between, at 125 Hz.
  double t = 0.0;
  auto move = [&](double from, double to, double duration_s) {
    const int n = static_cast<int>(duration_s * 125.0);
    for (int i = 0; i <= n; ++i, t += 0.008) {
      JointVector q = home_;
      q(5) += from + (to - from) * i / n;
      auditor.addSample(t, q);
    }
  };
  move(0.0, 0.0, 0.2);
  move(0.0, 0.5, 1.0);
  move(0.5, 0.5, 0.5);
  move(0.5, 0.0, 1.0);
  move(0.0, 0.0, 0.5);
  const MotionAuditReport& r = auditor.report();
  EXPECT_EQ(r.motions, 2u);
  EXPECT_EQ(r.colliding_motions, 0u);
  EXPECT_EQ(r.contact_samples, 0u);
  EXPECT_TRUE(r.contacts.empty());
  EXPECT_LE(r.max_step_m, config_.max_step_m + 1e-12);
  EXPECT_GE(r.samples, 250u);
  auditor.resetCounts();
  EXPECT_EQ(auditor.report().motions, 0u);
  // Counting anew: the audited span starts at the first sample after the reset.
  move(0.0, 0.3, 0.5);
  EXPECT_EQ(auditor.report().motions, 1u);
  EXPECT_NEAR(auditor.report().last_s - auditor.report().first_s, 62 * 0.008, 1e-9);  // 62 steps of 8 ms
}

TEST_F(MotionAuditTest, ContactBetweenTwoSparseSamplesIsFoundAndNamed) {
  // A vertical plate 5 cm in front of the tip (x), spanning the tip's height; the tool moves 20 cm through it with
  // only its two end samples, both clear of the plate.
  Scene scene;
  addPlate(scene, tip_ + Eigen::Vector3d(0.05, 0.0, 0.0), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ(), 0.08,
           SurfaceKind::kWall, "plate_test");
  MotionAuditor& auditor = auditorFor(scene);
  const JointVector end = shifted(Eigen::Vector3d(0.20, 0.0, 0.0));
  ASSERT_TRUE(surfaces_->describeContact(*arm_, home_).empty());
  ASSERT_TRUE(surfaces_->describeContact(*arm_, end).empty()) << surfaces_->describeContact(*arm_, end);
  auditor.addSample(0.0, home_);
  auditor.addSample(0.5, end);
  auditor.addSample(1.0, end);
  const MotionAuditReport& r = auditor.report();
  EXPECT_EQ(r.true_samples, 3u);
  EXPECT_EQ(r.motions, 1u);
  EXPECT_GE(r.samples, static_cast<size_t>(0.2 / config_.max_step_m));
  EXPECT_EQ(r.colliding_motions, 1u);
  EXPECT_GT(r.contact_samples, 0u);
  ASSERT_EQ(r.contacts.size(), 1u);
  EXPECT_NE(r.contacts[0].detail.find("touches plate_test"), std::string::npos) << r.contacts[0].detail;
  EXPECT_EQ(r.contacts[0].motion, 1u);
  EXPECT_DOUBLE_EQ(r.max_gap_s, 0.5);
}

TEST_F(MotionAuditTest, ScoresTheTrueToolAgainstTheTrueLeaf) {
  // A flat leaf across the probe axis, 2 mm further than the stand-off from the true tip.
  ProbeSpec spec;
  spec.approach_angle_deg = 90.0;
  spec.standoff_m = 0.006;
  const Eigen::Vector3d target = tip_ + (spec.standoff_m + 0.002) * axis_;
  Scene scene;
  const Eigen::Vector3d u = axis_.unitOrthogonal(), v = axis_.cross(u);
  addPlate(scene, target, u, v, 0.03, SurfaceKind::kLeaf, "plant0/leaf0");
  MotionAuditor& auditor = auditorFor(scene);
  auditor.addSample(10.0, home_);
  auditor.addSample(11.0, home_);
  auto score = auditor.scoreProbe(10.5, target, spec);
  ASSERT_TRUE(score.ok()) << score.error();
  EXPECT_NEAR(score->position_error_m, 0.002, 1e-5);
  EXPECT_NEAR(score->angle_error_deg, 0.0, 0.05);
  // 60 degrees to the leaf: the axis stands 30 degrees off the normal, the tool is square to it.
  spec.approach_angle_deg = 60.0;
  score = auditor.scoreProbe(10.5, target, spec);
  ASSERT_TRUE(score.ok()) << score.error();
  EXPECT_NEAR(score->angle_error_deg, 30.0, 0.05);
  // Outside the kept samples, or off the leaf: an error, not a figure.
  EXPECT_FALSE(auditor.scoreProbe(9.0, target, spec).ok());
  EXPECT_FALSE(auditor.scoreProbe(20.0, target, spec).ok());
  EXPECT_FALSE(auditor.scoreProbe(10.5, target + 0.2 * u, spec).ok());
  // A tool 1 mm nearer at the instant asked for: the error follows the true joints of that instant.
  auditor.addSample(12.0, shifted(0.001 * axis_));
  auditor.addSample(13.0, shifted(0.001 * axis_));
  spec.approach_angle_deg = 90.0;
  score = auditor.scoreProbe(12.5, target, spec);
  ASSERT_TRUE(score.ok()) << score.error();
  EXPECT_NEAR(score->position_error_m, 0.001, 2e-5);
}

TEST(MotionAuditorConfigTest, UnknownKeysAreErrors) {
  EXPECT_FALSE(loadMotionAuditorConfig(YAML::Load("{max_step_mm: 3}"), "x.yaml").ok());
  auto c = loadMotionAuditorConfig(YAML::Load("{max_step_m: 0.002, standstill_s: 0.2}"), "x.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_DOUBLE_EQ(c->max_step_m, 0.002);
  EXPECT_DOUBLE_EQ(c->standstill_s, 0.2);
}

}  // namespace
}  // namespace leaf_probe
