// Ground truth on realistic coarse scans (test/support/coarse_plant.h): phone-photogrammetry and Kinect-class
// clouds of strap-leaved (maize-like) and broad-leaved potted plants at 2.3..2.5 mm spacing with 0.5..1.5 mm noise,
// holes, uneven density, sheaths wrapped around thick stems, petioles, stakes, torus rims and flat lips. Segmented
// as a user would (`segment_leaves --auto`, shipped config): >= 80 % of the leaves seen over 10 cm^2 get a
// candidate on that leaf (within 3 noise sigmas + 1 mm of its surface, normal within 15 deg of the leaf's mean
// normal over the probe patch), and no candidate lies on a stem, sheath, petiole, pot, stake or the soil.
#include <gtest/gtest.h>
#include <pcl/kdtree/kdtree_flann.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "../support/coarse_plant.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/perception/leaf_segmenter.h"

namespace leaf_probe {
namespace {

using test::CoarsePlant;
using test::CoarsePlantOptions;
using test::CoarseSensor;

constexpr double kMinScoredLeafAreaM2 = 10e-4;  // 10 cm^2
constexpr double kMaxNormalErrorDeg = 15.0;
constexpr double kRadToDeg = 180.0 / M_PI;

LeafSegmenterConfig shippedConfig() {
  const std::string path = packageDir() + "/config/perception.yaml";
  auto yaml = loadYamlFile(path);
  EXPECT_TRUE(yaml.ok());
  auto config = loadLeafSegmenterConfig((*yaml)["leaf_segmentation"], path);
  EXPECT_TRUE(config.ok()) << config.error();
  return *config;
}

// What `segment_leaves --auto` runs.
LeafSegmenterConfig autoConfig() {
  LeafSegmenterConfig config = shippedConfig();
  config.auto_resolution = true;
  return config;
}

struct Score {
  size_t clouds = 0, candidates = 0, far = 0, bad_normal = 0;
  std::map<std::string, size_t> off_leaf;  // by part
  size_t scored_leaves = 0, scored_hit = 0;
  std::vector<double> normal_errors_deg;
  std::vector<double> coverage;  // per cloud
  size_t offLeaf() const {
    size_t n = 0;
    for (const auto& [part, count] : off_leaf) n += count;
    return n;
  }
};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

void scorePlant(const CoarsePlant& plant, const CoarsePlantOptions& o, const LeafSegmentation& result, Score& score) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr truth(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& p : plant.truth_points) truth->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(truth);
  const double max_distance_m = 3.0 * o.noise_m + 0.001;
  std::set<int> hit;
  size_t off_before = score.offLeaf();
  for (const auto& c : result.candidates) {
    ++score.candidates;
    const pcl::PointXYZ q(static_cast<float>(c.position.x()), static_cast<float>(c.position.y()),
                          static_cast<float>(c.position.z()));
    pcl::Indices nearest(1);
    std::vector<float> sqr(1);
    tree.nearestKSearch(q, 1, nearest, sqr);
    const int label = plant.truth_labels[nearest[0]];
    if (label < 0) {
      ++score.off_leaf[test::coarseLabelName(label)];
      std::printf(
          "    off leaf (%s): at %.3f %.3f %.3f, %.1f mm from it, patch RMS %.2f mm, curvature %.1f /m, edge %.1f mm\n",
          test::coarseLabelName(label), c.position.x(), c.position.y(), c.position.z(), std::sqrt(sqr[0]) * 1e3,
          c.patch_rms_m * 1e3, c.patch_curvature_per_m, c.edge_distance_m * 1e3);
      continue;
    }
    if (std::sqrt(sqr[0]) > max_distance_m) {
      ++score.far;
      continue;
    }
    // The leaf's mean normal over the probe patch around the candidate's foot.
    pcl::Indices within;
    std::vector<float> within_sqr;
    tree.radiusSearch((*truth)[nearest[0]], std::max(0.004, c.patch_radius_m), within, within_sqr);
    const Eigen::Vector3f reference = plant.truth_normals[nearest[0]];
    Eigen::Vector3f mean = Eigen::Vector3f::Zero();
    for (int j : within) {
      if (plant.truth_labels[j] != label) continue;
      const Eigen::Vector3f n = plant.truth_normals[j];
      mean += n.dot(reference) < 0.0f ? -n : n;
    }
    const double error =
        std::acos(std::clamp(std::abs(static_cast<double>(c.normal.cast<float>().dot(mean.normalized()))), 0.0, 1.0)) *
        kRadToDeg;
    score.normal_errors_deg.push_back(error);
    if (error > kMaxNormalErrorDeg) {
      ++score.bad_normal;
      continue;
    }
    hit.insert(label);
  }
  size_t scored = 0, scored_hit = 0;
  for (size_t i = 0; i < plant.observed_area_m2.size(); ++i) {
    if (plant.observed_area_m2[i] <= kMinScoredLeafAreaM2) continue;
    ++scored;
    scored_hit += hit.count(static_cast<int>(i));
  }
  // Diagnostics: where the points of a missed leaf went (segments they are in, and what else those segments hold).
  pcl::KdTreeFLANN<pcl::PointXYZ> input_tree;
  input_tree.setInputCloud(plant.cloud.makeShared());
  std::map<int, std::map<int, size_t>> segment_parts;  // segment -> label -> voxels
  for (size_t k = 0; k < result.cloud->size(); ++k) {
    if (result.labels[k] < 0) continue;
    pcl::Indices nearest(1);
    std::vector<float> sqr(1);
    input_tree.nearestKSearch((*result.cloud)[k], 1, nearest, sqr);
    ++segment_parts[result.labels[k]][plant.labels[nearest[0]]];
  }
  for (size_t i = 0; i < plant.observed_area_m2.size(); ++i) {
    if (plant.observed_area_m2[i] <= kMinScoredLeafAreaM2 || hit.count(static_cast<int>(i))) continue;
    std::string where;
    for (const auto& [segment, parts] : segment_parts) {
      const auto it = parts.find(static_cast<int>(i));
      if (it == parts.end()) continue;
      size_t total = 0;
      for (const auto& [label, count] : parts) total += count;
      where += " seg" + std::to_string(segment) + ":" + std::to_string(it->second) + "/" + std::to_string(total);
    }
    float z_min = 1e9f, z_max = -1e9f;
    for (size_t k = 0; k < plant.truth_points.size(); ++k) {
      if (plant.truth_labels[k] != static_cast<int>(i)) continue;
      z_min = std::min(z_min, plant.truth_points[k].z());
      z_max = std::max(z_max, plant.truth_points[k].z());
    }
    std::printf("    missed leaf %zu: %.0f cm^2 seen, z %.3f..%.3f m; in segments (its voxels / all):%s\n", i,
                plant.observed_area_m2[i] * 1e4, z_min, z_max, where.empty() ? " none" : where.c_str());
  }
  score.scored_leaves += scored;
  score.scored_hit += scored_hit;
  score.coverage.push_back(scored ? static_cast<double>(scored_hit) / scored : 1.0);
  ++score.clouds;
  const CandidateRejections& r = result.rejected_candidates;
  std::printf(
      "  %s, noise %.1f mm: %zu points -> spacing %.2f mm noise %.2f mm, voxel %.2f mm, k %d, RMS limit %.2f mm; "
      "%zu segments (size %zu, shape %zu, soil %zu), %zu candidates, off leaf %zu; leaves %zu of %zu; "
      "rejected sv %zu, edge %zu, rough %zu, curved %zu, tilted %zu, round %zu; soil %s at %.3f m; %.0f ms\n",
      plant.description.c_str(), o.noise_m * 1e3, plant.cloud.size(), result.figures.spacing_m * 1e3,
      result.figures.noise_m * 1e3, result.parameters.voxel_size_m * 1e3, result.parameters.normal_neighbours,
      result.parameters.max_plane_rms_m * 1e3, result.segments.size(), result.rejected_clusters_size,
      result.rejected_clusters_shape, result.rejected_clusters_soil, result.candidates.size(),
      score.offLeaf() - off_before, scored_hit, scored, r.small_or_rough_supervoxel, r.near_edge, r.rough_patch,
      r.curved_patch, r.tilted, r.round_organ, result.figures.soil_found ? "found" : "not found",
      result.figures.soil_height_m, result.timings.total_ms);
}

void report(const std::string& what, const Score& s) {
  std::string parts;
  for (const auto& [part, count] : s.off_leaf) parts += " " + part + " " + std::to_string(count);
  std::vector<double> coverage = s.coverage;
  std::sort(coverage.begin(), coverage.end());
  std::printf(
      "%s: %zu clouds, %zu candidates, off leaf %zu (%s ), far %zu, normal > %.0f deg %zu, normal error median %.2f "
      "deg; leaves > 10 cm^2 with a candidate %zu of %zu (%.0f %%; per cloud min %.0f %%, median %.0f %%)\n",
      what.c_str(), s.clouds, s.candidates, s.offLeaf(), parts.c_str(), s.far, kMaxNormalErrorDeg, s.bad_normal,
      median(s.normal_errors_deg), s.scored_hit, s.scored_leaves,
      100.0 * s.scored_hit / std::max<size_t>(1, s.scored_leaves), coverage.empty() ? 0.0 : 100.0 * coverage.front(),
      100.0 * median(coverage));
}

void expectCoverage(const std::string& what, const Score& s) {
  report(what, s);
  EXPECT_EQ(s.offLeaf(), 0u) << what << ": candidates on stems, sheaths, petioles, pots, stakes or soil";
  ASSERT_GT(s.scored_leaves, 0u);
  EXPECT_GE(static_cast<double>(s.scored_hit), 0.8 * s.scored_leaves) << what;
}

void runCase(const CoarsePlantOptions& o, const LeafSegmenterConfig& config, Score& score) {
  const CoarsePlant plant = test::makeCoarsePlant(o);
  const auto result = LeafSegmenter(config).segment(plant.cloud);
  ASSERT_TRUE(result.ok()) << result.error();
  scorePlant(plant, o, *result, score);
}

const double kNoiseLevelsM[] = {0.0005, 0.001, 0.0015};
const double kSpacingsM[] = {0.0023, 0.0024, 0.0025, 0.0024};

TEST(LeafSegmenterCoarse, StrapLeavedPhotogrammetry) {
  Score score;
  for (unsigned seed : {1u, 2u, 3u, 4u}) {
    for (double noise : kNoiseLevelsM) {
      CoarsePlantOptions o;
      o.seed = seed;
      o.strap_leaves = true;
      o.spacing_m = kSpacingsM[seed - 1];
      o.noise_m = noise;
      runCase(o, autoConfig(), score);
    }
  }
  expectCoverage("strap-leaved, photogrammetry, --auto", score);
}

TEST(LeafSegmenterCoarse, BroadLeavedPhotogrammetry) {
  Score score;
  for (unsigned seed : {1u, 2u, 3u}) {
    for (double noise : kNoiseLevelsM) {
      CoarsePlantOptions o;
      o.seed = seed;
      o.strap_leaves = false;
      o.spacing_m = kSpacingsM[seed - 1];
      o.noise_m = noise;
      runCase(o, autoConfig(), score);
    }
  }
  expectCoverage("broad-leaved, photogrammetry, --auto", score);
}

TEST(LeafSegmenterCoarse, DepthCamera) {
  Score score;
  for (unsigned seed : {5u, 6u, 7u}) {
    for (bool strap : {true, false}) {
      CoarsePlantOptions o;
      o.seed = seed;
      o.strap_leaves = strap;
      o.sensor = CoarseSensor::kDepthCamera;
      o.spacing_m = 0.0025;
      o.noise_m = 0.001;
      runCase(o, autoConfig(), score);
    }
  }
  expectCoverage("Kinect-class depth camera, --auto", score);
}

}  // namespace
}  // namespace leaf_probe

namespace leaf_probe {
namespace {

// `segment_leaves --preset coarse` without --auto: the preset turns auto_resolution on itself.
TEST(LeafSegmenterCoarse, ExplicitPresetEqualsAutoOnNoisyData) {
  auto coarse = applyLeafSegmenterPreset(shippedConfig(), "coarse");
  ASSERT_TRUE(coarse.ok()) << coarse.error();
  EXPECT_TRUE(coarse->auto_resolution);
  EXPECT_EQ(coarse->preset, "coarse");
  CoarsePlantOptions o;
  o.seed = 8;
  const CoarsePlant plant = test::makeCoarsePlant(o);
  const auto by_preset = LeafSegmenter(*coarse).segment(plant.cloud);
  const auto by_auto = LeafSegmenter(autoConfig()).segment(plant.cloud);
  ASSERT_TRUE(by_preset.ok() && by_auto.ok());
  EXPECT_EQ(by_auto->parameters.preset, "coarse");
  EXPECT_EQ(by_preset->candidates.size(), by_auto->candidates.size());
  Score score;
  scorePlant(plant, o, *by_preset, score);
  expectCoverage("explicit --preset coarse", score);
}

// --auto keeps the paper's tests on clean data: low noise does not pick the coarse preset.
TEST(LeafSegmenterCoarse, AutoKeepsThePaperPipelineOnCleanData) {
  CoarsePlantOptions o;
  o.seed = 9;
  o.noise_m = 0.0001;
  o.floater_fraction = 0.0;
  const CoarsePlant plant = test::makeCoarsePlant(o);
  const auto result = LeafSegmenter(autoConfig()).segment(plant.cloud);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_TRUE(result->parameters.preset.empty());
  o.noise_m = 0.001;
  const auto noisy = LeafSegmenter(autoConfig()).segment(test::makeCoarsePlant(o).cloud);
  ASSERT_TRUE(noisy.ok()) << noisy.error();
  EXPECT_EQ(noisy->parameters.preset, "coarse");
  bool said = false;
  for (const auto& w : noisy->warnings) said |= w.find("'coarse' preset") != std::string::npos;
  EXPECT_TRUE(said) << "the switch to the coarse preset must be reported";
  // Without presets in the config, --auto derives the parameters as before.
  LeafSegmenterConfig no_presets = autoConfig();
  no_presets.presets.clear();
  const auto plain = LeafSegmenter(no_presets).segment(test::makeCoarsePlant(o).cloud);
  ASSERT_TRUE(plain.ok()) << plain.error();
  EXPECT_TRUE(plain->parameters.preset.empty());
}

TEST(LeafSegmenterCoarse, PresetsAreStrict) {
  const auto typo = loadLeafSegmenterConfig(YAML::Load("{presets: {coarse: {edge_neighbors: 16}}}"), "x.yaml");
  ASSERT_FALSE(typo.ok());
  EXPECT_NE(typo.error().find("leaf_segmentation.presets.coarse.edge_neighbors"), std::string::npos) << typo.error();
  const auto range = loadLeafSegmenterConfig(YAML::Load("{presets: {coarse: {organ_radius_m: -1}}}"), "x.yaml");
  EXPECT_FALSE(range.ok());
  EXPECT_FALSE(loadLeafSegmenterConfig(YAML::Load("{presets: [coarse]}"), "x.yaml").ok());
  EXPECT_FALSE(loadLeafSegmenterConfig(YAML::Load("{presets: {coarse: 3}}"), "x.yaml").ok());
  const auto unknown = applyLeafSegmenterPreset(shippedConfig(), "fine");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("coarse"), std::string::npos) << "the error lists the known presets";
  // Applied onto the config as the caller leaves it: a probe's footprint set before survives the preset.
  LeafSegmenterConfig base = shippedConfig();
  base.probe_footprint_m = 0.015;
  auto coarse = applyLeafSegmenterPreset(base, "coarse");
  ASSERT_TRUE(coarse.ok()) << coarse.error();
  EXPECT_DOUBLE_EQ(coarse->probe_footprint_m, 0.015);
  EXPECT_EQ(coarse->edge_neighbours, 16);
  EXPECT_GT(coarse->organ_radius_m, 0.0);
  EXPECT_GT(coarse->curvature_noise_z, 0.0);
  EXPECT_TRUE(coarse->project_target_to_patch);
  // The shipped default keeps the paper's tests.
  const LeafSegmenterConfig shipped = shippedConfig();
  EXPECT_EQ(shipped.edge_neighbours, 0);
  EXPECT_DOUBLE_EQ(shipped.organ_radius_m, 0.0);
  EXPECT_DOUBLE_EQ(shipped.curvature_noise_z, 0.0);
  EXPECT_FALSE(shipped.project_target_to_patch);
}

}  // namespace
}  // namespace leaf_probe
