#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/common/package_paths.h"

#include <gtest/gtest.h>
#include <pcl/kdtree/kdtree_flann.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <vector>

#include "../support/synthetic_plant.h"
#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {
namespace {

using test::SyntheticPlant;
using test::SyntheticPlantOptions;

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr double kMaxSurfaceDistanceM = 0.0005;
constexpr double kMinScoredLeafAreaM2 = 10e-4;  // 10 cm^2

// The defaults: pot rim, soil and stem are rejected by their shape, not by a position box.
LeafSegmenterConfig plantConfig(const SyntheticPlant&) { return LeafSegmenterConfig(); }

// The paper's pipeline needs the position box (segments above the pot rim only) to keep candidates off the pot.
LeafSegmenterConfig boxConfig(const SyntheticPlant& plant) {
  LeafSegmenterConfig config;
  config.segment_box_min_m = {-10.0, -10.0, plant.pot_centre.z() + 0.01};
  return config;
}

struct Score {
  std::vector<double> normal_errors_deg;
  size_t off_leaf = 0;
  size_t far_from_surface = 0;
  size_t scored_leaves = 0;
  size_t scored_leaves_with_candidate = 0;
  size_t candidates = 0;
};

// Scores candidates against the plant's ground truth: the raw sample nearest to the target gives the surface.
void scoreCandidates(const SyntheticPlant& plant, const LeafSegmentation& result, Score& score) {
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(plant.cloud.makeShared());
  std::set<int> leaves_hit;
  for (const auto& c : result.candidates) {
    ++score.candidates;
    pcl::Indices nearest(1);
    std::vector<float> sqr(1);
    tree.nearestKSearch(pcl::PointXYZ(c.position.x(), c.position.y(), c.position.z()), 1, nearest, sqr);
    const int label = plant.labels[nearest[0]];
    if (label < 0) {
      ++score.off_leaf;
      continue;
    }
    Eigen::Vector3d true_normal;
    const double distance = plant.leaves[label].distance(c.position, &true_normal);
    if (!(distance <= kMaxSurfaceDistanceM)) {
      ++score.far_from_surface;
      continue;
    }
    leaves_hit.insert(label);
    score.normal_errors_deg.push_back(std::acos(std::clamp(c.normal.dot(true_normal), -1.0, 1.0)) * kRadToDeg);
  }
  for (size_t i = 0; i < plant.leaves.size(); ++i) {
    if (plant.visible_area_m2[i] <= kMinScoredLeafAreaM2) continue;
    ++score.scored_leaves;
    if (leaves_hit.count(static_cast<int>(i))) ++score.scored_leaves_with_candidate;
  }
}

double percentile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  return values[static_cast<size_t>(std::floor(q * (values.size() - 1)))];
}

void expectGroundTruth(const Score& score) {
  ASSERT_GT(score.candidates, 0u);
  ASSERT_FALSE(score.normal_errors_deg.empty());
  std::printf(
      "candidates %zu (off leaf %zu, > 0.5 mm %zu), normal error median %.3f p95 %.3f max %.3f deg, "
      "leaves > 10 cm^2 with a candidate %zu of %zu\n",
      score.candidates, score.off_leaf, score.far_from_surface, percentile(score.normal_errors_deg, 0.5),
      percentile(score.normal_errors_deg, 0.95), percentile(score.normal_errors_deg, 1.0),
      score.scored_leaves_with_candidate, score.scored_leaves);
  EXPECT_EQ(score.off_leaf, 0u) << "candidates on the stem or the pot";
  EXPECT_EQ(score.far_from_surface, 0u) << "candidates more than 0.5 mm from their leaf";
  ASSERT_FALSE(score.normal_errors_deg.empty());
  EXPECT_LE(percentile(score.normal_errors_deg, 0.5), 1.0);
  EXPECT_LE(percentile(score.normal_errors_deg, 0.95), 3.0);
  ASSERT_GT(score.scored_leaves, 0u);
  EXPECT_GE(static_cast<double>(score.scored_leaves_with_candidate), 0.9 * score.scored_leaves)
      << score.scored_leaves_with_candidate << " of " << score.scored_leaves << " leaves > 10 cm^2 have a candidate";
}

TEST(LeafSegmenter, MaizeLikePlantsMatchGroundTruth) {
  Score score;
  for (unsigned seed : {1u, 2u, 3u}) {
    SyntheticPlantOptions options;
    options.seed = seed;
    options.narrow_leaves = 7;
    options.broad_leaves = 0;
    const SyntheticPlant plant = test::makeSyntheticPlant(options);
    const auto result = LeafSegmenter(plantConfig(plant)).segment(plant.cloud);
    ASSERT_TRUE(result.ok()) << result.error();
    EXPECT_FALSE(result->segments.empty()) << result->empty_reason;
    scoreCandidates(plant, *result, score);
  }
  expectGroundTruth(score);
}

TEST(LeafSegmenter, BroadLeafPlantsMatchGroundTruth) {
  Score score;
  for (unsigned seed : {11u, 12u}) {
    SyntheticPlantOptions options;
    options.seed = seed;
    options.narrow_leaves = 2;
    options.broad_leaves = 5;
    options.spacing_m = 0.0008;
    const SyntheticPlant plant = test::makeSyntheticPlant(options);
    const auto result = LeafSegmenter(plantConfig(plant)).segment(plant.cloud);
    ASSERT_TRUE(result.ok()) << result.error();
    scoreCandidates(plant, *result, score);
  }
  expectGroundTruth(score);
}

TEST(LeafSegmenter, SegmentsAreConsistent) {
  SyntheticPlantOptions options;
  options.seed = 5;
  const SyntheticPlant plant = test::makeSyntheticPlant(options);
  const LeafSegmenterConfig config = boxConfig(plant);  // the position box stays available
  const auto result = LeafSegmenter(config).segment(plant.cloud);
  ASSERT_TRUE(result.ok()) << result.error();
  ASSERT_EQ(result->labels.size(), result->cloud->size());
  size_t labelled = 0;
  for (const auto& segment : result->segments) {
    EXPECT_GE(segment.points, static_cast<size_t>(config.minClusterPoints()));
    EXPECT_LE(segment.points, static_cast<size_t>(config.maxClusterPoints()));
    EXPECT_NEAR(segment.area_m2, segment.points * 1e-6, 1e-12);
    EXPECT_GT(segment.centroid.z(), plant.pot_centre.z() + 0.01);
    for (int i : segment.indices) EXPECT_EQ(result->labels[i], static_cast<int>(segment.id));
    labelled += segment.points;
  }
  EXPECT_EQ(labelled, static_cast<size_t>(
                          std::count_if(result->labels.begin(), result->labels.end(), [](int l) { return l >= 0; })));
  EXPECT_GT(result->rejected_clusters_size + result->rejected_clusters_position, 0u) << "the pot must be rejected";
  for (const auto& c : result->candidates) {
    EXPECT_LT(c.rms_m, config.max_plane_rms_m);
    EXPECT_LT(c.patch_rms_m, config.max_plane_rms_m);
    EXPECT_GE(c.patch_radius_m, config.patchRadius());
    EXPECT_GE(c.edge_distance_m, config.patchRadius());
    EXPECT_LE(c.patch_curvature_per_m, config.max_patch_curvature_per_m);
    EXPECT_NEAR(c.normal.norm(), 1.0, 1e-9);
    EXPECT_GT(c.normal.z(), 0.0);
    EXPECT_LT(c.segment, result->segments.size());
  }
  EXPECT_GT(result->timings.total_ms, 0.0);
}

TEST(LeafSegmenter, PlainPclPipelineFindsTheSameSegments) {
  SyntheticPlantOptions options;
  options.seed = 7;
  const SyntheticPlant plant = test::makeSyntheticPlant(options);
  LeafSegmenterConfig config = boxConfig(plant);
  config.reject_narrow_segments = false;  // the paper's pipeline has no shape filter
  const auto plain = segmentLeavesPlainPcl(plant.cloud, config);
  ASSERT_TRUE(plain.ok()) << plain.error();
  ASSERT_GE(plain->segments.size(), 5u);
  Score score;
  scoreCandidates(plant, *plain, score);
  EXPECT_EQ(score.off_leaf, 0u);

  // Ours differs from PCL in its normals (double precision PCA, and by default the voxel-adjacency neighbours),
  // so segment borders may move by a few points; the segments themselves are the same.
  for (bool exact : {true, false}) {
    config.exact_neighbours = exact;
    const auto ours = LeafSegmenter(config).segment(plant.cloud);
    ASSERT_TRUE(ours.ok());
    ASSERT_EQ(ours->segments.size(), plain->segments.size()) << "exact " << exact;
    std::multiset<size_t> ours_sizes, plain_sizes;
    for (const auto& s : ours->segments) ours_sizes.insert(s.points);
    for (const auto& s : plain->segments) plain_sizes.insert(s.points);
    for (auto a = ours_sizes.begin(), p = plain_sizes.begin(); a != ours_sizes.end(); ++a, ++p) {
      EXPECT_NEAR(static_cast<double>(*a), static_cast<double>(*p), 0.05 * *p) << "exact " << exact;
    }
  }
}

TEST(LeafSegmenter, CoarserResolutionNeedsOnlyAConfigChange) {
  SyntheticPlantOptions options;
  options.seed = 21;
  options.spacing_m = 0.001;
  const SyntheticPlant plant = test::makeSyntheticPlant(options);
  for (double voxel : {0.002, 0.003}) {
    LeafSegmenterConfig config = plantConfig(plant);
    config.voxel_size_m = voxel;
    config.sv_voxel_resolution_m = voxel;
    const auto result = LeafSegmenter(config).segment(plant.cloud);
    ASSERT_TRUE(result.ok()) << result.error();
    Score score;
    scoreCandidates(plant, *result, score);
    EXPECT_GT(score.candidates, 3u) << "voxel " << voxel << ": " << result->empty_reason;
    EXPECT_EQ(score.off_leaf, 0u) << "voxel " << voxel;
    EXPECT_EQ(score.far_from_surface, 0u) << "voxel " << voxel;
  }
}

TEST(LeafSegmenter, ClusterSizesScaleWithTheVoxelArea) {
  LeafSegmenterConfig config;
  EXPECT_EQ(config.minClusterPoints(), 1000);
  EXPECT_EQ(config.maxClusterPoints(), 10000);
  config.voxel_size_m = 0.002;
  EXPECT_EQ(config.minClusterPoints(), 250);
  EXPECT_EQ(config.maxClusterPoints(), 2500);
}

TEST(LeafSegmenter, EmptyAndInvalidCloudsAreErrors) {
  const LeafSegmenter segmenter{LeafSegmenterConfig()};
  pcl::PointCloud<pcl::PointXYZ> cloud;
  auto result = segmenter.segment(cloud);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.error().find("empty"), std::string::npos) << result.error();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (int i = 0; i < 100; ++i) cloud.push_back(pcl::PointXYZ(nan, 0.0f, i % 2 ? inf : nan));
  result = segmenter.segment(cloud);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.error().find("invalid"), std::string::npos) << result.error();
}

pcl::PointCloud<pcl::PointXYZ> flatPatch(double size, double spacing, double scale) {
  // Samples at voxel centres (a lattice on the voxel borders would alias into merged and empty voxels).
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (double x = 0.5 * spacing; x < size; x += spacing) {
    for (double y = 0.5 * spacing; y < size; y += spacing) {
      cloud.push_back(pcl::PointXYZ(x * scale, y * scale, (0.2 + 0.01 * x) * scale));
    }
  }
  return cloud;
}

TEST(LeafSegmenter, MillimetreCloudsAreDetected) {
  const LeafSegmenter segmenter{LeafSegmenterConfig()};
  SyntheticPlantOptions options;
  options.spacing_m = 0.001;
  pcl::PointCloud<pcl::PointXYZ> plant = test::makeSyntheticPlant(options).cloud;
  for (auto& p : plant) p.getVector3fMap() *= 1000.0f;
  auto result = segmenter.segment(plant);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.error().find("millimetres"), std::string::npos) << result.error();
  // Far from the origin (e.g. a wrong frame or unit): refused before any voxel index can overflow.
  pcl::PointCloud<pcl::PointXYZ> far = flatPatch(0.02, 0.001, 1.0);
  for (auto& p : far) p.x += 5e6f;
  result = segmenter.segment(far);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.error().find("from the origin"), std::string::npos) << result.error();
  // A small object: 15 mm across, so only the spacing (1 unit) gives the scale away.
  result = segmenter.segment(flatPatch(0.015, 0.001, 1000.0));
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.error().find("millimetres"), std::string::npos) << result.error();
}

TEST(LeafSegmenter, DegenerateCloudsNeverCrash) {
  const LeafSegmenter segmenter{LeafSegmenterConfig()};
  pcl::PointCloud<pcl::PointXYZ> same;
  for (int i = 0; i < 5000; ++i) same.push_back(pcl::PointXYZ(0.8f, 0.1f, -0.2f));
  auto result = segmenter.segment(same);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_TRUE(result->segments.empty());
  EXPECT_FALSE(result->empty_reason.empty());
  pcl::PointCloud<pcl::PointXYZ> line;  // collinear: no plane anywhere
  for (int i = 0; i < 3000; ++i) line.push_back(pcl::PointXYZ(0.5f + 0.0005f * i, 0.0f, 0.0f));
  result = segmenter.segment(line);
  ASSERT_TRUE(result.ok()) << result.error();
  for (const auto& c : result->candidates) EXPECT_TRUE(c.normal.allFinite() && c.position.allFinite());
  EXPECT_TRUE(!result->empty_reason.empty() || !result->candidates.empty());
  pcl::PointCloud<pcl::PointXYZ> sparse;  // isolated points 3 cm apart
  for (int i = 0; i < 20; ++i) {
    for (int j = 0; j < 20; ++j) sparse.push_back(pcl::PointXYZ(0.03f * i, 0.03f * j, 0.0f));
  }
  result = segmenter.segment(sparse);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_TRUE(result->segments.empty());
  EXPECT_FALSE(result->warnings.empty()) << "spacing far coarser than the voxel size must be reported";
}

TEST(LeafSegmenter, NothingToFindComesWithAReason) {
  const LeafSegmenter segmenter{LeafSegmenterConfig()};
  // 20 x 20 mm at 1 mm: 400 points, below the 1000-point minimum segment.
  auto result = segmenter.segment(flatPatch(0.02, 0.001, 1.0));
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_TRUE(result->segments.empty());
  EXPECT_NE(result->empty_reason.find("no leaf segment"), std::string::npos) << result->empty_reason;
  // A flat 60 x 60 mm sheet is one valid segment with candidates.
  result = segmenter.segment(flatPatch(0.06, 0.001, 1.0));
  ASSERT_TRUE(result.ok()) << result.error();
  ASSERT_EQ(result->segments.size(), 1u) << result->empty_reason;
  EXPECT_FALSE(result->candidates.empty()) << result->empty_reason;
  EXPECT_TRUE(result->empty_reason.empty());
}

// A pot's outer wall seen without its soil: half a cylinder of 70 mm radius, 40 mm tall, leaning in by 8 degrees
// towards its foot as pots taper, 1 mm samples with 0.05 mm noise (the profilometer's). Every normal is ~82 deg from
// up, so only patches tipped by the noise pass the 75 deg tilt test: the segment is a wall and holds no candidate. An
// erect blade bending gently from 88 to 48 deg is steep over most of its surface but not all over: kept, with
// candidates on its flatter part only.
TEST(LeafSegmenter, AWallIsNotALeafButAnErectLeafIs) {
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.0f, 0.00005f);
  pcl::PointCloud<pcl::PointXYZ> wall;
  const double taper = std::tan(8.0 * M_PI / 180.0);
  for (double z = 0.0; z < 0.04; z += 0.001) {
    const double r = 0.07 - taper * (0.04 - z);
    for (double phi = 0.0; phi < M_PI; phi += 0.001 / r) {
      wall.push_back(pcl::PointXYZ(static_cast<float>(r * std::cos(phi)) + noise(rng),
                                   static_cast<float>(r * std::sin(phi)) + noise(rng),
                                   static_cast<float>(z) + noise(rng)));
    }
  }
  const LeafSegmenter segmenter{LeafSegmenterConfig()};
  auto result = segmenter.segment(wall);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_TRUE(result->segments.empty()) << result->segments.size() << " segment(s)";
  EXPECT_TRUE(result->candidates.empty());
  EXPECT_GE(result->rejected_clusters_shape, 1u);

  pcl::PointCloud<pcl::PointXYZ> blade;
  // Along the blade (100 mm): its angle from the horizontal falls from 88 deg as 88 - 40 u^2 (u = 0..1), so the
  // lower 57 % is steeper than 75 deg, and it bends gently enough to stay one segment.
  constexpr double kLengthM = 0.1, kStepM = 0.001;
  double y = 0.0, z = 0.0;
  for (double s = 0.0; s < kLengthM; s += kStepM) {
    const double u = s / kLengthM, angle = (88.0 - 40.0 * u * u) * M_PI / 180.0;
    for (double x = 0.0; x < 0.06; x += kStepM) {
      blade.push_back(pcl::PointXYZ(static_cast<float>(x) + noise(rng), static_cast<float>(y) + noise(rng),
                                    static_cast<float>(z) + noise(rng)));
    }
    y += kStepM * std::cos(angle);
    z += kStepM * std::sin(angle);
  }
  const double steep_end_z = [&] {  // height where the blade is 75 deg steep
    double h = 0.0;
    for (double s = 0.0; s < kLengthM; s += kStepM) {
      const double u = s / kLengthM, angle = 88.0 - 40.0 * u * u;
      if (angle < 75.0) break;
      h += kStepM * std::sin(angle * M_PI / 180.0);
    }
    return h;
  }();
  result = segmenter.segment(blade);
  ASSERT_TRUE(result.ok()) << result.error();
  ASSERT_EQ(result->segments.size(), 1u) << result->empty_reason;
  ASSERT_FALSE(result->candidates.empty()) << result->empty_reason;
  for (const ProbeTarget& c : result->candidates) {
    EXPECT_GT(c.position.z(), steep_end_z - 0.005) << "a candidate on the steep part";
  }
  EXPECT_GT(result->rejected_candidates.tilted, 0u);  // the steep part's supervoxels
}

// A flat strip 30 mm wide: a 15 mm footprint (patch radius 9.5 mm) fits along its middle, a 30 mm one does not;
// the same strip tilted 80 degrees from the horizontal faces away from a probe coming from above.
pcl::PointCloud<pcl::PointXYZ> strip(double width, double tilt_rad) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (double x = 0.0005; x < 0.12; x += 0.001) {
    for (double y = 0.0005; y < width; y += 0.001) {
      cloud.push_back(pcl::PointXYZ(0.5f + static_cast<float>(x), static_cast<float>(y * std::cos(tilt_rad)),
                                    static_cast<float>(0.1 + y * std::sin(tilt_rad))));
    }
  }
  return cloud;
}

TEST(LeafSegmenter, ProbeFootprintDecidesWhereCandidatesFit) {
  LeafSegmenterConfig config;
  auto result = LeafSegmenter(config).segment(strip(0.03, 0.0));
  ASSERT_TRUE(result.ok()) << result.error();
  ASSERT_EQ(result->segments.size(), 1u) << result->empty_reason;
  EXPECT_NEAR(result->segments[0].width_m, 0.03 * 4.0 / std::sqrt(12.0), 0.002);  // 4 sigma of a uniform width
  ASSERT_FALSE(result->candidates.empty()) << result->empty_reason;
  double previous = std::numeric_limits<double>::infinity();
  for (const auto& c : result->candidates) {
    EXPECT_GE(c.edge_distance_m, config.patchRadius());
    EXPECT_NEAR(c.position.y(), 0.015, 0.015 - config.patchRadius() + 0.001) << "inside the strip by the radius";
    EXPECT_LE(c.score, previous) << "ranked by score";
    previous = c.score;
  }
  config.probe_footprint_m = 0.03;
  result = LeafSegmenter(config).segment(strip(0.03, 0.0));
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_TRUE(result->candidates.empty()) << "a 30 mm footprint plus margin does not fit on a 30 mm strip";
  EXPECT_FALSE(result->empty_reason.empty());
  config = LeafSegmenterConfig();
  // Tilted 80 degrees all over, the strip is a wall: no segment, no candidate. A blade steep over only part of it
  // keeps its segment and loses the steep part's candidates to the tilt test (AWallIsNotALeafButAnErectLeafIs).
  result = LeafSegmenter(config).segment(strip(0.05, 80.0 * M_PI / 180.0));
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_TRUE(result->candidates.empty());
  EXPECT_TRUE(result->segments.empty());
  EXPECT_GT(result->rejected_clusters_shape, 0u);
}

TEST(LeafSegmenter, TheSpotTesterReproducesEveryCandidateOfTheSegmenter) {
  // The test at any point is the segmenter's own: at each candidate's position it gives that candidate, field by
  // field (a plant with stem, pot and leaves of both kinds: edges, curvature and rough patches all take part).
  SyntheticPlantOptions options;
  options.seed = 11;
  options.narrow_leaves = 3;
  options.broad_leaves = 3;
  const SyntheticPlant plant = test::makeSyntheticPlant(options);
  const auto result = LeafSegmenter(plantConfig(plant)).segment(plant.cloud);
  ASSERT_TRUE(result.ok()) << result.error();
  ASSERT_TRUE(result->spot_tester);
  ASSERT_GT(result->candidates.size(), 5u);
  const ProbeSpotTester& tester = *result->spot_tester;
  for (const ProbeTarget& c : result->candidates) {
    const ProbeSpotTester::Spot spot = tester.test(c.segment, c.position);
    ASSERT_TRUE(spot.target) << toString(spot.rejection);
    EXPECT_EQ(spot.target->position, c.position);
    EXPECT_EQ(spot.target->normal, c.normal);
    EXPECT_EQ(spot.target->patch_rms_m, c.patch_rms_m);
    EXPECT_EQ(spot.target->patch_radius_m, c.patch_radius_m);
    EXPECT_EQ(spot.target->edge_distance_m, c.edge_distance_m);
    EXPECT_EQ(spot.target->score, c.score);
    EXPECT_EQ(spot.target->segment, c.segment);
  }
  // Off every segment (the pot's centre, below the leaves), and on another segment's point.
  EXPECT_EQ(tester.test(result->candidates[0].segment, plant.pot_centre).rejection, SpotRejection::kOffSegment);
  const ProbeTarget& a = result->candidates[0];
  const auto other = std::find_if(result->candidates.begin(), result->candidates.end(),
                                  [&](const ProbeTarget& c) { return c.segment != a.segment; });
  ASSERT_NE(other, result->candidates.end());
  EXPECT_EQ(tester.test(a.segment, other->position).rejection, SpotRejection::kOffSegment);
}

// Another process's answer (the leaf_segmenter node's) carries no spot tester: rebuilt from the answer's cloud,
// labels, segments, figures and parameters it tests every spot as the segmenter's own, with auto resolution too.
TEST(LeafSegmenter, TheSpotTesterOfAReceivedSegmentationIsTheSegmentersOwn) {
  SyntheticPlantOptions options;
  options.seed = 23;
  options.narrow_leaves = 2;
  options.broad_leaves = 4;
  const SyntheticPlant plant = test::makeSyntheticPlant(options);
  for (const bool auto_resolution : {false, true}) {
    LeafSegmenterConfig config = plantConfig(plant);
    config.auto_resolution = auto_resolution;
    const LeafSegmenter segmenter(config);
    const auto result = segmenter.segment(plant.cloud);
    ASSERT_TRUE(result.ok()) << result.error();
    ASSERT_TRUE(result->spot_tester);
    ASSERT_GT(result->segments.size(), 3u);
    LeafSegmentation received = *result;  // what fromRos(SegmentLeaves) gives: everything but the tester
    received.spot_tester.reset();
    auto rebuilt = segmenter.spotTesterFor(received);
    ASSERT_TRUE(rebuilt.ok()) << rebuilt.error();
    const ProbeSpotTester& own = *result->spot_tester;
    const ProbeSpotTester& theirs = **rebuilt;
    EXPECT_EQ(theirs.patchRadius(), own.patchRadius());
    size_t tested = 0, candidates = 0;
    for (const LeafSegmentInfo& segment : result->segments) {
      for (size_t k = 0; k < segment.indices.size(); k += 7) {
        const Eigen::Vector3d p = (*result->cloud)[segment.indices[k]].getVector3fMap().cast<double>();
        const ProbeSpotTester::Spot a = own.test(segment.id, p), b = theirs.test(segment.id, p);
        ++tested;
        ASSERT_EQ(a.rejection, b.rejection) << "segment " << segment.id << " point " << k;
        ASSERT_EQ(a.target.has_value(), b.target.has_value());
        if (!a.target) continue;
        ++candidates;
        EXPECT_EQ(a.target->position, b.target->position);
        EXPECT_EQ(a.target->normal, b.target->normal);
        EXPECT_EQ(a.target->edge_distance_m, b.target->edge_distance_m);
        EXPECT_EQ(a.target->score, b.target->score);
      }
    }
    EXPECT_GT(tested, 100u);
    EXPECT_GT(candidates, 10u);
  }
}

TEST(LeafSegmenter, AReceivedSegmentationOfAnotherConfigurationGetsNoSpotTester) {
  SyntheticPlantOptions options;
  options.seed = 23;
  const SyntheticPlant plant = test::makeSyntheticPlant(options);
  const LeafSegmenterConfig config = plantConfig(plant);
  const auto result = LeafSegmenter(config).segment(plant.cloud);
  ASSERT_TRUE(result.ok()) << result.error();
  LeafSegmentation received = *result;
  received.spot_tester.reset();
  LeafSegmenterConfig other = config;
  other.max_plane_rms_m *= 2.0;
  auto refused = LeafSegmenter(other).spotTesterFor(received);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("max_plane_rms_m"), std::string::npos) << refused.error();
  // An answer whose labels do not fit its cloud, or without a cloud.
  LeafSegmentation broken = received;
  broken.labels.pop_back();
  EXPECT_FALSE(LeafSegmenter(config).spotTesterFor(broken).ok());
  broken = received;
  broken.cloud.reset();
  EXPECT_FALSE(LeafSegmenter(config).spotTesterFor(broken).ok());
}

TEST(LeafSegmenter, CandidatesAroundASpotCoverTheLeafNearestFirstAndKeepOffItsEdge) {
  LeafSegmenterConfig config;
  const auto result = LeafSegmenter(config).segment(strip(0.03, 0.0));
  ASSERT_TRUE(result.ok()) << result.error();
  ASSERT_EQ(result->segments.size(), 1u);
  const ProbeSpotTester& tester = *result->spot_tester;
  const double radius = tester.patchRadius();
  EXPECT_DOUBLE_EQ(radius, config.patchRadius());
  // A spot on the edge is rejected there; one a patch radius and more inside is a candidate at the spot.
  const uint32_t id = result->segments[0].id;
  EXPECT_EQ(tester.test(id, Eigen::Vector3d(0.56, 0.0005, 0.1)).rejection, SpotRejection::kNearEdge);
  const Eigen::Vector3d inside(0.5605, 0.0085, 0.1);
  const ProbeSpotTester::Spot at = tester.test(id, inside);
  ASSERT_TRUE(at.target) << toString(at.rejection);
  EXPECT_LT((at.target->position - inside).norm(), 1e-6);
  EXPECT_NEAR(at.target->normal.z(), 1.0, 1e-6);
  ProbeSpotTester::AroundCounts counts;
  const auto around = tester.candidatesAround(id, inside, radius, 1.0, &counts);
  ASSERT_FALSE(around.empty());
  EXPECT_LT((around.front().position - inside).norm(), 1e-6) << "the spot itself first";
  // Nearest first, a patch radius apart, inside the strip by the radius, and across the whole 120 x 30 mm strip:
  // about (120 - 2 r) x (30 - 2 r) / (r^2 sqrt(3) / 2) spots pass, on a hexagon-like packing at best.
  double previous = 0.0;
  double farthest_x = 0.0;
  for (size_t k = 0; k < around.size(); ++k) {
    const double r = (around[k].position - inside).norm();
    EXPECT_GE(r + 1e-9, previous);
    previous = r;
    EXPECT_GE(around[k].edge_distance_m, radius);
    EXPECT_GE(around[k].position.y(), radius - 1e-6);
    EXPECT_LE(around[k].position.y(), 0.03 - radius + 1e-6);
    for (size_t j = 0; j < k; ++j) EXPECT_GE((around[k].position - around[j].position).norm(), radius - 1e-9);
    farthest_x = std::max(farthest_x, around[k].position.x());
  }
  EXPECT_GT(farthest_x, 0.5 + 0.12 - 2.0 * radius) << "to the strip's far end";
  EXPECT_EQ(counts.passed, around.size());
  EXPECT_GT(counts.spots, counts.passed) << "the spots near the edge are tested and rejected";
  EXPECT_GT(counts.rejected[SpotRejection::kNearEdge], 0u);
  EXPECT_GT(around.size(), 30u);
}

TEST(LeafSegmenter, ShippedConfigLoadsAndTyposFail) {
  auto yaml = loadYamlFile(packageDir() + "/config/perception.yaml");
  ASSERT_TRUE(yaml.ok()) << yaml.error();
  auto config = loadLeafSegmenterConfig((*yaml)["leaf_segmentation"], "config/perception.yaml");
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->rg_neighbours, 6);
  EXPECT_DOUBLE_EQ(config->rg_smoothness_deg, 7.0);
  EXPECT_DOUBLE_EQ(config->sv_seed_resolution_m, 0.02);
  EXPECT_FALSE(config->sv_use_single_camera_transform);
  const auto bad = loadLeafSegmenterConfig(YAML::Load("{rg_neighbors: 6}"), "x.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("rg_neighbors"), std::string::npos) << bad.error();
  const auto range = loadLeafSegmenterConfig(YAML::Load("{max_plane_rms_m: -1}"), "x.yaml");
  EXPECT_FALSE(range.ok());
}

}  // namespace
}  // namespace leaf_probe
