#include "leaf_probe/perception/plant_clustering.h"

#include <gtest/gtest.h>

#include <random>

namespace leaf_probe {
namespace {

// Four plants of the paper's mock-up: pots 0.28 m in diameter in a row at x = 0.85, canopy ~0.28 m above the rim.
const std::vector<Eigen::Vector3d> kPlantCentres = {
    {0.85, -0.45, -0.2}, {0.85, -0.15, -0.2}, {0.85, 0.15, -0.2}, {0.85, 0.45, -0.2}};

std::vector<Eigen::Vector3f> mockupCloud(unsigned seed, int points_per_plant) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0), angle(0.0, 2 * M_PI), height(-0.15, 0.14);
  std::vector<Eigen::Vector3f> cloud;
  for (const auto& c : kPlantCentres) {
    for (int i = 0; i < points_per_plant; ++i) {
      const double r = 0.12 * std::sqrt(unit(rng)), a = angle(rng);  // uniform over the disk
      cloud.emplace_back(
          Eigen::Vector3d(c.x() + r * std::cos(a), c.y() + r * std::sin(a), c.z() + height(rng)).cast<float>());
    }
  }
  // Chamber floor and back wall: outside the crop box, must not disturb the clusters.
  for (int i = 0; i < 2000; ++i) {
    cloud.emplace_back(0.4 + 0.9 * (i % 100) / 100.0, -0.8 + 1.6 * (i / 100) / 20.0, -0.55);
    cloud.emplace_back(1.36, -0.8 + 1.6 * (i % 100) / 100.0, -0.5 + (i / 100) * 0.05);
  }
  cloud.emplace_back(std::nanf(""), 0.f, 0.f);
  return cloud;
}

TEST(PlantClustering, FindsTheFourPlantsOfTheMockupInOrder) {
  auto boxes = clusterPlants(mockupCloud(3, 3000), 4, PlantClusteringConfig{});
  ASSERT_TRUE(boxes.ok()) << boxes.error();
  ASSERT_EQ(boxes->size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    const PlantBox& b = (*boxes)[i];
    EXPECT_EQ(b.id, static_cast<int>(i));
    EXPECT_EQ(b.points, 3000);
    EXPECT_NEAR(b.centroid_m.x(), kPlantCentres[i].x(), 0.01);
    EXPECT_NEAR(b.centroid_m.y(), kPlantCentres[i].y(), 0.01);
    // The box spans the central 99.5 % of the plant's 0.12 m radius and 0.29 m height, and no neighbour.
    EXPECT_LE(b.max_m.y() - b.min_m.y(), 0.24);
    EXPECT_GE(b.max_m.y() - b.min_m.y(), 0.23);  // a uniform disk's central 99.5 % spans 0.234 m
    EXPECT_LE(b.max_m.z() - b.min_m.z(), 0.29);
    EXPECT_GE(b.max_m.z() - b.min_m.z(), 0.28);
  }
}

TEST(PlantClustering, ATallPlantBesideShortOnesIsOneColumnFromAbove) {
  // Pots of other heights (test/data/scenes/pots_other_heights.yaml measured): a tall plant in a tall pot
  // (z -0.50..+0.15) between two short ones (z -0.50..-0.25). On XYZ, k-means cuts the tall one into a top and a
  // bottom cluster; seen from above each plant is one column.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0), angle(0.0, 2 * M_PI);
  const std::vector<Eigen::Vector3d> centres = {{0.85, -0.30, 0.0}, {0.85, 0.0, 0.0}, {0.85, 0.30, 0.0}};
  const double tops[] = {-0.25, 0.15, -0.25};
  std::vector<Eigen::Vector3f> cloud;
  for (int p = 0; p < 3; ++p) {
    std::uniform_real_distribution<double> height(-0.50, tops[p]);
    const int n = p == 1 ? 6000 : 2000;  // the tall plant has more surface
    for (int i = 0; i < n; ++i) {
      const double r = 0.11 * std::sqrt(unit(rng)), a = angle(rng);
      cloud.emplace_back(
          Eigen::Vector3d(centres[p].x() + r * std::cos(a), centres[p].y() + r * std::sin(a), height(rng))
              .cast<float>());
    }
  }
  PlantClusteringConfig config;
  auto boxes = clusterPlants(cloud, 3, config);
  ASSERT_TRUE(boxes.ok()) << boxes.error();
  for (int p = 0; p < 3; ++p) {
    const PlantBox& b = (*boxes)[p];
    EXPECT_NEAR(b.centroid_m.y(), centres[p].y(), 0.01) << "plant " << p;
    EXPECT_LT(b.max_m.y() - b.min_m.y(), 0.23) << "plant " << p << " holds a neighbour";
    EXPECT_NEAR(b.max_m.z(), tops[p], 0.01) << "plant " << p;
    EXPECT_NEAR(b.min_m.z(), -0.50, 0.01) << "plant " << p;
  }
  // The paper's XYZ clustering does not keep the tall plant whole (what the top view fixes).
  config.top_view = false;
  auto xyz = clusterPlants(cloud, 3, config);
  ASSERT_TRUE(xyz.ok()) << xyz.error();
  bool tall_plant_whole = false;
  for (const PlantBox& b : *xyz) {
    if (b.max_m.z() > 0.14 && b.min_m.z() < -0.49 && b.max_m.y() - b.min_m.y() < 0.23) tall_plant_whole = true;
  }
  EXPECT_FALSE(tall_plant_whole);
}

TEST(PlantClustering, StrayPointsDoNotStretchTheBoxes) {
  auto cloud = mockupCloud(4, 3000);
  // A few wall pixels inside the crop box, far behind plant 0: fewer than the 0.25 % per side the box ignores.
  for (int i = 0; i < 5; ++i) cloud.emplace_back(1.3f, -0.45f, -0.2f + 0.01f * i);
  auto boxes = clusterPlants(cloud, 4, PlantClusteringConfig{});
  ASSERT_TRUE(boxes.ok()) << boxes.error();
  EXPECT_LT((*boxes)[0].max_m.x(), 0.85 + 0.125);
}

TEST(PlantClustering, OrderedCloudsDoNotFoolTheSubsample) {
  // Points interleaved plant by plant (as an image or voxel order can be): an every-n-th-point subsample would see
  // only some of the plants.
  const auto by_plant = mockupCloud(8, 4000);
  std::vector<Eigen::Vector3f> interleaved;
  for (int i = 0; i < 4000; ++i) {
    for (int p = 0; p < 4; ++p) interleaved.push_back(by_plant[p * 4000 + i]);
  }
  PlantClusteringConfig config;
  config.max_kmeans_points = 8000;  // half of the points
  auto boxes = clusterPlants(interleaved, 4, config);
  ASSERT_TRUE(boxes.ok()) << boxes.error();
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_NEAR((*boxes)[i].centroid_m.y(), kPlantCentres[i].y(), 0.01);
    EXPECT_EQ((*boxes)[i].points, 4000);
  }
}

TEST(PlantClustering, IsRepeatableForAFixedSeed) {
  const auto cloud = mockupCloud(5, 500);
  auto a = clusterPlants(cloud, 4, PlantClusteringConfig{});
  auto b = clusterPlants(cloud, 4, PlantClusteringConfig{});
  ASSERT_TRUE(a.ok() && b.ok());
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ((*a)[i].min_m, (*b)[i].min_m);
}

TEST(PlantClustering, ReportsBadInput) {
  EXPECT_FALSE(clusterPlants(mockupCloud(1, 100), 0, PlantClusteringConfig{}).ok());
  auto empty = clusterPlants({}, 4, PlantClusteringConfig{});
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.error().find("only 0 points"), std::string::npos) << empty.error();
  std::vector<Eigen::Vector3f> nans(1000, Eigen::Vector3f::Constant(std::nanf("")));
  auto all_nan = clusterPlants(nans, 1, PlantClusteringConfig{});
  ASSERT_FALSE(all_nan.ok());
  EXPECT_NE(all_nan.error().find("1000 non-finite"), std::string::npos) << all_nan.error();
  // Asking for far more plants than there are leaves clusters of a few points: k is wrong, say so.
  PlantClusteringConfig config;
  config.min_points_per_plant = 100;
  EXPECT_FALSE(clusterPlants(mockupCloud(1, 120), 4 * 4, config).ok());
}

TEST(PlantClustering, CountsPlantsSeparatedByGapsFromAbove) {
  const PlantClusteringConfig config;
  EXPECT_EQ(countSeparatePlants(mockupCloud(3, 3000), config), 4);  // 6 cm gaps between the canopies
  // Two canopies that overlap from above are one group: the count is a cross-check, not a replacement for k.
  std::vector<Eigen::Vector3f> touching = mockupCloud(3, 3000);
  for (Eigen::Vector3f& p : touching) {
    if (p.y() > -0.3f && p.y() < 0.0f && p.z() > -0.5f && p.z() < 0.5f) p.y() += 0.08f;  // plant 2 onto plant 3
  }
  EXPECT_EQ(countSeparatePlants(touching, config), 3);
  // A few stray points (a wall pixel, sensor noise) are not a plant.
  std::vector<Eigen::Vector3f> strays = mockupCloud(3, 3000);
  for (int i = 0; i < 10; ++i) strays.emplace_back(1.2f, 0.8f, 0.0f + 0.01f * i);
  EXPECT_EQ(countSeparatePlants(strays, config), 4);
  EXPECT_EQ(countSeparatePlants({}, config), 0);
}

}  // namespace
}  // namespace leaf_probe
