// Growing plants (PlantSpec::age_days, scene age and world day): the same seed gives the same leaves on every day,
// larger, plus new ones at the top; the default age is the shape the shipped scenes had before plants grew.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <optional>

#include <set>
#include <string>

#include <yaml-cpp/yaml.h>

#include "leaf_probe/sim/plant_model.h"
#include "leaf_probe/sim/scene.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {
namespace {

// FNV-1a over the exact bits of the mesh and its label table.
uint64_t meshHash(const PlantMesh& plant, const std::vector<SurfaceLabel>& labels) {
  uint64_t h = 1469598103934665603ull;
  auto bytes = [&h](const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  for (const auto& v : plant.mesh.vertices) bytes(v.data(), sizeof(float) * 3);
  for (const auto& t : plant.mesh.triangles) bytes(t.data(), sizeof(int) * 3);
  bytes(plant.mesh.triangle_labels.data(), sizeof(LabelId) * plant.mesh.triangle_labels.size());
  for (const auto& l : labels) {
    bytes(&l.kind, sizeof(l.kind));
    bytes(&l.plant, sizeof(l.plant));
    bytes(&l.leaf, sizeof(l.leaf));
    bytes(l.name.data(), l.name.size());
  }
  bytes(&plant.leaf_count, sizeof(plant.leaf_count));
  return h;
}

// The shipped shapes, hashed with the code from before plants grew (commit edbf17b): species, seed, hash.
struct ShippedShape {
  const char* species;
  unsigned seed;
  uint64_t hash;
};
const ShippedShape kShippedShapes[] = {
    {"artificial", 1u, 0x3b3c4b9d08150bf2ull},  {"artificial", 2u, 0x9630f8c069414cc1ull},
    {"artificial", 3u, 0x6dcc13a59791003aull},  {"artificial", 11u, 0xd19d9668442f994bull},
    {"artificial", 12u, 0xb5b34df0f0197a07ull}, {"artificial", 13u, 0x9eb47484bcfc07d8ull},
    {"artificial", 14u, 0xdfc4fac4c9ee73c4ull}, {"artificial", 21u, 0xd2ed6cb8c122d113ull},
    {"artificial", 22u, 0x3faf197bc45ff18dull}, {"artificial", 23u, 0x168b7006905fec0dull},
    {"artificial", 31u, 0xb08f6ddbb0918ac2ull}, {"artificial", 32u, 0x945183e4f9bbf5c6ull},
    {"artificial", 33u, 0x0bdf402a23669937ull}, {"soybean", 1u, 0x1c94f606268a5449ull},
    {"soybean", 2u, 0x8bb734ad975e2534ull},     {"soybean", 3u, 0x7e12f76ecd53e544ull},
    {"soybean", 11u, 0x7cde1fa4166f971dull},    {"soybean", 12u, 0x345676d6da36f135ull},
    {"soybean", 13u, 0x310b98ea24cf2d78ull},    {"soybean", 14u, 0xb35fde55bc1c70e0ull},
    {"soybean", 21u, 0xae71747bf2d3aeadull},    {"soybean", 22u, 0xab5d0c936fd63025ull},
    {"soybean", 23u, 0x4a75da3f60944cd7ull},    {"soybean", 31u, 0xa97857a0a6c877daull},
    {"soybean", 32u, 0x00e7ac6afb1356bbull},    {"soybean", 33u, 0x1430a99b197173cdull},
    {"maize", 1u, 0x3391869142a6cfb2ull},       {"maize", 2u, 0x132f8ea25a647affull},
    {"maize", 3u, 0x476b0f8d493182cfull},       {"maize", 11u, 0xd8ba892b567cb316ull},
    {"maize", 12u, 0x9b94477e392aaca5ull},      {"maize", 13u, 0xc7b062a8c7fff8e1ull},
    {"maize", 14u, 0x9b8d0a8ff432deffull},      {"maize", 21u, 0x0a1e1b877ebc6545ull},
    {"maize", 22u, 0x0ed641a0c30e7789ull},      {"maize", 23u, 0x80c62a965ebaf618ull},
    {"maize", 31u, 0x34f7f73df15d2fddull},      {"maize", 32u, 0x240cfbf1116574a6ull},
    {"maize", 33u, 0xdbee5f0abb172740ull},
};

Result<PlantMesh> plantAt(const std::string& species, unsigned seed, std::optional<double> age_days,
                          std::vector<SurfaceLabel>& labels, const PlantSpec& base = PlantSpec()) {
  PlantSpec spec = base;
  spec.species = species;
  spec.seed = seed;
  spec.age_days = age_days;
  return generatePlant(spec, 1, Isometry::Identity(), labels);
}

struct LeafFigures {
  double area_m2 = 0.0;
  Eigen::Vector3d base = Eigen::Vector3d::Zero();     // where the leaf leaves the stem (first midrib vertex)
  Eigen::Vector3d heading = Eigen::Vector3d::Zero();  // midrib direction at the base (first to second row)
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();   // area-weighted mean normal
};

// Per leaf index: area, base point and mean normal from the labelled triangles.
std::map<int, LeafFigures> leafFigures(const PlantMesh& plant, const std::vector<SurfaceLabel>& labels) {
  std::map<int, LeafFigures> out;
  std::map<int, int> first_vertex;
  for (size_t i = 0; i < plant.mesh.size(); ++i) {
    const SurfaceLabel& label = labels[plant.mesh.triangle_labels[i]];
    if (label.kind != SurfaceKind::kLeaf) continue;
    const Eigen::Vector3i& t = plant.mesh.triangles[i];
    const Eigen::Vector3d a = plant.mesh.vertices[t[0]].cast<double>();
    const Eigen::Vector3d b = plant.mesh.vertices[t[1]].cast<double>();
    const Eigen::Vector3d c = plant.mesh.vertices[t[2]].cast<double>();
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    LeafFigures& leaf = out[label.leaf];
    leaf.area_m2 += 0.5 * cross.norm();
    leaf.normal += 0.5 * cross;
    if (!first_vertex.count(label.leaf)) first_vertex[label.leaf] = t.minCoeff();
    first_vertex[label.leaf] = std::min(first_vertex[label.leaf], t.minCoeff());
  }
  for (auto& [leaf, figures] : out) {
    figures.normal.normalize();
    // The grid's first row is the leaf base; its middle vertex sits on the midrib.
    constexpr int kMidCol = 3, kCols = 7;
    figures.base = plant.mesh.vertices[first_vertex[leaf] + kMidCol].cast<double>();
    figures.heading =
        (plant.mesh.vertices[first_vertex[leaf] + kCols + kMidCol].cast<double>() - figures.base).normalized();
  }
  return out;
}

TEST(PlantGrowthTest, DefaultAgeIsTheShippedShapeBitForBit) {
  for (const ShippedShape& shipped : kShippedShapes) {
    for (std::optional<double> age :
         {std::optional<double>(), std::optional<double>(referenceAgeDays(shipped.species))}) {
      std::vector<SurfaceLabel> labels;
      auto plant = plantAt(shipped.species, shipped.seed, age, labels);
      ASSERT_TRUE(plant.ok()) << plant.error();
      EXPECT_EQ(meshHash(*plant, labels), shipped.hash) << shipped.species << " seed " << shipped.seed;
    }
  }
}

TEST(PlantGrowthTest, LeafCountGrowsWithAgeAndSaturates) {
  for (const char* species : {"artificial", "soybean", "maize"}) {
    for (unsigned seed : {1u, 5u, 9u}) {
      const double reference = referenceAgeDays(species);
      int previous = 0;
      int at_reference = 0;
      for (double age = reference - 8.0; age <= reference + 30.0; age += 1.0) {
        std::vector<SurfaceLabel> labels;
        auto plant = plantAt(species, seed, age, labels);
        ASSERT_TRUE(plant.ok()) << plant.error();
        EXPECT_GE(plant->leaf_count, previous) << species << " " << seed << " day " << age;
        previous = plant->leaf_count;
        if (age == reference) at_reference = plant->leaf_count;
      }
      std::vector<SurfaceLabel> labels;
      const int young = plantAt(species, seed, reference - 8.0, labels)->leaf_count;
      EXPECT_LT(young, at_reference) << species << " " << seed;
      EXPECT_GT(previous, at_reference) << species << " " << seed << ": new leaves at the top";
      labels.clear();
      EXPECT_EQ(plantAt(species, seed, reference + 60.0, labels)->leaf_count, previous) << "leaf count saturates";
    }
  }
}

// Day d to d + 1: every leaf keeps its index and its base on the stem, grows 0..25 % in length and width (area up
// to 1.25^2), those still growing by at least 10 %, and tilts by a few degrees at most; new leaves take new indices.
TEST(PlantGrowthTest, LeavesGrowWithinBoundsAndKeepTheirLabels) {
  constexpr double kMaxDaily = 1.25 * 1.25 + 1e-6;
  constexpr double kMinGrowing = 1.10 * 1.10 - 1e-6;
  constexpr double kMaxBaseTiltDeg = 7.0;       // 2.5 deg a day while growing + up to 3 deg of sway + facets
  constexpr double kMaxNormalChangeDeg = 20.0;  // a longer arched blade droops further at the tip
  constexpr double kMaxBaseMoveM = 0.004;
  constexpr double kMaxPetioleGrowthM = 0.025;
  PlantSpec variant;
  variant.leaf_length_scale = 1.4;
  variant.droop_scale = 0.5;
  variant.leaf_count = 9;
  for (const PlantSpec& base : {PlantSpec(), variant}) {
    for (const char* species : {"artificial", "soybean", "maize"}) {
      for (unsigned seed : {2u, 6u}) {
        const double reference = referenceAgeDays(species);
        int growing = 0, saturated = 0, new_leaves = 0;
        double max_tilt_deg = 0.0;
        for (double age = reference - 6.0; age < reference + 8.0; age += 1.0) {
          std::vector<SurfaceLabel> la, lb;
          auto a = plantAt(species, seed, age, la, base);
          auto b = plantAt(species, seed, age + 1.0, lb, base);
          ASSERT_TRUE(a.ok() && b.ok());
          const auto fa = leafFigures(*a, la);
          const auto fb = leafFigures(*b, lb);
          for (const auto& [leaf, before] : fa) {
            ASSERT_TRUE(fb.count(leaf)) << "leaf " << leaf << " vanished";
            const LeafFigures& after = fb.at(leaf);
            const double ratio = after.area_m2 / before.area_m2;
            EXPECT_GE(ratio, 1.0 - 1e-6) << species << " leaf " << leaf;
            EXPECT_LE(ratio, kMaxDaily) << species << " leaf " << leaf;
            growing += ratio >= kMinGrowing;
            saturated += ratio < 1.0 + 1e-6;
            // Soybean leaflets sit on petioles, which grow with them.
            const double max_move_m = std::string(species) == "soybean" ? kMaxPetioleGrowthM : kMaxBaseMoveM;
            EXPECT_LT((after.base - before.base).norm(), max_move_m) << species << " leaf " << leaf;
            const double normal_deg = std::acos(std::clamp(after.normal.dot(before.normal), -1.0, 1.0)) * 180.0 / M_PI;
            EXPECT_LT(normal_deg, kMaxNormalChangeDeg) << species << " leaf " << leaf;
            const double tilt_deg = std::acos(std::clamp(after.heading.dot(before.heading), -1.0, 1.0)) * 180.0 / M_PI;
            EXPECT_LT(tilt_deg, kMaxBaseTiltDeg) << species << " leaf " << leaf;
            max_tilt_deg = std::max(max_tilt_deg, tilt_deg);
          }
          for (const auto& [leaf, after] : fb) {
            if (fa.count(leaf)) continue;
            ++new_leaves;
            EXPECT_GE(leaf, a->leaf_count) << "a new leaf takes a new index";
          }
          for (const auto& label : lb) {
            if (label.kind == SurfaceKind::kLeaf) {
              EXPECT_EQ(label.name, "plant1/leaf" + std::to_string(label.leaf));
            }
          }
        }
        EXPECT_GT(growing, 0) << species << " " << seed;
        EXPECT_GT(saturated, 0) << species << " " << seed;
        EXPECT_GT(new_leaves, 0) << species << " " << seed;
        EXPECT_GT(max_tilt_deg, 0.5) << species << " " << seed << ": leaves tilt a little";
      }
    }
  }
}

TEST(PlantGrowthTest, VariationScalesTheDrawnLeaves) {
  std::vector<SurfaceLabel> la, lb;
  PlantSpec big;
  big.leaf_length_scale = 1.5;
  big.leaf_width_scale = 2.0;
  auto a = plantAt("artificial", 3, std::nullopt, la);
  auto b = plantAt("artificial", 3, std::nullopt, lb, big);
  ASSERT_TRUE(a.ok() && b.ok());
  const auto fa = leafFigures(*a, la);
  const auto fb = leafFigures(*b, lb);
  ASSERT_EQ(fa.size(), fb.size());
  for (const auto& [leaf, figures] : fa) EXPECT_NEAR(fb.at(leaf).area_m2 / figures.area_m2, 3.0, 0.15);
  PlantSpec few;
  few.leaf_count = 5;
  std::vector<SurfaceLabel> lc;
  EXPECT_EQ(plantAt("artificial", 3, std::nullopt, lc, few)->leaf_count, 5);
  PlantSpec bad;
  bad.leaf_width_scale = 0.0;
  EXPECT_FALSE(plantAt("artificial", 3, std::nullopt, lc, bad).ok());
  EXPECT_FALSE(plantAt("artificial", 3, -1.0, lc).ok());
}

std::set<std::string> leafNames(const Scene& scene) {
  std::set<std::string> names;
  for (const auto& label : scene.labels) {
    if (label.kind == SurfaceKind::kLeaf) names.insert(label.name);
  }
  return names;
}

TEST(WorldDayTest, PlantsAgeAndPotsTurnAndMoveDeterministically) {
  auto config = loadSceneFile(sceneFilePath("mockup_four_plants"));
  ASSERT_TRUE(config.ok()) << config.error();
  WorldConfig world;
  world.pot_turn_deg = 30.0;
  world.pot_shift_m = 0.01;
  auto today = buildScene(sceneOnDay(*config, world));
  auto written = buildScene(*config);
  ASSERT_TRUE(today.ok() && written.ok());
  EXPECT_EQ(today->mesh.vertices, written->mesh.vertices) << "day 0 is the scene as written";
  std::set<std::string> previous = leafNames(*today);
  double previous_turn[4] = {0, 0, 0, 0};
  for (int day = 1; day <= 3; ++day) {
    world.day = day;
    const SceneConfig moved = sceneOnDay(*config, world);
    ASSERT_EQ(moved.pots.size(), config->pots.size());
    for (size_t i = 0; i < moved.pots.size(); ++i) {
      const PotConfig& pot = moved.pots[i];
      const double shift = std::hypot(pot.x_m - config->pots[i].x_m, pot.y_m - config->pots[i].y_m);
      EXPECT_LE(shift, world.pot_shift_m + 1e-12);
      EXPECT_LE(std::abs(pot.turn_deg - previous_turn[i]), world.pot_turn_deg + 1e-9);
      previous_turn[i] = pot.turn_deg;
      EXPECT_DOUBLE_EQ(*pot.plant.age_days, referenceAgeDays("artificial") + day);
    }
    EXPECT_EQ(sceneOnDay(*config, world).pots[2].x_m, moved.pots[2].x_m) << "the same draw on every call";
    auto scene = buildScene(moved);
    ASSERT_TRUE(scene.ok()) << scene.error();
    const std::set<std::string> names = leafNames(*scene);
    EXPECT_TRUE(std::includes(names.begin(), names.end(), previous.begin(), previous.end()))
        << "every leaf of the day before is there, under its name";
    EXPECT_GE(names.size(), previous.size());
    previous = names;
  }
  EXPECT_GT(previous.size(), leafNames(*today).size()) << "new leaves in three days";
}

TEST(WorldDayTest, SceneAndWorldKeysLoadStrictly) {
  const char* scene_yaml = R"(scene:
  name: grown
  pots:
    - {position_m: [0.85, 0.0], turn_deg: 20.0,
       plant: {species: maize, seed: 4, age_days: 30, leaf_length_scale: 1.2, droop_scale: 0.5, leaf_count: 5}})";
  auto config = loadSceneConfig(YAML::Load(scene_yaml), "grown.yaml");
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_DOUBLE_EQ(config->pots[0].turn_deg, 20.0);
  EXPECT_DOUBLE_EQ(*config->pots[0].plant.age_days, 30.0);
  EXPECT_EQ(config->pots[0].plant.leaf_count, 5);
  EXPECT_TRUE(buildScene(*config).ok());
  auto bad = loadSceneConfig(YAML::Load(R"(scene: {name: x, pots: [{plant: {species: maize, age: 3}}]})"), "x.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("age"), std::string::npos) << bad.error();
  auto world = loadWorldConfig(YAML::Load("{day: 2, pot_turn_deg: 25.0, pot_shift_m: 0.01}"), "w.yaml");
  ASSERT_TRUE(world.ok()) << world.error();
  EXPECT_EQ(world->day, 2);
  EXPECT_FALSE(loadWorldConfig(YAML::Load("{day: -1}"), "w.yaml").ok());
  EXPECT_FALSE(loadWorldConfig(YAML::Load("{pot_shift_m: 0.5}"), "w.yaml").ok());
}

}  // namespace
}  // namespace leaf_probe
