// The whole job on a chamber's plants unlike the shipped mock-up (test/data/scenes/tall_plant_by_the_wall.yaml): a
// tall plant in a short pot by the side wall, a wide pot in the far corner at the arm's reach; and the shipped dense
// and maize scenes, where end-to-end runs found contacts and a stop in the scanning stage. The scanning stage
// must adapt to what the map shows (sweep heights from the canopy under each pass, raised where the sweep is
// blocked, plants separated from above), so every plant is scanned, segments are probed, and no executed path
// touches the true scene.
#include "leaf_probe/sim/simulated_job.h"

#include <gtest/gtest.h>

#include <cstdio>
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

// Leaves under leaves (config/scenes/layered_six_plants.yaml): the top passes alone leave about a quarter of the true
// leaves over 10 cm^2 without a probing candidate; extra views, ranked by the map the scan has not seen and the space
// no sensor saw, find most of them (issue 24: +20 points; measured +18 with the job's roadmap, docs/perception.md),
// within their budget and without a contact.
TEST(SimulatedJobExtraViews, FindTheLeavesUnderLeavesWithinTheBudget) {
  constexpr double kBudgetS = 20.0;
  auto run = [](double budget_s) {
    SimulatedJobOptions o;
    o.scene = packageDir() + "/config/scenes/layered_six_plants.yaml";
    o.out = (fs::temp_directory_path() / ("leaf_probe_extra_views_test_" + std::to_string(budget_s))).string();
    fs::remove_all(o.out);
    o.plants = 6;
    o.roadmap_nodes = kTestRoadmapNodes;
    o.report = false;
    o.job_overrides = [budget_s](ProbeJobConfig& c) {
      c.extra_views_budget_s = budget_s;
      c.max_candidates_per_segment = 2;  // the figure is the scan's; fewer tries keep the probing stage short
    };
    auto result = runSimulatedJob(o);
    fs::remove_all(o.out);
    return result;
  };
  const auto top = run(0.0);
  ASSERT_TRUE(top.ok()) << top.error();
  const auto extra = run(kBudgetS);
  ASSERT_TRUE(extra.ok()) << extra.error();
  const LeafCoverageScore& before = top->audit.leaf_coverage;
  const LeafCoverageScore& after = extra->audit.leaf_coverage;
  ASSERT_TRUE(before.scored && after.scored);
  ASSERT_EQ(before.leaves, after.leaves);
  ASSERT_GT(before.leaves, 80u);
  const double share_before = static_cast<double>(before.leaves_with_candidate) / before.leaves;
  const double share_after = static_cast<double>(after.leaves_with_candidate) / after.leaves;
  std::printf("true leaves over 10 cm^2 with a candidate: %zu -> %zu of %zu; probed segments %zu -> %zu\n",
              before.leaves_with_candidate, after.leaves_with_candidate, after.leaves, top->summary.segments_probed,
              extra->summary.segments_probed);
  EXPECT_LT(share_before, 0.85) << top->report;  // the scene hides leaves from the top passes
  EXPECT_GE(share_after - share_before, 0.15)
      << before.leaves_with_candidate << " -> " << after.leaves_with_candidate << " of " << after.leaves << "\n"
      << extra->report;
  EXPECT_GT(after.leaf_area_seen_m2, before.leaf_area_seen_m2);
  for (const PlantResult& plant : extra->summary.plants) {
    EXPECT_GT(plant.extra_views.swept, 0u) << "plant " << plant.box.id;
    EXPECT_LE(plant.extra_views.motion_s, kBudgetS + 1e-6) << "plant " << plant.box.id;
  }
  EXPECT_GE(extra->summary.segments_probed, top->summary.segments_probed) << extra->report;
  EXPECT_EQ(top->audit.colliding_paths, 0u) << top->report;
  EXPECT_EQ(extra->audit.colliding_paths, 0u) << extra->report;
}

}  // namespace
}  // namespace leaf_probe
