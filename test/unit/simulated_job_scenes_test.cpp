// The whole job on a chamber's plants unlike the shipped mock-up (test/data/scenes/tall_plant_by_the_wall.yaml): a
// tall plant in a short pot by the side wall, a wide pot in the far corner at the arm's reach; and the shipped dense
// and maize scenes, where end-to-end runs found contacts and a stop in the scanning stage. The scanning stage
// must adapt to what the map shows (sweep heights from the canopy under each pass, raised where the sweep is
// blocked, plants separated from above), so every plant is scanned, segments are probed, and no executed path
// touches the true scene.
#include "leaf_probe/sim/simulated_job.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;
constexpr int kTestRoadmapNodes = 1500;  // the simulated_job_test roadmap (cached in build/roadmaps)

struct SceneCase {
  const char* scene;
  int plants;
  bool shipped = false;  ///< config/scenes/ (else test/data/scenes/)
};

class SimulatedJobScenesTest : public ::testing::TestWithParam<SceneCase> {};

TEST_P(SimulatedJobScenesTest, ScansEveryPlantAndProbesWithoutContact) {
  const SceneCase c = GetParam();
  const std::string out = (fs::temp_directory_path() / ("leaf_probe_scenes_test_" + std::string(c.scene))).string();
  fs::remove_all(out);
  SimulatedJobOptions o;
  o.scene = packageDir() + (c.shipped ? "/config/scenes/" : "/test/data/scenes/") + c.scene + ".yaml";
  o.out = out;
  o.plants = c.plants;
  o.roadmap_nodes = kTestRoadmapNodes;
  o.report = false;
  const auto result = runSimulatedJob(o);
  ASSERT_TRUE(result.ok()) << result.error();
  const SimulatedJobResult& r = *result;
  ASSERT_EQ(r.summary.plants.size(), static_cast<size_t>(c.plants)) << r.report;
  for (const PlantResult& plant : r.summary.plants) {
    EXPECT_GT(plant.scan_points, 5000u) << "plant " << plant.box.id << " was barely scanned\n" << r.report;
  }
  EXPECT_GT(r.summary.segments_probed, 0u) << r.report;
  EXPECT_GE(3 * r.summary.segments_probed, r.summary.segments) << "fewer than a third of the segments probed\n"
                                                               << r.report;
  EXPECT_GT(r.audit.paths, 0u);
  EXPECT_EQ(r.audit.colliding_paths, 0u) << r.report;
  fs::remove_all(out);
}

INSTANTIATE_TEST_SUITE_P(UnlikeTheMockup, SimulatedJobScenesTest,
                         // dense_six_plants: canopies touching (a neighbour's leaf over a plant's crop was free
                         // space); maize_twisted: a pass ending at the arm's reach, approaches under the top leaves
                         // and past the mobile base's edge (docs/probing.md, session 16).
                         ::testing::Values(SceneCase{"tall_plant_by_the_wall", 2},
                                           SceneCase{"dense_six_plants", 6, true}, SceneCase{"maize_twisted", 3, true}),
                         [](const ::testing::TestParamInfo<SceneCase>& info) { return std::string(info.param.scene); });

}  // namespace
}  // namespace leaf_probe
