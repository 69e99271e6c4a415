// Plant separation (paper, "Individual plant extraction and scanning"): crop the chamber cloud to the plant
// volume by XYZ thresholds, split it into the user-given number of plants by k-means++ (OpenCV) on the points'
// top-view coordinates (x, y; the paper clusters on XYZ, `top_view: false`), and take one axis-aligned box per
// cluster; its top face is the profilometer's scan region.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "leaf_probe/common/result.h"

namespace leaf_probe {

struct PlantClusteringConfig {
  Eigen::Vector3d crop_min_m{0.42, -0.87, -0.52};  ///< inside the chamber walls, above the floor
  Eigen::Vector3d crop_max_m{1.32, 0.87, 0.60};
  int kmeans_attempts = 5;  ///< k-means++ restarts; the most compact result wins
  int kmeans_max_iterations = 100;
  double kmeans_epsilon_m = 1e-5;
  int min_points_per_plant = 30;  ///< fewer points than this in a cluster means k is wrong or a plant is missing
  /// k-means runs on a random subsample of at most this many points (then every point joins its nearest centre):
  /// the clusters are plant-sized, so a few thousand points place the centres as well as half a million.
  int max_kmeans_points = 20000;
  /// Each box spans this central fraction of its cluster per axis, so stray points (sensor noise, a wall
  /// pixel inside the crop box) do not stretch it.
  double box_quantile = 0.995;
  /// k-means on (x, y) only: plants stand side by side in a chamber, so a plant is a column seen from above. On
  /// XYZ (the paper's, false) a tall plant or a tall pot next to short ones is cut into a top and a bottom cluster
  /// (measured: the shipped maize scene and pots of other heights), and a bottom box has a neighbour's leaves above it.
  bool top_view = true;
  unsigned seed = 1;  ///< k-means++ seeding is random: a fixed seed makes runs repeatable
  /// Cross-check of the user's plant count: groups of points seen from above that are at least this far apart
  /// count as separate plants (countSeparatePlants).
  double separation_gap_m = 0.03;
};

struct PlantBox {
  int id = 0;  ///< plants are numbered by increasing y, then x (base_link): stable across runs
  Eigen::Vector3d min_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d centroid_m = Eigen::Vector3d::Zero();
  int points = 0;
};

/// Fails (with the reason) for k < 1, too few points in the crop box, non-finite input only, or a cluster that
/// is too small to be a plant. With `labels`, it receives one entry per input point: the point's plant id
/// (PlantBox::id), or -1 outside the crop box or non-finite.
Result<std::vector<PlantBox>> clusterPlants(const std::vector<Eigen::Vector3f>& cloud_base, int num_plants,
                                            const PlantClusteringConfig& config, std::vector<int>* labels = nullptr);

/// An independent count for the user's number of plants (k-means always returns k clusters): the groups of
/// cropped points that are separated from each other, seen from above, by at least config.separation_gap_m, with
/// at least min_points_per_plant points each. Plants whose pots or leaves touch from above count as one, so only a
/// count above k says something (a wrong k, or a wall strip or stray object inside the crop box): a warning, never
/// an override of the user's k.
int countSeparatePlants(const std::vector<Eigen::Vector3f>& cloud_base, const PlantClusteringConfig& config);

/// A plant box's extent from its points' coordinates per axis: the quantiles that keep `box_quantile` of them
/// inside (trimmed evenly on both sides, so a stray point does not stretch the box). Reorders the lists; an empty
/// list leaves that axis as it is.
void setQuantileExtent(std::array<std::vector<float>, 3>& coordinates, double box_quantile, PlantBox& box);

}  // namespace leaf_probe
