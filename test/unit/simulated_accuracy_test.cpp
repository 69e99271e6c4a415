// The accuracy routine in process against the simulated chamber (small roadmap): one slanted orientation, scored
// against the world's truth, within the project's bound; an out-of-reach block is reported per orientation.
// Folders carry the process id: helpers of other worktrees run their tests in the same /tmp at the same time.
#include "leaf_probe/sim/simulated_accuracy.h"

#include <gtest/gtest.h>

#include "leaf_probe/sim/ray_caster.h"

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <unistd.h>

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;
constexpr int kTestRoadmapNodes = 1500;  // as simulated_job_test: builds in seconds, still connects
// The project's figures in simulation (DESIGN.md section 7): mean <= 0.5 mm and <= 0.3 deg at every orientation.
constexpr double kMaxPositionErrorMm = 0.5;
constexpr double kMaxAngleErrorDeg = 0.3;

std::string readText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(AccuracyBlock, ThePlacedBlocksFaceIsTheTruthTheRunnerScoresWith) {
  // sim_world places blocks with placeFace + accuracyBlock and answers with blockFaceTruth (ros/sim_world.h): the
  // answered face is the face the rendered block shows, at every orientation.
  AccuracyTestConfig config;
  AccuracyPlacementConfig placement;
  std::mt19937 rng(placement.seed);
  for (const AccuracyOrientation& o :
       {AccuracyOrientation{'x', 0.0}, AccuracyOrientation{'y', 30.0}, AccuracyOrientation{'x', -60.0}}) {
    SCOPED_TRACE(o.name());
    const Isometry T_face = placeFace(nominalFacePose(config, o), placement, rng);
    EXPECT_GT((T_face.translation() - config.face_centre_m).norm(), 1e-5) << "the operator's error is applied";
    const BlockConfig block = accuracyBlock(config, T_face, "calibration_block");
    const FaceTruth truth = blockFaceTruth(block);
    EXPECT_LT((truth.centroid_m - T_face.translation()).norm(), 1e-9);
    EXPECT_GT(truth.normal.dot(T_face.linear().col(2)), 1.0 - 1e-12);
    SceneConfig scene_config;
    scene_config.blocks = {block};
    auto scene = buildScene(scene_config);
    ASSERT_TRUE(scene.ok()) << scene.error();
    auto caster = RayCaster::create(scene->mesh);
    ASSERT_TRUE(caster.ok()) << caster.error();
    // A ray down the true normal onto the true centroid meets the block's face there, square on.
    const Eigen::Vector3d from = truth.centroid_m + 0.1 * truth.normal;
    const RayHit hit = (*caster)->intersect(from.cast<float>(), (-truth.normal).cast<float>());
    ASSERT_TRUE(hit.hit);
    EXPECT_NEAR(hit.distance_m, 0.1, 1e-5);
    EXPECT_GT(hit.normal.cast<double>().dot(truth.normal), 1.0 - 1e-6);
  }
}

TEST(SimulatedAccuracy, OneSlantedOrientationWithinTheBound) {
  const std::string out =
      (fs::temp_directory_path() / ("leaf_probe_simulated_accuracy_test_" + std::to_string(::getpid()))).string();
  fs::remove_all(out);
  SimulatedAccuracyOptions options;
  options.out = out;
  options.roadmap_nodes = kTestRoadmapNodes;
  options.repeats = 1;
  options.orientations = {{'x', 30.0}};
  auto result = runSimulatedAccuracy(options);
  ASSERT_TRUE(result.ok()) << result.error();
  ASSERT_EQ(result->report.orientations.size(), 1u);
  const OrientationResult& o = result->report.orientations.front();
  ASSERT_EQ(o.trials.size(), 1u);
  ASSERT_TRUE(o.trials[0].ok()) << o.trials[0].error;
  ASSERT_TRUE(o.trials[0].errors.has_value());
  EXPECT_LE(o.position_mm.mean, kMaxPositionErrorMm);
  EXPECT_LE(o.angle_deg.mean, kMaxAngleErrorDeg);
  // The face found is the 90 mm square.
  EXPECT_NEAR(o.trials[0].face.size_m.x(), 0.09, 0.002);
  EXPECT_NEAR(o.trials[0].face.size_m.y(), 0.09, 0.002);
  const std::string json = readText(out + "/accuracy.json");
  EXPECT_NE(json.find("\"axis\": \"x\", \"angle_deg\": 30, \"repeats\": 1"), std::string::npos) << json;
  EXPECT_NE(json.find("\"overall\": {\"position_error_mm\""), std::string::npos);
  fs::remove_all(out);
}

TEST(SimulatedAccuracy, AnUnreachableBlockIsReportedPerOrientation) {
  // A copy of the configuration with the block far outside the arm's reach (the roadmap file stays the shared one).
  const fs::path dir = fs::temp_directory_path() / ("leaf_probe_simulated_accuracy_far_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::copy(configDir(), dir / "config", fs::copy_options::recursive);
  const std::string accuracy =
      std::regex_replace(readText((dir / "config/accuracy.yaml").string()), std::regex("face_centre_m: \\[[^\\]]*\\]"),
                         "face_centre_m: [1.30, 0.0, 0.9]");
  std::ofstream((dir / "config/accuracy.yaml").string()) << accuracy;
  const std::string planner =
      std::regex_replace(readText((dir / "config/planner.yaml").string()), std::regex("roadmap_file: \\.\\./"),
                         "roadmap_file: " + configDir() + "/../");
  std::ofstream((dir / "config/planner.yaml").string()) << planner;
  SimulatedAccuracyOptions options;
  options.config_dir = (dir / "config").string();
  options.out = (dir / "out").string();
  options.roadmap_nodes = kTestRoadmapNodes;
  options.repeats = 1;
  options.orientations = {{'x', 0.0}, {'y', 60.0}};
  auto result = runSimulatedAccuracy(options);
  ASSERT_TRUE(result.ok()) << result.error();
  ASSERT_EQ(result->report.orientations.size(), 2u);
  for (const OrientationResult& o : result->report.orientations) {
    EXPECT_EQ(o.probed, 0u);
    EXPECT_FALSE(o.error.empty()) << o.orientation.name();
  }
  EXPECT_NE(result->table.find("not probed"), std::string::npos) << result->table;
  EXPECT_NE(readText(options.out + "/accuracy.json").find("\"mean\": null"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace leaf_probe
