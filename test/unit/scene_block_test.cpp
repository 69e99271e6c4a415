// Scene blocks: oriented boxes from the strict scene loader, built into the mesh where the pose puts them.
#include <gtest/gtest.h>

#include <cmath>

#include "leaf_probe/sim/scene.h"

namespace leaf_probe {
namespace {

TEST(SceneBlock, LoadsAndBuildsAnOrientedBox) {
  const YAML::Node node = YAML::Load(R"(
scene:
  name: block_only
  blocks:
    - {name: calibration_block, size_m: [0.09, 0.09, 0.03], centre_m: [0.8, 0.1, 0.05], rpy_deg: [30, 0, 0]}
)");
  auto config = loadSceneConfig(node, "test.yaml");
  ASSERT_TRUE(config.ok()) << config.error();
  ASSERT_EQ(config->blocks.size(), 1u);
  auto scene = buildScene(*config);
  ASSERT_TRUE(scene.ok()) << scene.error();
  size_t block_triangles = 0;
  LabelId label = 0;
  for (size_t i = 0; i < scene->labels.size(); ++i) {
    if (scene->labels[i].kind == SurfaceKind::kBlock) label = static_cast<LabelId>(i);
  }
  EXPECT_EQ(scene->labels[label].name, "calibration_block");
  // Every vertex of the block lies on its box: |local coordinates| = half the size on at least one axis.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(30.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d centre(0.8, 0.1, 0.05), half(0.045, 0.045, 0.015);
  for (size_t t = 0; t < scene->mesh.triangles.size(); ++t) {
    if (scene->mesh.triangle_labels[t] != label) continue;
    ++block_triangles;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d local =
          R.transpose() * (scene->mesh.vertices[scene->mesh.triangles[t][k]].cast<double>() - centre);
      EXPECT_LT((local.cwiseAbs() - half).cwiseAbs().minCoeff(), 1e-6);
      EXPECT_TRUE((local.cwiseAbs().array() <= half.array() + 1e-6).all());
    }
    // Outward normals: pointing away from the centre.
    const Eigen::Vector3d c = (scene->mesh.vertices[scene->mesh.triangles[t][0]].cast<double>() +
                               scene->mesh.vertices[scene->mesh.triangles[t][1]].cast<double>() +
                               scene->mesh.vertices[scene->mesh.triangles[t][2]].cast<double>()) /
                              3.0;
    EXPECT_GT(scene->mesh.normal(t).cast<double>().dot(c - centre), 0.0);
  }
  EXPECT_EQ(block_triangles, 12u);
}

TEST(SceneBlock, BadBlocksAreNamed) {
  const YAML::Node node = YAML::Load(R"(
scene:
  name: bad
  blocks:
    - {name: b, size_m: [0.09, 0.0, 0.03], colour: red}
)");
  auto config = loadSceneConfig(node, "test.yaml");
  ASSERT_FALSE(config.ok());
  EXPECT_NE(config.error().find("size_m"), std::string::npos) << config.error();
  EXPECT_NE(config.error().find("colour"), std::string::npos) << config.error();
}

}  // namespace
}  // namespace leaf_probe
