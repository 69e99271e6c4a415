// Ground truth on plants and scans the segmenter was not tuned for (test/support/synthetic_scan.h): pots at other
// heights with curved (torus) rims, stakes, thick stems touching the leaves, leaves touching each other, long
// narrow leaves; top-view profilometer-like clouds at 1 mm and 2.5 mm, and photogrammetry-like clouds (every side,
// 2.4 mm spacing, 1 mm noise). Every candidate must lie on a leaf; >= 90 % of the leaves over 10 cm^2 get one.
#include <gtest/gtest.h>
#include <pcl/kdtree/kdtree_flann.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "../support/synthetic_scan.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/perception/leaf_segmenter.h"

namespace leaf_probe {
namespace {

using test::ScanScene;
using test::ScanSceneOptions;

constexpr double kMinScoredLeafAreaM2 = 10e-4;  // 10 cm^2
constexpr double kRadToDeg = 180.0 / M_PI;

LeafSegmenterConfig shippedConfig() {
  const std::string path = packageDir() + "/config/perception.yaml";
  auto yaml = loadYamlFile(path);
  EXPECT_TRUE(yaml.ok());
  auto config = loadLeafSegmenterConfig((*yaml)["leaf_segmentation"], path);
  EXPECT_TRUE(config.ok()) << config.error();
  return *config;
}

struct Score {
  size_t candidates = 0, on_stem = 0, on_pot = 0, on_stake = 0, on_soil = 0, far = 0;
  size_t scored_leaves = 0, scored_hit = 0;
  std::vector<double> normal_errors_deg;
  size_t offLeaf() const { return on_stem + on_pot + on_stake + on_soil; }
};

void scoreScene(const ScanScene& scene, const LeafSegmentation& result, double max_distance_m, Score& score) {
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(scene.cloud.makeShared());
  std::set<int> hit;
  for (const auto& c : result.candidates) {
    ++score.candidates;
    pcl::Indices nearest(1);
    std::vector<float> sqr(1);
    tree.nearestKSearch(pcl::PointXYZ(c.position.x(), c.position.y(), c.position.z()), 1, nearest, sqr);
    const int label = scene.labels[nearest[0]];
    if (label == test::kStemLabel) ++score.on_stem;
    if (label == test::kPotLabel) ++score.on_pot;
    if (label == test::kStakeLabel) ++score.on_stake;
    if (label == test::kSoilLabel) ++score.on_soil;
    if (label < 0) continue;
    Eigen::Vector3d normal;
    const double distance = scene.leaves[label].distance(c.position, &normal, 0.003);
    if (!(distance <= max_distance_m)) {
      ++score.far;
      continue;
    }
    hit.insert(label);
    score.normal_errors_deg.push_back(std::acos(std::clamp(std::abs(c.normal.dot(normal)), 0.0, 1.0)) * kRadToDeg);
  }
  for (size_t i = 0; i < scene.leaves.size(); ++i) {
    if (scene.area_m2[i] <= kMinScoredLeafAreaM2) continue;
    ++score.scored_leaves;
    score.scored_hit += hit.count(static_cast<int>(i));
    if (!hit.count(static_cast<int>(i))) {
      // Diagnostics: how much of the missed leaf ended in segments.
      size_t in_segments = 0;
      for (size_t k = 0; k < result.cloud->size(); ++k) {
        if (result.labels[k] < 0) continue;
        pcl::Indices nearest(1);
        std::vector<float> sqr(1);
        tree.nearestKSearch((*result.cloud)[k], 1, nearest, sqr);
        in_segments += scene.labels[nearest[0]] == static_cast<int>(i);
      }
      std::printf("  missed leaf %zu: %.1f cm^2, %.2f x %.3f m, %zu voxels in segments\n", i, scene.area_m2[i] * 1e4,
                  scene.leaves[i].length_m, scene.leaves[i].width_m, in_segments);
    }
  }
  const CandidateRejections& r = result.rejected_candidates;
  std::printf(
      "  %zu segments (rejected: size %zu, shape %zu); supervoxels rejected: small/rough %zu, near edge %zu, "
      "rough patch %zu, curved %zu, tilted %zu\n",
      result.segments.size(), result.rejected_clusters_size, result.rejected_clusters_shape,
      r.small_or_rough_supervoxel, r.near_edge, r.rough_patch, r.curved_patch, r.tilted);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

void expectLeavesOnly(const std::string& what, const Score& s) {
  std::printf(
      "%s: %zu candidates, off leaf %zu (stem %zu, pot rim/wall %zu, stake %zu, soil %zu), far from the leaf %zu, "
      "normal error median %.2f deg, leaves > 10 cm^2 with a candidate %zu of %zu\n",
      what.c_str(), s.candidates, s.offLeaf(), s.on_stem, s.on_pot, s.on_stake, s.on_soil, s.far,
      median(s.normal_errors_deg), s.scored_hit, s.scored_leaves);
  EXPECT_EQ(s.offLeaf(), 0u) << what << ": candidates on stems, pots, stakes or soil";
  EXPECT_EQ(s.far, 0u) << what << ": candidates off their leaf's surface";
  ASSERT_GT(s.scored_leaves, 0u);
  EXPECT_GE(static_cast<double>(s.scored_hit), 0.9 * s.scored_leaves) << what;
}

// Profilometer-like top views at 1 mm of pots whose rims sit at other heights than the shipped scenes, with torus
// rims of 3..5 mm, stakes and 1.2..2 cm stems, segmented with the shipped config (no position box).
TEST(LeafSegmenterUnseen, TopViewOtherPotHeightsShippedConfig) {
  Score score, paper;
  const double rim_heights[] = {-0.20, -0.45, 0.05};
  for (unsigned seed : {1u, 2u, 3u}) {
    ScanSceneOptions o;
    o.seed = seed;
    o.photogrammetry = false;
    o.spacing_m = 0.001;
    o.noise_m = 5e-6;
    o.leaf_length_min_m = 0.14;
    o.leaf_length_max_m = 0.22;
    o.leaf_width_min_m = 0.03;
    o.leaf_width_max_m = 0.045;
    o.pot_centre = Eigen::Vector3d(0.8, 0.1 * seed, rim_heights[seed - 1]);
    o.rim_tube_radius_m = 0.002 + 0.001 * seed;
    o.stem_radius_m = 0.005 + 0.0015 * seed;
    const ScanScene scene = test::makeScanScene(o);
    const auto result = LeafSegmenter(shippedConfig()).segment(scene.cloud);
    ASSERT_TRUE(result.ok()) << result.error();
    scoreScene(scene, *result, 0.0005, score);
    // For comparison (not asserted): the paper's pipeline (plain PCL, RMS test on supervoxels only).
    const auto plain = segmentLeavesPlainPcl(scene.cloud, shippedConfig());
    ASSERT_TRUE(plain.ok()) << plain.error();
    scoreScene(scene, *plain, 0.0005, paper);
  }
  expectLeavesOnly("top view 1 mm, other pot heights", score);
  std::printf(
      "  paper's pipeline on the same clouds: %zu candidates, %zu off leaf (stem %zu, pot %zu, stake %zu, soil %zu)\n",
      paper.candidates, paper.offLeaf(), paper.on_stem, paper.on_pot, paper.on_stake, paper.on_soil);
}

// The same plants seen coarsely from above (2.5 mm, 0.3 mm noise), with --auto.
TEST(LeafSegmenterUnseen, CoarseTopViewAuto) {
  Score score;
  for (unsigned seed : {4u, 5u, 6u}) {
    ScanSceneOptions o;
    o.seed = seed;
    o.photogrammetry = false;
    o.spacing_m = 0.0025;
    o.noise_m = 0.0003;
    o.pot_centre = Eigen::Vector3d(0.0, 0.0, -0.1 * seed);
    LeafSegmenterConfig config = shippedConfig();
    config.auto_resolution = true;
    config.rg_max_cluster_points_at_1mm = 30000;  // long maize blades exceed Table 2's 1 dm^2 (species tuning)
    const ScanScene scene = test::makeScanScene(o);
    const auto result = LeafSegmenter(config).segment(scene.cloud);
    ASSERT_TRUE(result.ok()) << result.error();
    EXPECT_NEAR(result->figures.spacing_m, 0.0025, 0.0008);
    EXPECT_GE(result->parameters.voxel_size_m, 0.002);
    scoreScene(scene, *result, 3.0 * o.noise_m + 0.0005, score);
  }
  expectLeavesOnly("top view 2.5 mm, auto", score);
}

// Phone-photogrammetry-like potted maize: every side sampled at 2.4 mm with 1 mm noise, long narrow leaves,
// 1.6 cm stems, leaves touching the stem and each other, a stake; --auto.
TEST(LeafSegmenterUnseen, PhotogrammetryMaizeAuto) {
  Score score;
  for (unsigned seed : {7u, 8u, 9u}) {
    ScanSceneOptions o;
    o.seed = seed;
    o.pot_centre = Eigen::Vector3d(0.0, 0.0, 0.05 * seed);
    LeafSegmenterConfig config = shippedConfig();
    config.auto_resolution = true;
    config.rg_max_cluster_points_at_1mm = 40000;  // long maize blades exceed Table 2's 1 dm^2 (species tuning)
    config.probe_footprint_m = 0.015;             // --probe raman_15mm: a 6 mm patch holds ~12 points at 2.4 mm
    const ScanScene scene = test::makeScanScene(o);
    const auto result = LeafSegmenter(config).segment(scene.cloud);
    ASSERT_TRUE(result.ok()) << result.error();
    std::printf("seed %u: spacing %.4f noise %.4f -> voxel %.4f, normal k %d, RMS limit %.4f; %zu segments\n", seed,
                result->figures.spacing_m, result->figures.noise_m, result->parameters.voxel_size_m,
                result->parameters.normal_neighbours, result->parameters.max_plane_rms_m, result->segments.size());
    EXPECT_NEAR(result->figures.noise_m, o.noise_m, 0.5 * o.noise_m);
    EXPECT_FALSE(result->warnings.empty()) << "1 mm noise exceeds the paper's 0.5 mm RMS limit: say so";
    scoreScene(scene, *result, 3.0 * o.noise_m + 0.0005, score);
    // For comparison (not asserted): only the resolution changed, as the old docs advised.
    LeafSegmenterConfig resolution_only = shippedConfig();
    resolution_only.voxel_size_m = resolution_only.sv_voxel_resolution_m = 0.0025;
    resolution_only.rg_max_cluster_points_at_1mm = 40000;
    const auto plain = LeafSegmenter(resolution_only).segment(scene.cloud);
    ASSERT_TRUE(plain.ok()) << plain.error();
    std::printf("  resolution only (2.5 mm): %zu segments, %zu candidates\n", plain->segments.size(),
                plain->candidates.size());
  }
  expectLeavesOnly("photogrammetry 2.4 mm, 1 mm noise, auto", score);
}

// Without --auto, the measured figures and a warning say that the parameters do not suit the data.
TEST(LeafSegmenterUnseen, MismatchedDataIsReported) {
  ScanSceneOptions o;
  o.seed = 10;
  const ScanScene scene = test::makeScanScene(o);
  const auto result = LeafSegmenter(shippedConfig()).segment(scene.cloud);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_GT(result->figures.spacing_m, 0.0015);
  bool said = false;
  for (const auto& w : result->warnings) said |= w.find("auto") != std::string::npos;
  EXPECT_TRUE(said) << "a warning must point to auto_resolution";
}

TEST(LeafSegmenterUnseen, DerivedParametersFollowSpacingAndNoise) {
  const LeafSegmenterConfig base;
  CloudFigures clean;
  clean.spacing_m = 0.001;
  clean.noise_m = 5e-6;
  clean.samples = 1000;
  LeafSegmenterConfig c = deriveConfigFromData(base, clean);
  EXPECT_DOUBLE_EQ(c.voxel_size_m, base.voxel_size_m);
  EXPECT_EQ(c.normal_neighbours, base.normal_neighbours);
  EXPECT_DOUBLE_EQ(c.max_plane_rms_m, base.max_plane_rms_m);
  std::vector<std::string> warnings;
  CloudFigures phone;
  phone.spacing_m = 0.0024;
  phone.noise_m = 0.001;
  phone.samples = 1000;
  c = deriveConfigFromData(base, phone, &warnings);
  EXPECT_NEAR(c.voxel_size_m, 0.0024, 1e-4);
  EXPECT_DOUBLE_EQ(c.sv_voxel_resolution_m, c.voxel_size_m);
  EXPECT_GT(c.normal_neighbours, 20);
  EXPECT_TRUE(c.exact_neighbours);
  EXPECT_NEAR(c.max_plane_rms_m, 0.0015, 1e-9);
  EXPECT_LT(c.maxClusterPoints(), base.maxClusterPoints());
  EXPECT_GE(c.sv_seed_resolution_m, 2.0 * base.patchRadius());
  EXPECT_FALSE(warnings.empty());
}

}  // namespace
}  // namespace leaf_probe
