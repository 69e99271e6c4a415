#include "leaf_probe/perception/plant_clustering.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <unordered_map>

#include "leaf_probe/geometry/cell_key.h"

namespace leaf_probe {

Result<std::vector<PlantBox>> clusterPlants(const std::vector<Eigen::Vector3f>& cloud_base, int num_plants,
                                            const PlantClusteringConfig& config, std::vector<int>* labels) {
  if (num_plants < 1) return Error{"number of plants must be at least 1, got " + std::to_string(num_plants)};
  const Eigen::Vector3f lo = config.crop_min_m.cast<float>();
  const Eigen::Vector3f hi = config.crop_max_m.cast<float>();
  std::vector<float> cropped;
  cropped.reserve(3 * cloud_base.size());
  std::vector<size_t> input_of_cropped;
  size_t non_finite = 0;
  for (size_t i = 0; i < cloud_base.size(); ++i) {
    const Eigen::Vector3f& p = cloud_base[i];
    if (!p.allFinite()) {
      ++non_finite;
      continue;
    }
    if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) continue;
    cropped.insert(cropped.end(), {p.x(), p.y(), p.z()});
    if (labels) input_of_cropped.push_back(i);
  }
  const int n = static_cast<int>(cropped.size() / 3);
  const cv::Mat samples(n, 3, CV_32F, cropped.data());
  const int dims = config.top_view ? 2 : 3;  // clustered coordinates: x, y (top view) or x, y, z
  if (n < num_plants * config.min_points_per_plant) {
    return Error{"only " + std::to_string(n) + " points inside the plant crop box (" + std::to_string(non_finite) +
                 " non-finite points skipped); need at least " +
                 std::to_string(num_plants * config.min_points_per_plant) + " for " + std::to_string(num_plants) +
                 " plants"};
  }

  // k-means on a random subsample (fixed seed), then every point to its nearest centre. Random, not every n-th
  // point: clouds come ordered (voxel grids, image rows) and a stride can alias with that order.
  const int target = std::max(config.max_kmeans_points, num_plants * config.min_points_per_plant);
  cv::Mat subsample;
  if (n <= target) {
    subsample = samples;
  } else {
    std::vector<int> all(n), chosen;
    std::iota(all.begin(), all.end(), 0);
    chosen.reserve(target);
    std::sample(all.begin(), all.end(), std::back_inserter(chosen), target, std::mt19937(config.seed));
    subsample.create(target, 3, CV_32F);
    for (int r = 0; r < target; ++r) samples.row(chosen[r]).copyTo(subsample.row(r));
  }
  subsample = subsample.colRange(0, dims).clone();
  cv::Mat sub_labels, centres;
  cv::theRNG().state = config.seed;
  cv::kmeans(subsample, num_plants, sub_labels,
             cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, config.kmeans_max_iterations,
                              config.kmeans_epsilon_m),
             config.kmeans_attempts, cv::KMEANS_PP_CENTERS, centres);

  std::vector<PlantBox> boxes(num_plants);
  std::vector<std::array<std::vector<float>, 3>> coordinates(num_plants);
  std::vector<int> cluster_of_cropped(labels ? n : 0);
  for (int i = 0; i < n; ++i) {
    const float* p = samples.ptr<float>(i);
    int best = 0;
    float best_d2 = std::numeric_limits<float>::infinity();
    for (int c = 0; c < num_plants; ++c) {
      const float* q = centres.ptr<float>(c);
      float d2 = 0.0f;
      for (int a = 0; a < dims; ++a) d2 += (p[a] - q[a]) * (p[a] - q[a]);
      if (d2 < best_d2) {
        best_d2 = d2;
        best = c;
      }
    }
    if (labels) cluster_of_cropped[i] = best;
    PlantBox& b = boxes[best];
    b.centroid_m += Eigen::Vector3d(p[0], p[1], p[2]);
    ++b.points;
    for (int a = 0; a < 3; ++a) coordinates[best][a].push_back(p[a]);
  }
  for (int c = 0; c < num_plants; ++c) setQuantileExtent(coordinates[c], config.box_quantile, boxes[c]);
  for (const PlantBox& b : boxes) {
    if (b.points < config.min_points_per_plant) {
      return Error{"a cluster has only " + std::to_string(b.points) + " points (minimum " +
                   std::to_string(config.min_points_per_plant) + "): is the number of plants (" +
                   std::to_string(num_plants) + ") right?"};
    }
  }
  for (int c = 0; c < num_plants; ++c) {
    boxes[c].centroid_m /= boxes[c].points;
    boxes[c].id = c;  // the cluster, until renumbered below
  }
  std::sort(boxes.begin(), boxes.end(), [](const PlantBox& a, const PlantBox& b) {
    return a.centroid_m.y() != b.centroid_m.y() ? a.centroid_m.y() < b.centroid_m.y()
                                                : a.centroid_m.x() < b.centroid_m.x();
  });
  std::vector<int> id_of_cluster(num_plants);
  for (size_t i = 0; i < boxes.size(); ++i) {
    id_of_cluster[boxes[i].id] = static_cast<int>(i);
    boxes[i].id = static_cast<int>(i);
  }
  if (labels) {
    labels->assign(cloud_base.size(), -1);
    for (int i = 0; i < n; ++i) (*labels)[input_of_cropped[i]] = id_of_cluster[cluster_of_cropped[i]];
  }
  return boxes;
}

void setQuantileExtent(std::array<std::vector<float>, 3>& coordinates, double box_quantile, PlantBox& box) {
  const double tail = std::clamp((1.0 - box_quantile) / 2.0, 0.0, 0.5);  // per side
  for (int a = 0; a < 3; ++a) {
    std::vector<float>& v = coordinates[a];
    if (v.empty()) continue;
    const size_t lo = static_cast<size_t>(tail * (v.size() - 1));
    const size_t hi = v.size() - 1 - lo;
    std::nth_element(v.begin(), v.begin() + lo, v.end());
    box.min_m[a] = v[lo];
    std::nth_element(v.begin(), v.begin() + hi, v.end());
    box.max_m[a] = v[hi];
  }
}

int countSeparatePlants(const std::vector<Eigen::Vector3f>& cloud_base, const PlantClusteringConfig& config) {
  // Top-view occupancy at half the gap: two groups further apart than the gap never share or touch a cell.
  const double cell = std::max(config.separation_gap_m / 2.0, 1e-3);
  const Eigen::Vector3f lo = config.crop_min_m.cast<float>();
  const Eigen::Vector3f hi = config.crop_max_m.cast<float>();
  auto key = [](int64_t x, int64_t y) { return cellKey(x, y, 0); };
  std::unordered_map<int64_t, int> cell_points;
  for (const Eigen::Vector3f& p : cloud_base) {
    if (!p.allFinite() || (p.array() < lo.array()).any() || (p.array() > hi.array()).any()) continue;
    ++cell_points[key(static_cast<int64_t>(std::floor(p.x() / cell)), static_cast<int64_t>(std::floor(p.y() / cell)))];
  }
  // 8-connected components of occupied cells, by flood fill.
  std::unordered_map<int64_t, bool> visited;
  int plants = 0;
  for (const auto& [start_key, unused] : cell_points) {
    (void)unused;
    if (visited[start_key]) continue;
    const Eigen::Vector3i start = cellOfKey(start_key);
    std::vector<std::pair<int64_t, int64_t>> stack{{start.x(), start.y()}};
    visited[start_key] = true;
    int points = 0;
    while (!stack.empty()) {
      const auto [x, y] = stack.back();
      stack.pop_back();
      points += cell_points.at(key(x, y));
      for (int dx = -1; dx <= 1; ++dx) {
        for (int dy = -1; dy <= 1; ++dy) {
          const int64_t k = key(x + dx, y + dy);
          if (!cell_points.count(k) || visited[k]) continue;
          visited[k] = true;
          stack.emplace_back(x + dx, y + dy);
        }
      }
    }
    if (points >= config.min_points_per_plant) ++plants;
  }
  return plants;
}

}  // namespace leaf_probe
