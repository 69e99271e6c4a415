// Leaf tracking time per plant (matchLeaves: registration + assignment, segmentation excluded) on grown simulated
// plants, day 2 -> 3, pots turned and shifted: the pot scanned with and without its centre given, and the plant alone.
#include <benchmark/benchmark.h>

#include "../support/grown_plant_scan.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/perception/leaf_tracking.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {
namespace {

PlantLeaves segmented(const test::DayScan& scan, bool anchored) {
  const std::string path = packageDir() + "/config/perception.yaml";
  auto config = loadLeafSegmenterConfig((*loadYamlFile(path))["leaf_segmentation"], path);
  config->auto_resolution = true;
  config->rg_max_cluster_points_at_1mm = 40000;
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (const auto& p : scan.points) cloud.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  auto result = LeafSegmenter(*config).segment(cloud);
  PotAnchor pot;
  pot.centre_m = scan.pot_centre;
  return plantLeavesFromSegmentation(*result, anchored ? std::optional<PotAnchor>(pot) : std::nullopt);
}

void BM_MatchLeaves(benchmark::State& state) {
  const bool pot_points = state.range(0) != 0, anchored = state.range(1) != 0;
  PlantSpec plant;
  plant.species = state.range(2) == 0 ? "artificial" : "maize";
  plant.seed = 104;
  plant.leaf_count = state.range(2) == 0 ? 10 : 6;
  plant.leaf_width_scale = 1.4;
  WorldConfig world;
  world.pot_turn_deg = 30.0;
  world.pot_shift_m = 0.01;
  world.day = 2;
  const PlantLeaves before =
      segmented(test::scanDay(sceneOnDay(test::onePotScene(plant), world), 1, -1, pot_points), anchored);
  world.day = 3;
  const PlantLeaves after =
      segmented(test::scanDay(sceneOnDay(test::onePotScene(plant), world), 2, -1, pot_points), anchored);
  LeafTrackingConfig config;
  config.threads = static_cast<int>(state.range(3));  // 1: the single-thread baseline; 0: every core
  size_t pairs = 0;
  double registration_ms = 0.0, assignment_ms = 0.0;
  for (auto _ : state) {
    auto matching = matchLeaves(before, after, config);
    pairs = matching->pairs.size();
    registration_ms += matching->timings.registration_ms;
    assignment_ms += matching->timings.matching_ms;
    benchmark::DoNotOptimize(matching);
  }
  // Where the time goes (mean per run): the plant's registration, then the leaves' assignment.
  state.counters["registration_ms"] = registration_ms / static_cast<double>(state.iterations());
  state.counters["assignment_ms"] = assignment_ms / static_cast<double>(state.iterations());
  state.counters["pairs"] = static_cast<double>(pairs);
  state.counters["points"] = static_cast<double>(before.points.size() + after.points.size());
}
// {pot scanned, pot centre given, species 0 = artificial / 1 = maize, threads (1, or 0 = every core)}
BENCHMARK(BM_MatchLeaves)
    ->Args({1, 1, 0, 1})
    ->Args({1, 1, 0, 0})
    ->Args({1, 0, 0, 0})
    ->Args({0, 0, 0, 0})
    ->Args({1, 0, 1, 1})
    ->Args({1, 0, 1, 0})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);

}  // namespace
}  // namespace leaf_probe

BENCHMARK_MAIN();
