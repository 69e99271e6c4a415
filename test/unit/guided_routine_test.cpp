// The guided calibration routines of calibration/guided_routine.h through a CalibrationRig that drives the
// in-process simulated chamber (encoder offsets and noise, true mounts off the CAD values; a fixture layout unlike
// config/calibration_routine.yaml): the sessions solve to within the issue's figures of the truth, every pose is
// collision-checked, bad fixture files and worse calibrations are refused.
#include "leaf_probe/calibration/guided_routine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/sim/calibration_routines.h"
#include "leaf_probe/sim/chamber_rig.h"

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;

const char* kFixtureYaml = R"(
fixture:
  chessboard: {inner_cols: 9, inner_rows: 6, square_m: 0.04, origin_m: [0.90, 0.45, -0.42], normal: [-0.5, -0.2, 1.0],
               x_axis: [0.0, -1.0, 0.0]}
  plates:
    size_m: 0.24
    centres_m: [[0.75, -0.30, -0.35], [1.05, -0.30, -0.38], [0.90, -0.60, -0.36], [0.60, -0.55, -0.40]]
    normals: [[0.1, 0.0, 1.0], [0.0, 0.5, 1.0], [-0.45, 0.1, 1.0], [0.3, -0.4, 1.0]]
  tcp_point_m: [0.62, 0.20, -0.22]
routine: {handeye_poses: 15, lines_per_plate: 8, seed: 23}
)";

class GuidedRoutineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = (fs::temp_directory_path() / "leaf_probe_guided_routine_test").string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    RobotConfig robot;
    auto arm = CollisionModelArm::fromRobotConfigFile(packageDir() + "/config/robot.yaml", &robot);
    ASSERT_TRUE(arm.ok()) << arm.error();
    arm_ = (*arm).release();
    std::ifstream in(robot.urdf_path);
    std::stringstream urdf;
    urdf << in.rdbuf();
    auto cad = sensingUnitFromUrdf(urdf.str());
    ASSERT_TRUE(cad.ok()) << cad.error();
    cad_ = *cad;
    home_ = robot.home_rad;
    limits_ = robot.limits;
    auto file = loadCalibrationRoutineConfig(YAML::Load(kFixtureYaml), "test fixture");
    ASSERT_TRUE(file.ok()) << file.error();
    file_ = *file;
    // A world unlike the shipped one.
    world_.tip_in_flange_m = cad->tip_in_flange_m + Eigen::Vector3d(0.0027, -0.0019, 0.0024);
    world_.T_flange_kinect =
        cad->T_flange_kinect * poseFromXyzRpy({-0.0031, 0.0022, 0.0029}, {0.5 * kDeg, -0.4 * kDeg, 0.3 * kDeg});
    world_.T_flange_profilometer = cad->T_flange_profilometer *
                                   poseFromXyzRpy({0.0028, -0.0021, -0.0033}, {-0.3 * kDeg, 0.45 * kDeg, -0.35 * kDeg});
    world_.encoder_offset_rad << 3e-5, -4e-5, 5e-5, -3e-5, 4e-5, -6e-5;
    world_.encoder_noise_rad = 2e-5;
    world_.profilometer_start_delay_s = 0.0083;  // the shipped world: 4 ms
    world_.profilometer_jitter_s = 0.0003;
    world_.seed = 31;
  }
  static void TearDownTestSuite() {
    fs::remove_all(dir_);
    delete arm_;
  }

  /// The chamber with the fixture in it (the world's truth) and its rig.
  static std::unique_ptr<SimulatedChamber> chamber(const WorldConfig& world) {
    Scene scene;
    scene.config.name = "guided_routine_test";
    SurfaceLabel floor;
    floor.kind = SurfaceKind::kFloor;
    scene.labels.push_back(floor);
    const auto target = addFixtureToScene(scene, file_.fixture);
    auto c = SimulatedChamber::create(scene, cad_, world, KinectConfig(), ProfilometerConfig(), home_, limits_);
    EXPECT_TRUE(c.ok()) << c.error();
    if (!c.ok()) return nullptr;
    (*c)->setTarget(target);
    return std::move(*c);
  }
  GuidedRoutineContext context(CalibrationRig& rig, const CalibrationMotionCheck& check) const {
    return GuidedRoutineContext{&rig, &check, cad_, home_, nullptr};
  }

  static std::string dir_;
  static CollisionModelArm* arm_;
  static SensingUnitFrames cad_;
  static JointVector home_;
  static JointLimits limits_;
  static CalibrationRoutineFile file_;
  static WorldConfig world_;
};
std::string GuidedRoutineTest::dir_;
CollisionModelArm* GuidedRoutineTest::arm_ = nullptr;
SensingUnitFrames GuidedRoutineTest::cad_;
JointVector GuidedRoutineTest::home_;
JointLimits GuidedRoutineTest::limits_;
CalibrationRoutineFile GuidedRoutineTest::file_;
WorldConfig GuidedRoutineTest::world_;

TEST_F(GuidedRoutineTest, ProfilometerThroughTheRigWithinTheIssueFigures) {
  auto sim = chamber(world_);
  ASSERT_NE(sim, nullptr);
  ChamberRig rig(*sim);
  const CalibrationMotionCheck check(*arm_, fixtureSurfacePoints(file_.fixture, 0.01), 0.02);
  const std::string session = dir_ + "/profilometer";
  GuidedRoutineConfig routine = file_.routine;
  routine.time_offset_plates = 2;
  auto status = runGuidedProfilometer(context(rig, check), file_.fixture, routine, session);
  ASSERT_TRUE(status.ok()) << status.error();
  EXPECT_GE(rig.moves, 4 * file_.routine.lines_per_plate);
  EXPECT_EQ(rig.sweeps, 4);
  auto s = solveProfilometerSession(session);
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(s->result.planes, 4);
  EXPECT_LE(s->result.solver_iterations, 10);
  EXPECT_LE(translationError(s->result.T_flange_scanner, world_.T_flange_profilometer), 0.0003);
  EXPECT_LE(rotationErrorDeg(s->result.T_flange_scanner, world_.T_flange_profilometer), 0.1);
  // The start delay from the sweeps there and back over two plates.
  ASSERT_TRUE(s->time_offset.has_value());
  EXPECT_EQ(s->time_offset->sweeps, 4);
  EXPECT_NEAR(s->time_offset->time_offset_s, world_.profilometer_start_delay_s, 1e-4);
}

TEST_F(GuidedRoutineTest, HandEyeThroughTheRigWithinTheIssueFigures) {
  auto sim = chamber(world_);
  ASSERT_NE(sim, nullptr);
  ChamberRig rig(*sim);
  const CalibrationMotionCheck check(*arm_, fixtureSurfacePoints(file_.fixture, 0.01), 0.02);
  const std::string session = dir_ + "/handeye";
  ASSERT_TRUE(runGuidedHandEye(context(rig, check), file_.fixture, file_.routine, session).ok());
  auto s = solveHandEyeSession(session);
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(s->detected, file_.routine.handeye_poses) << (s->missed.empty() ? "" : s->missed.front());
  EXPECT_LE(translationError(s->result.T_flange_camera, world_.T_flange_kinect), 0.0005);
  EXPECT_LE(rotationErrorDeg(s->result.T_flange_camera, world_.T_flange_kinect), 0.1);
}

TEST_F(GuidedRoutineTest, TcpFromTaughtPosesWithinTheIssueFigures) {
  // Taught with the true tip on the point (the operator's eye); the controller reports true + offset + noise.
  CalibrationRoutineSetup setup;
  setup.world = world_;
  setup.cad = cad_;
  setup.start = home_;
  setup.limits = limits_;
  setup.arm = arm_;
  auto taught = teachTcpJoints(setup, *file_.fixture.tcp_point_m, 8, 41);
  ASSERT_TRUE(taught.ok()) << taught.error();
  // teachTcpJoints gives what the controller reported while teaching (true + encoder offset + noise).
  auto sim = chamber(world_);
  ASSERT_NE(sim, nullptr);
  ChamberRig rig(*sim);
  const CalibrationMotionCheck check(*arm_, fixtureSurfacePoints(file_.fixture, 0.01), 0.02);
  const std::string session = dir_ + "/tcp";
  auto status = runGuidedTcp(context(rig, check), *taught, file_.routine, session);
  ASSERT_TRUE(status.ok()) << status.error();
  auto s = solveTcpSession(session);
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_LE((s->result.tip_in_flange_m - world_.tip_in_flange_m).norm(), 0.0003);
}

TEST_F(GuidedRoutineTest, PosesInsideTheFixtureAreRejected) {
  const CalibrationMotionCheck check(*arm_, fixtureSurfacePoints(file_.fixture, 0.01), 0.02);
  EXPECT_TRUE(check.valid(home_)) << check.why(home_);
  // The flange 5 cm above the first plate's centre, pointing down: the sensing unit reaches into the plate.
  const UrKinematics kinematics;
  Isometry T = Isometry::Identity();
  T.linear() = calibrationFrameWithZ(-Eigen::Vector3d::UnitZ(), 0.0);
  T.translation() = file_.fixture.plates[0].centre_m + Eigen::Vector3d(0.0, 0.0, 0.05);
  auto solutions = kinematics.inverse(T, limits_);
  ASSERT_TRUE(solutions.ok() && !solutions->empty());
  for (const JointVector& q : *solutions) {
    EXPECT_FALSE(check.valid(q));
    EXPECT_FALSE(check.why(q).empty());
    EXPECT_FALSE(check.path(home_, q, home_).ok());
  }
  const CalibrationMotionCheck empty(*arm_, {}, 0.02);
  bool some_free = false;
  for (const JointVector& q : *solutions) some_free = some_free || empty.valid(q);
  EXPECT_TRUE(some_free) << "without the fixture the same pose is free";
}

TEST_F(GuidedRoutineTest, ABetterFileIsKeptUnlessForced) {
  const std::string path = dir_ + "/install/profilometer.yaml";
  MountCalibrationFile good;
  good.child = "profilometer_optical_frame";
  good.residual_mm = 0.02;
  good.samples = 40;
  auto first = installMountCalibration(good, "profilometer", path, false);
  ASSERT_TRUE(first.ok()) << first.error();
  EXPECT_TRUE(first->written);
  MountCalibrationFile worse = good;
  worse.residual_mm = 0.05;
  worse.T_parent_child.translation().x() = 0.123;
  auto kept = installMountCalibration(worse, "profilometer", path, false);
  ASSERT_TRUE(kept.ok());
  EXPECT_FALSE(kept->written);
  EXPECT_NE(kept->what.find("kept"), std::string::npos) << kept->what;
  auto on_disk = loadMountCalibration(path, "profilometer");
  ASSERT_TRUE(on_disk.ok()) << on_disk.error();
  EXPECT_DOUBLE_EQ(on_disk->residual_mm, 0.02);
  auto forced = installMountCalibration(worse, "profilometer", path, true);
  ASSERT_TRUE(forced.ok());
  EXPECT_TRUE(forced->written);
  on_disk = loadMountCalibration(path, "profilometer");
  ASSERT_TRUE(on_disk.ok());
  EXPECT_DOUBLE_EQ(on_disk->residual_mm, 0.05);
  TcpCalibrationFile tcp;
  tcp.residual_rms_mm = 0.1;
  ASSERT_TRUE(installTcpCalibration(tcp, dir_ + "/install/tcp.yaml", false).ok());
  tcp.residual_rms_mm = 0.05;
  auto better = installTcpCalibration(tcp, dir_ + "/install/tcp.yaml", false);
  ASSERT_TRUE(better.ok());
  EXPECT_TRUE(better->written);
}

TEST_F(GuidedRoutineTest, AMapBlocksStraightMovesAndAPlannerPathIsUsedOnlyWhenFree) {
  // A move of the base joint from home; a blocker (a live map's points) where the flange passes half way.
  const UrKinematics kinematics;
  const JointVector from = home_;
  JointVector to = home_, mid = home_;
  to[0] += 1.4;
  mid[0] += 0.7;
  const Eigen::Vector3d at = kinematics.forward(mid).translation();
  std::vector<Eigen::Vector3d> blocker;
  for (int i = -1; i <= 1; ++i) {
    for (int j = -1; j <= 1; ++j) {
      for (int k = -1; k <= 1; ++k) blocker.push_back(at + 0.02 * Eigen::Vector3d(i, j, k));
    }
  }
  CalibrationMotionCheck check(*arm_, {}, 0.02);
  auto free_move = check.path(from, to, home_);
  ASSERT_TRUE(free_move.ok()) << free_move.error();
  EXPECT_EQ(free_move->size(), 2u);  // straight in joints
  check.setMapPoints(blocker);
  EXPECT_FALSE(check.valid(mid));
  ASSERT_TRUE(check.valid(from)) << check.why(from);
  ASSERT_TRUE(check.valid(to)) << check.why(to);
  // Round it: lift the shoulder (the side that raises the flange), turn, lower.
  JointVector up = from;
  up[1] += 0.5;
  if (kinematics.forward(up).translation().z() < kinematics.forward(from).translation().z()) up[1] = from[1] - 0.5;
  JointVector over = up;
  over[0] = to[0];
  const std::vector<JointVector> around{from, up, over, to};
  int calls = 0;
  check.setPlanner([&](const JointVector& a, const JointVector& b) -> Result<std::vector<JointVector>> {
    ++calls;
    EXPECT_LT((a - from).norm(), 1e-12);
    EXPECT_LT((b - to).norm(), 1e-12);
    return around;
  });
  auto planned = check.path(from, to, home_);
  ASSERT_TRUE(planned.ok()) << planned.error();
  EXPECT_EQ(calls, 1);
  ASSERT_EQ(planned->size(), around.size());
  for (size_t i = 0; i < around.size(); ++i) EXPECT_LT(((*planned)[i] - around[i]).norm(), 1e-12);
  // A planner whose path runs through the blocker is not used.
  check.setPlanner([&](const JointVector& a, const JointVector& b) -> Result<std::vector<JointVector>> {
    return std::vector<JointVector>{a, mid, b};
  });
  auto refused = check.path(from, to, home_);
  if (refused.ok()) {
    for (const JointVector& q : *refused) EXPECT_TRUE(check.valid(q));
    EXPECT_FALSE(refused->size() == 3 && ((*refused)[1] - mid).norm() < 1e-12);
  } else {
    EXPECT_NE(refused.error().find("the planner's path collides"), std::string::npos) << refused.error();
  }
  // Clearing the map frees the straight move again.
  check.setMapPoints({});
  auto again = check.path(from, to, home_);
  ASSERT_TRUE(again.ok()) << again.error();
  EXPECT_EQ(again->size(), 2u);
}

TEST_F(GuidedRoutineTest, LineTiltsAreSpreadEvenlyOverTheRange) {
  // Random draws bunched a plate's tilts on some seeds (the range along the view direction then poorly observed);
  // the planned tilts cover [0.4, 1] x max evenly whatever the seed, only their order changes.
  for (unsigned seed : {1u, 7u, 23u}) {
    std::mt19937 rng(seed);
    std::vector<double> tilts = plateLineTiltsDeg(10, 40.0, rng);
    ASSERT_EQ(tilts.size(), 10u);
    std::sort(tilts.begin(), tilts.end());
    for (int j = 0; j < 10; ++j) EXPECT_NEAR(tilts[j], 16.0 + 24.0 * (j + 0.5) / 10.0, 1e-12);
  }
  std::mt19937 a(1), b(2);
  EXPECT_NE(plateLineTiltsDeg(10, 40.0, a), plateLineTiltsDeg(10, 40.0, b));
}

TEST_F(GuidedRoutineTest, JointsAtRestAverageTheEncoderNoise) {
  // A world with encoder noise only (no offset): one reading scatters by the noise, the 0.2 s mean by a fifth.
  WorldConfig noisy = world_;
  noisy.encoder_offset_rad.setZero();
  noisy.encoder_noise_rad = 1e-4;
  auto sim = chamber(noisy);
  ASSERT_NE(sim, nullptr);
  ChamberRig rig(*sim);
  double single = 0.0, averaged = 0.0;
  constexpr int kTrials = 200;
  for (int i = 0; i < kTrials; ++i) {
    auto one = rig.joints();
    auto mean = rig.jointsAtRest(0.2);
    ASSERT_TRUE(one.ok() && mean.ok());
    single += (*one - home_).squaredNorm();
    averaged += (*mean - home_).squaredNorm();
  }
  single = std::sqrt(single / (kTrials * kNumJoints));
  averaged = std::sqrt(averaged / (kTrials * kNumJoints));
  EXPECT_NEAR(single, 1e-4, 1e-5);
  EXPECT_NEAR(averaged, 1e-4 / 5.0, 4e-6);  // 25 readings
}

/// A profilometer stream that stalls for 0.3 s in the middle of the first `stalls` sweeps.
class StallingRig : public ChamberRig {
 public:
  StallingRig(SimulatedChamber& chamber, int stalls) : ChamberRig(chamber), stalls_(stalls) {}
  Result<RecordedSweep> sweep(const CalibrationSweepMotion& motion) override {
    auto r = ChamberRig::sweep(motion);
    if (!r || stalls_-- <= 0 || r->lines.empty()) return r;
    const double mid = 0.5 * (r->lines.front().stamp_s + r->lines.back().stamp_s);
    auto& lines = r->lines;
    lines.erase(std::remove_if(lines.begin(), lines.end(),
                               [&](const TimedProfileLine& l) { return std::abs(l.stamp_s - mid) < 0.15; }),
                lines.end());
    return r;
  }

 private:
  int stalls_;
};

TEST_F(GuidedRoutineTest, ASweepWithAStalledStreamIsTakenAgainThenRefusedClearly) {
  CalibrationFixture fixture = file_.fixture;
  GuidedRoutineConfig routine = file_.routine;
  routine.time_offset_plates = 1;
  routine.lines_per_plate = 3;
  const CalibrationMotionCheck check(*arm_, fixtureSurfacePoints(fixture, 0.01), 0.02);
  {
    auto sim = chamber(world_);
    ASSERT_NE(sim, nullptr);
    StallingRig rig(*sim, 1);  // the first sweep stalls: the pair is taken again
    auto status = runGuidedProfilometer(context(rig, check), fixture, routine, dir_ + "/stall_once");
    ASSERT_TRUE(status.ok()) << status.error();
    EXPECT_EQ(rig.sweeps, 4);
  }
  {
    auto sim = chamber(world_);
    ASSERT_NE(sim, nullptr);
    StallingRig rig(*sim, 1000);
    auto status = runGuidedProfilometer(context(rig, check), fixture, routine, dir_ + "/stall_always");
    ASSERT_FALSE(status.ok());
    EXPECT_NE(status.error().find("gap"), std::string::npos) << status.error();
    EXPECT_EQ(rig.sweeps, 6);
  }
}

TEST_F(GuidedRoutineTest, BadFixtureFilesNameWhatIsWrong) {
  auto mismatch = loadCalibrationRoutineConfig(
      YAML::Load("fixture: {plates: {centres_m: [[1, 0, 0], [1, 1, 0]], normals: [[0, 0, 1]]}}"), "f.yaml");
  ASSERT_FALSE(mismatch.ok());
  EXPECT_NE(mismatch.error().find("2 centres_m but 1 normals"), std::string::npos) << mismatch.error();
  auto parallel = loadCalibrationRoutineConfig(
      YAML::Load("fixture: {chessboard: {origin_m: [1, 0, 0], normal: [0, 0, 1], x_axis: [0, 0, 2]}}"), "f.yaml");
  ASSERT_FALSE(parallel.ok());
  EXPECT_NE(parallel.error().find("x_axis"), std::string::npos) << parallel.error();
  auto unknown = loadCalibrationRoutineConfig(YAML::Load("routine: {lines_per_plates: 3}"), "f.yaml");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("lines_per_plates"), std::string::npos) << unknown.error();
  // Too few plates and too few taught poses: the routines say what is missing before the arm moves.
  CalibrationFixture two;
  two.plates = {{Eigen::Vector3d(0.8, 0, -0.4), Eigen::Vector3d::UnitZ()},
                {Eigen::Vector3d(0.8, 0.3, -0.4), Eigen::Vector3d::UnitZ()}};
  auto sim = chamber(world_);
  ASSERT_NE(sim, nullptr);
  ChamberRig rig(*sim);
  const CalibrationMotionCheck check(*arm_, {}, 0.02);
  auto few = runGuidedProfilometer(context(rig, check), two, file_.routine, dir_ + "/few");
  ASSERT_FALSE(few.ok());
  EXPECT_NE(few.error().find("at least 3"), std::string::npos) << few.error();
  auto no_board = runGuidedHandEye(context(rig, check), two, file_.routine, dir_ + "/none");
  ASSERT_FALSE(no_board.ok());
  EXPECT_NE(no_board.error().find("chessboard"), std::string::npos) << no_board.error();
  auto taught = runGuidedTcp(context(rig, check), {home_, home_}, file_.routine, dir_ + "/tcp_few");
  ASSERT_FALSE(taught.ok());
  EXPECT_NE(taught.error().find("at least 4"), std::string::npos) << taught.error();
  EXPECT_EQ(rig.moves, 0);
}

}  // namespace
}  // namespace leaf_probe
