// Scene-based ground truth: the simulated chamber (sim area: Embree scenes, profilometer model) is swept plant by
// plant like the real system does (speed profile, Eq. 1 + 2), assembled by SweepAssembler, segmented by
// LeafSegmenter with the shipped config, and every candidate is scored against the scene's true surfaces.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <tuple>

#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/sim/ground_truth.h"
#include "leaf_probe/sim/profilometer_model.h"
#include "leaf_probe/sim/ray_caster.h"
#include "leaf_probe/sim/scene.h"

namespace leaf_probe {
namespace {

constexpr double kSweepSpeedMps = 0.4;  // faster than the paper's 0.1 m/s to keep the test short; 0.2 mm/line
constexpr double kSweepAccelMps2 = 4.0;
constexpr double kStandOffM = 0.17;      // scanner above the canopy top (range 0.155..0.445 m)
constexpr double kStripOffsetM = 0.075;  // three parallel strips cover the plant across the 0.11..0.24 m line
constexpr double kMaxSurfaceDistanceM = 0.0005;
constexpr double kMinScoredLeafAreaM2 = 10e-4;
constexpr double kRadToDeg = 180.0 / M_PI;
// The scene's leaves are sheets of 18 x 7 quads, so single facet normals jump by degrees between neighbours; the
// reference normal is the mean facet normal over a probe-sized disc (radius 6 mm) around the target.
constexpr double kFootprintRadiusM = 0.006;

struct Config {
  SweepAssemblerConfig sweep;
  LeafSegmenterConfig segmenter;
};

Config shippedConfig() {
  const std::string path = packageDir() + "/config/perception.yaml";
  auto yaml = loadYamlFile(path);
  EXPECT_TRUE(yaml.ok());
  auto sweep = loadSweepAssemblerConfig((*yaml)["sweep_assembly"], path);
  auto segmenter = loadLeafSegmenterConfig((*yaml)["leaf_segmentation"], path);
  EXPECT_TRUE(sweep.ok() && segmenter.ok());
  return {*sweep, *segmenter};
}

struct SceneScore {
  size_t candidates = 0, off_leaf = 0, far = 0, scored_leaves = 0, scored_hit = 0, segments = 0;
  std::vector<double> normal_errors_deg;        // against the footprint mean normal
  std::vector<double> facet_normal_errors_deg;  // against the single facet under the target
  std::vector<std::string> missed;
};

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[static_cast<size_t>(std::floor(q * (v.size() - 1)))];
}

// Sweeps every plant of the scene, segments it and scores the candidates.
SceneScore scoreScene(const std::string& name, int max_cluster_points_at_1mm, bool test_scene) {
  SceneScore score;
  auto scene_config =
      loadSceneFile(test_scene ? packageDir() + "/test/data/scenes/" + name + ".yaml" : sceneFilePath(name));
  EXPECT_TRUE(scene_config.ok()) << scene_config.error();
  auto scene = buildScene(*scene_config);
  EXPECT_TRUE(scene.ok()) << scene.error();
  auto caster = RayCaster::create(scene->mesh);
  auto truth = GroundTruth::create(*scene, true);
  EXPECT_TRUE(caster.ok() && truth.ok());
  Config config = shippedConfig();
  config.segmenter.rg_max_cluster_points_at_1mm = max_cluster_points_at_1mm;
  const SweepAssembler assembler(config.sweep);
  const LeafSegmenter segmenter(config.segmenter);
  ProfilometerModel profilometer(ProfilometerConfig{}, **caster);

  for (int plant = 0; plant < scene->plant_count; ++plant) {
    // Plant box from its triangles (the Kinect stage would give it).
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9f), hi = Eigen::Vector3f::Constant(-1e9f);
    for (size_t t = 0; t < scene->mesh.triangles.size(); ++t) {
      const SurfaceLabel& label = scene->labels[scene->mesh.triangle_labels[t]];
      if (label.plant != plant || (label.kind != SurfaceKind::kLeaf && label.kind != SurfaceKind::kStem)) continue;
      for (int k = 0; k < 3; ++k) {
        lo = lo.cwiseMin(scene->mesh.vertices[scene->mesh.triangles[t][k]]);
        hi = hi.cwiseMax(scene->mesh.vertices[scene->mesh.triangles[t][k]]);
      }
    }
    // Visible leaf area per label: occupied 1 mm voxels of the true hits.
    std::map<LabelId, std::set<std::tuple<int, int, int>>> visible;
    pcl::PointCloud<pcl::PointXYZ> merged;
    const double centre_y = 0.5 * (lo.y() + hi.y());
    for (double offset : {-kStripOffsetM, 0.0, kStripOffsetM}) {
      SweepMotion motion;
      motion.T_base_flange_start.linear() = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();  // flange z down
      motion.direction_base = Eigen::Vector3d::UnitX();
      motion.length_m = hi.x() - lo.x() + 0.02;
      motion.speed_mps = kSweepSpeedMps;
      motion.accel_mps2 = motion.decel_mps2 = kSweepAccelMps2;
      // Flange placed so the scanner starts 1 cm before the plant box, kStandOffM above its top.
      const Isometry T_flange_scanner = config.sweep.T_flange_scanner;
      const Eigen::Vector3d scanner_start(lo.x() - 0.01, centre_y + offset, hi.z() + kStandOffM);
      motion.T_base_flange_start.translation() =
          scanner_start - motion.T_base_flange_start.linear() * T_flange_scanner.translation();
      std::vector<ScanProfile> profiles;
      const int lines = static_cast<int>(std::ceil(sweepDuration(motion) * config.sweep.scan_rate_hz));
      for (int n = 0; n < lines; ++n) {
        const double t = n / config.sweep.scan_rate_hz;
        Isometry T_base_flange = motion.T_base_flange_start;
        T_base_flange.pretranslate(sweepDisplacement(motion, t) * motion.direction_base);
        const Isometry T_base_scanner = T_base_flange * T_flange_scanner;
        ProfileLine line = profilometer.scan(T_base_scanner);
        for (size_t i = 0; i < line.points.size(); ++i) {
          if (line.labels[i] < 0) continue;
          const Eigen::Vector3d p = T_base_scanner * line.points[i].cast<double>();
          visible[static_cast<LabelId>(line.labels[i])].insert({static_cast<int>(std::floor(p.x() * 1000)),
                                                                static_cast<int>(std::floor(p.y() * 1000)),
                                                                static_cast<int>(std::floor(p.z() * 1000))});
        }
        profiles.push_back({n, t, std::move(line.points)});
      }
      auto assembled = assembler.assemble(profiles, motion);
      EXPECT_TRUE(assembled.ok()) << assembled.error();
      if (assembled.ok()) merged += *assembled->cloud;
    }
    auto result = segmenter.segment(merged);
    EXPECT_TRUE(result.ok()) << name << " plant " << plant << ": " << result.error();
    if (!result.ok()) continue;
    if (test_scene) {
      // For comparison (not asserted): the paper's pipeline (plain PCL) on the same cloud.
      auto plain = segmentLeavesPlainPcl(merged, config.segmenter);
      if (plain.ok()) {
        size_t off = 0;
        for (const auto& c : plain->candidates) {
          const SurfaceQuery q = (*truth)->closest(c.position, 0.05);
          off += !q.found || scene->labels[q.label].kind != SurfaceKind::kLeaf;
        }
        std::printf("  plant %d: paper's pipeline %zu candidates, %zu off leaf; ours %zu\n", plant,
                    plain->candidates.size(), off, result->candidates.size());
      }
    }
    score.segments += result->segments.size();
    const CandidateRejections& rc = result->rejected_candidates;
    std::printf(
        "  %s plant %d: soil %s at %.3f m; clusters rejected: size %zu, soil %zu, shape %zu; supervoxels "
        "rejected: small/rough %zu, near edge %zu, rough patch %zu, curved %zu, tilted %zu\n",
        name.c_str(), plant, result->figures.soil_found ? "found" : "not found", result->figures.soil_height_m,
        result->rejected_clusters_size, result->rejected_clusters_soil, result->rejected_clusters_shape,
        rc.small_or_rough_supervoxel, rc.near_edge, rc.rough_patch, rc.curved_patch, rc.tilted);
    std::set<LabelId> hit;
    for (const auto& c : result->candidates) {
      ++score.candidates;
      const SurfaceQuery q = (*truth)->closest(c.position, 0.05);
      if (!q.found || scene->labels[q.label].kind != SurfaceKind::kLeaf) {
        ++score.off_leaf;
        continue;
      }
      if (q.distance_m > kMaxSurfaceDistanceM) {
        ++score.far;
        continue;
      }
      hit.insert(q.label);
      const Eigen::Vector3d reference = (*truth)->footprintNormal(q.point, q.normal, q.label, kFootprintRadiusM);
      score.normal_errors_deg.push_back(std::acos(std::clamp(std::abs(c.normal.dot(reference)), 0.0, 1.0)) * kRadToDeg);
      score.facet_normal_errors_deg.push_back(std::acos(std::clamp(std::abs(c.normal.dot(q.normal)), 0.0, 1.0)) *
                                              kRadToDeg);
    }
    for (const auto& [label, voxels] : visible) {
      if (scene->labels[label].kind != SurfaceKind::kLeaf || scene->labels[label].plant != plant) continue;
      if (voxels.size() * 1e-6 <= kMinScoredLeafAreaM2) continue;
      ++score.scored_leaves;
      score.scored_hit += hit.count(label);
      if (!hit.count(label)) {
        size_t in_segments = 0;
        for (const auto& seg : result->segments) {
          for (int i : seg.indices) {
            const auto& p = (*result->cloud)[i];
            const SurfaceQuery q = (*truth)->closest(p.getVector3fMap().cast<double>(), 0.003);
            in_segments += q.found && q.label == label;
          }
        }
        score.missed.push_back(scene->labels[label].name + " (" + std::to_string(voxels.size() / 100) +
                               " cm^2 visible, " + std::to_string(in_segments) + " points in segments)");
      }
    }
  }
  std::printf(
      "%s: %zu segments, %zu candidates (off leaf %zu, > 0.5 mm %zu), normal error median %.3f p95 %.3f deg "
      "(single facet: median %.3f p95 %.3f), leaves > 10 cm^2 visible with a candidate %zu of %zu\n",
      name.c_str(), score.segments, score.candidates, score.off_leaf, score.far,
      percentile(score.normal_errors_deg, 0.5), percentile(score.normal_errors_deg, 0.95),
      percentile(score.facet_normal_errors_deg, 0.5), percentile(score.facet_normal_errors_deg, 0.95), score.scored_hit,
      score.scored_leaves);
  for (const auto& m : score.missed) std::printf("  no candidate: %s\n", m.c_str());
  return score;
}

// The paper tunes region growing per species: Table 2's 10000-point maximum (1 dm^2) fits the mock-up's
// artificial plants; a soybean trifoliate grows into one smooth region of ~1 dm^2 and maize blades exceed it, so
// those scenes set the maximum to 3 dm^2 (config/perception.yaml has 4 dm^2 for leaves grown over a study).
struct SceneCase {
  std::string name;
  int max_cluster_points_at_1mm;
  bool test_scene = false;  ///< test/data/scenes/ (unlike the shipped scenes) instead of config/scenes/
};

class SceneGroundTruth : public ::testing::TestWithParam<SceneCase> {};

TEST_P(SceneGroundTruth, CandidatesLieOnLeavesWithTrueNormals) {
  const SceneScore score = scoreScene(GetParam().name, GetParam().max_cluster_points_at_1mm, GetParam().test_scene);
  ASSERT_GT(score.candidates, 0u);
  EXPECT_EQ(score.off_leaf, 0u) << "candidates on stems, pots, soil or walls";
  EXPECT_EQ(score.far, 0u) << "candidates more than 0.5 mm from their leaf";
  EXPECT_LE(percentile(score.normal_errors_deg, 0.5), 1.0);
  EXPECT_LE(percentile(score.normal_errors_deg, 0.95), 3.0);
  ASSERT_GT(score.scored_leaves, 0u);
  EXPECT_GE(static_cast<double>(score.scored_hit), 0.9 * score.scored_leaves);
}

INSTANTIATE_TEST_SUITE_P(Scenes, SceneGroundTruth,
                         ::testing::Values(SceneCase{"soybean_trifoliate", 30000}, SceneCase{"maize_twisted", 30000},
                                           SceneCase{"mockup_four_plants", 10000},
                                           SceneCase{"pots_other_heights", 30000, true}),
                         [](const ::testing::TestParamInfo<SceneCase>& info) { return info.param.name; });

}  // namespace
}  // namespace leaf_probe
