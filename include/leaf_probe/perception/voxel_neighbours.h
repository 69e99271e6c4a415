// Exact k-nearest-neighbour lists for every point of a (voxelised) cloud, computed once and shared by normal
// estimation and region growing. Points are bucketed into columns of a 2D grid of voxel-sized cells (sorted by
// height inside each column: geometry/column_grid.h), so a query visits a few neighbouring columns instead of a
// kd-tree; in exact mode a query whose k-th neighbour could lie outside the visited cube widens the cube.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <vector>

#include "leaf_probe/common/result.h"

namespace leaf_probe {

struct NeighbourLists {
  int k = 0;
  /// Row i holds up to k neighbour indices of point i, nearest first, the point itself included.
  std::vector<int> indices;
  std::vector<float> sqr_distances_m2;
  std::vector<int> counts;
  const int* row(size_t i) const { return indices.data() + i * static_cast<size_t>(k); }
  const float* sqrRow(size_t i) const { return sqr_distances_m2.data() + i * static_cast<size_t>(k); }
};

/// Voxel grid filter equal to pcl::VoxelGrid (one centroid per occupied voxel of the lattice floor(p / size), in
/// PCL's output order) but linear-time (bucket sorts instead of a comparison sort) and without PCL's 32-bit index
/// limit. Non-finite points are skipped.
pcl::PointCloud<pcl::PointXYZ>::Ptr voxelGridFast(const pcl::PointCloud<pcl::PointXYZ>& cloud, double voxel_size_m);

/// voxelGridFast behind the checks data from outside needs: a positive, finite voxel size, and coordinates whose
/// integer voxel index fits an int (a point too far from the origin is an error that says to crop first).
Result<pcl::PointCloud<pcl::PointXYZ>::Ptr> voxelGridSafe(const pcl::PointCloud<pcl::PointXYZ>& cloud,
                                                          double voxel_size_m);

/// `cell_size_m` should be the point spacing (the voxel size); `threads` <= 1 runs serially. With `exact`, the
/// lists equal a kd-tree's k nearest neighbours; without, they are the k nearest among the 26 adjacent cells (the
/// voxel neighbourhood VCCS also uses), widened to 5 x 5 x 5 voxels where fewer than k lie there (isolated points
/// may keep fewer than k): several times faster.
NeighbourLists computeNeighbourLists(const pcl::PointCloud<pcl::PointXYZ>& cloud, double cell_size_m, int k,
                                     int threads, bool exact = true);

}  // namespace leaf_probe
