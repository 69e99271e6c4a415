// Chamber mapping: three full-size Kinect V2 views (512 x 424) of a chamber-like box scene from ~1.3 m, fused by
// ChamberMapper (flying-pixel filter, back-projection, self-filter, OctoMap, 2 mm VoxelGrid of occupied cells) at
// two OctoMap resolutions, beside the classic pipeline without OctoMap (ProbeJob::mapChamber: filter, back-project,
// self-filter, 2 mm VoxelGrid of everything merged) in the same run.
#include <benchmark/benchmark.h>

#include <algorithm>

#include "../support/synthetic_depth.h"
#include "leaf_probe/perception/chamber_mapper.h"
#include "leaf_probe/perception/voxel_neighbours.h"

namespace {

using leaf_probe::ChamberMapper;
using leaf_probe::ChamberMapperConfig;
using leaf_probe::DepthImage;
using leaf_probe::Isometry;
using leaf_probe::Obb;
using leaf_probe::test::Aabb;

struct View {
  DepthImage image;
  Isometry T_base_camera;
};

// Floor, back and side walls of a 1 x 1.8 m chamber and four "plants" (boxes on pots) in a row; cameras at the
// chamber's open front, like the job's three imaging views.
const std::vector<Aabb> kChamber = {{{0.35, -0.9, -0.6}, {1.35, 0.9, -0.55}},
                                    {{1.35, -0.9, -0.6}, {1.40, 0.9, 1.0}},
                                    {{0.35, -0.95, -0.6}, {1.35, -0.9, 1.0}},
                                    {{0.35, 0.9, -0.6}, {1.35, 0.95, 1.0}}};

const std::vector<View>& views() {
  static const std::vector<View> kViews = [] {
    std::vector<Aabb> scene = kChamber;
    scene.insert(scene.end(), {{{0.72, -0.57, -0.55}, {0.98, -0.33, -0.07}},
                               {{0.72, -0.27, -0.55}, {0.98, -0.03, -0.10}},
                               {{0.72, 0.03, -0.55}, {0.98, 0.27, -0.12}},
                               {{0.72, 0.33, -0.55}, {0.98, 0.57, -0.08}}});
    const leaf_probe::PinholeIntrinsics k = leaf_probe::test::kinectIntrinsics();
    std::vector<View> out;
    for (const auto& [eye, target] :
         std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>{{{0.45, -0.30, 0.70}, {0.85, -0.25, -0.30}},
                                                                  {{0.45, 0.00, 0.75}, {0.85, 0.00, -0.30}},
                                                                  {{0.45, 0.30, 0.70}, {0.85, 0.25, -0.30}}}) {
      const Isometry T = leaf_probe::test::lookAt(eye, target);
      out.push_back({leaf_probe::test::renderBoxes(scene, T, k), T});
    }
    return out;
  }();
  return kViews;
}

// The mobile base, and with `chamber` the floor and walls too (the fixed boxes of the robot model): what the
// self-filter drops.
std::vector<Obb> knownBoxes(bool chamber = false) {
  Obb base;
  base.center = {0.0, 0.0, -0.3};
  base.half_extents_m = {0.4, 0.35, 0.3};
  std::vector<Obb> boxes = {base};
  if (!chamber) return boxes;
  for (const Aabb& wall : kChamber) {
    Obb box;
    box.center = (wall.min_m + wall.max_m) / 2.0;
    box.half_extents_m = (wall.max_m - wall.min_m) / 2.0;
    boxes.push_back(box);
  }
  return boxes;
}

void BM_ChamberMapper(benchmark::State& state) {
  ChamberMapperConfig config;
  config.octomap.resolution_m = state.range(0) / 1000.0;
  const std::vector<Obb> known = knownBoxes(state.range(1) != 0);
  size_t points = 0;
  double filter_ms = 0.0, octomap_ms = 0.0, voxel_ms = 0.0;
  for (auto _ : state) {
    ChamberMapper mapper(config);
    for (const View& v : views()) {
      auto update = mapper.addView(v.image, v.T_base_camera, known);
      if (!update) {
        state.SkipWithError(update.error().c_str());
        break;
      }
      filter_ms += update->filter_ms;
      octomap_ms += update->octomap_ms;
      voxel_ms += update->voxel_ms;
    }
    points = mapper.size();
    benchmark::DoNotOptimize(points);
  }
  state.counters["map_points"] = static_cast<double>(points);
  // Wall-clock milliseconds per view of the stages (the OctoMap library may use threads of its own).
  const double per_view = 1.0 / (static_cast<double>(state.iterations()) * views().size());
  state.counters["filter_ms"] = filter_ms * per_view;
  state.counters["octomap_ms"] = octomap_ms * per_view;
  state.counters["voxel_ms"] = voxel_ms * per_view;
}

void BM_ClassicMergeNoOctomap(benchmark::State& state) {
  const std::vector<Obb> known = knownBoxes();
  const double margin = ChamberMapperConfig{}.self_filter_margin_m;
  size_t points = 0;
  for (auto _ : state) {
    pcl::PointCloud<pcl::PointXYZ> merged;
    for (const View& v : views()) {
      DepthImage image = v.image;
      if (!leaf_probe::filterFlyingPixels(image, leaf_probe::DepthFilterConfig{})) state.SkipWithError("filter");
      auto projected = leaf_probe::backProject(image, v.T_base_camera);
      for (const auto& p : *projected) {
        const Eigen::Vector3d q = p.cast<double>();
        if (std::any_of(known.begin(), known.end(), [&](const Obb& b) { return b.contains(q, margin); })) continue;
        merged.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      }
      merged = **leaf_probe::voxelGridSafe(merged, 0.002);
    }
    points = merged.size();
    benchmark::DoNotOptimize(points);
  }
  state.counters["map_points"] = static_cast<double>(points);
}

BENCHMARK(BM_ChamberMapper)
    ->ArgNames({"octomap_mm", "chamber_known"})
    ->Args({10, 0})
    ->Args({20, 0})
    ->Args({20, 1})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ClassicMergeNoOctomap)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
