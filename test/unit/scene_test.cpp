#include "leaf_probe/sim/scene.h"

#include <gtest/gtest.h>

#include <fstream>

namespace leaf_probe {
namespace {

Result<SceneConfig> parse(const std::string& text) { return loadSceneConfig(YAML::Load(text), "test.yaml"); }

const char* kChamber = R"(
scene:
  name: t
  chamber: {interior_min_m: [0.35, -0.9, -0.55], interior_max_m: [1.35, 0.9, 1.0]}
)";

TEST(SceneTest, ShippedScenesLoadAndBuild) {
  for (const std::string name :
       {"mockup_four_plants", "soybean_trifoliate", "maize_twisted", "dense_six_plants", "layered_six_plants"}) {
    auto config = loadSceneFile(sceneFilePath(name));
    ASSERT_TRUE(config.ok()) << config.error();
    EXPECT_EQ(config->name, name);
    auto scene = buildScene(*config);
    ASSERT_TRUE(scene.ok()) << scene.error();
    EXPECT_EQ(scene->plant_count, static_cast<int>(config->pots.size()));
    EXPECT_EQ(scene->mesh.triangle_labels.size(), scene->mesh.triangles.size());
    for (LabelId l : scene->mesh.triangle_labels) ASSERT_LT(l, scene->labels.size());
  }
}

TEST(SceneTest, MockupMatchesThePaper) {
  auto config = loadSceneFile(sceneFilePath("mockup_four_plants"));
  ASSERT_TRUE(config.ok()) << config.error();
  ASSERT_EQ(config->pots.size(), 4u);
  const double ys[] = {-0.45, -0.15, 0.15, 0.45};
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(config->pots[i].x_m, 0.85);
    EXPECT_DOUBLE_EQ(config->pots[i].y_m, ys[i]);
    EXPECT_DOUBLE_EQ(config->pots[i].diameter_m, 0.28);
    EXPECT_DOUBLE_EQ(config->pots[i].height_m, 0.20);
  }
  auto scene = buildScene(*config);
  ASSERT_TRUE(scene.ok());
  // Canopy top near z = -0.07 (0.28 m above the rim at -0.35): every plant vertex within a few cm of that.
  float top = -10.0f;
  for (size_t i = 0; i < scene->mesh.size(); ++i) {
    const SurfaceLabel& l = scene->labels[scene->mesh.triangle_labels[i]];
    if (l.kind != SurfaceKind::kLeaf && l.kind != SurfaceKind::kStem) continue;
    for (int k = 0; k < 3; ++k) top = std::max(top, scene->mesh.vertices[scene->mesh.triangles[i][k]].z());
  }
  EXPECT_GT(top, -0.14f);
  EXPECT_LT(top, -0.02f);
}

TEST(SceneTest, MalformedFileIsAnError) {
  auto r = loadSceneFile("/nonexistent/scene.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("cannot open"), std::string::npos);
  const std::string path = ::testing::TempDir() + "/malformed_scene.yaml";
  std::ofstream(path) << "scene: [1, 2\n";
  auto bad = loadSceneFile(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("malformed_scene.yaml"), std::string::npos) << bad.error();
  auto not_a_map = parse("scene: [1, 2]");
  ASSERT_FALSE(not_a_map.ok());
  EXPECT_NE(not_a_map.error().find("must be a map"), std::string::npos) << not_a_map.error();
}

TEST(SceneTest, UnknownKeyIsAnError) {
  auto r = parse(std::string(kChamber) + "  colour: red\n");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("scene.colour"), std::string::npos) << r.error();
}

TEST(SceneTest, UnknownSpeciesIsAnError) {
  auto r =
      parse(std::string(kChamber) + "  pots:\n    - {position_m: [0.85, 0.0], plant: {species: cactus, seed: 1}}\n");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("cactus"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("soybean"), std::string::npos) << r.error();
}

TEST(SceneTest, PotOutsideChamberIsAnError) {
  auto r = parse(std::string(kChamber) + "  pots:\n    - {position_m: [0.85, 0.85], diameter_m: 0.28}\n");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("outside the chamber"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("scene.pots[0]"), std::string::npos) << r.error();
}

TEST(SceneTest, OverlappingPotsAreAnError) {
  auto r = parse(std::string(kChamber) + "  pots:\n    - {position_m: [0.85, 0.0]}\n    - {position_m: [0.85, 0.1]}\n");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("overlaps"), std::string::npos) << r.error();
}

TEST(SceneTest, SameSeedSameScene) {
  auto config = loadSceneFile(sceneFilePath("maize_twisted"));
  ASSERT_TRUE(config.ok());
  auto a = buildScene(*config);
  auto b = buildScene(*config);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->mesh.vertices.size(), b->mesh.vertices.size());
  for (size_t i = 0; i < a->mesh.vertices.size(); ++i) ASSERT_EQ(a->mesh.vertices[i], b->mesh.vertices[i]);
}

}  // namespace
}  // namespace leaf_probe
