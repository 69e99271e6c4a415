// PCL's algorithm templates are instantiated here (not taken from libpcl_features/filters/segmentation, whose
// load-time relocations cost ~50 ms per process start): the perception library links PCL's small core only.
#define PCL_NO_PRECOMPILE
#include "leaf_segmenter_pcl.h"

#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/region_growing.h>
#include <pcl/segmentation/supervoxel_clustering.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <map>
#include <memory>
#include <vector>

// VCCS's voxel container for PointXYZ is an explicit specialisation that PCL defines in libpcl_segmentation
// (declared in supervoxel_clustering.hpp); without that library it is defined here: a voxel's data is the mean of
// its points. Its adjacency octree's filling is specialised below as well.
namespace pcl {
namespace octree {
template <>
void OctreePointCloudAdjacencyContainer<pcl::PointXYZ, pcl::SupervoxelClustering<pcl::PointXYZ>::VoxelData>::addPoint(
    const pcl::PointXYZ& new_point) {
  ++num_points_;
  data_.xyz_ += new_point.getVector3fMap();
}

template <>
void OctreePointCloudAdjacencyContainer<pcl::PointXYZ,
                                        pcl::SupervoxelClustering<pcl::PointXYZ>::VoxelData>::computeData() {
  data_.xyz_ /= static_cast<float>(num_points_);
}

// VCCS's adjacency octree, filled as PCL's OctreePointCloudAdjacency does it (the same leaves in the same depth-first
// order, the same neighbour lists in the same order: dx, dy, dz from -1 to 1, the leaf itself included), but each
// leaf's neighbours are looked up in columns of leaf keys instead of descending the octree 27 times per leaf, which
// was a sixth of a segment_leaves run.
using SvLeaf = OctreePointCloudAdjacencyContainer<pcl::PointXYZ, pcl::SupervoxelClustering<pcl::PointXYZ>::VoxelData>;

template <>
void OctreePointCloudAdjacency<pcl::PointXYZ, SvLeaf, OctreeContainerEmpty>::addPointsFromInputCloud() {
  float min_x = std::numeric_limits<float>::max(), min_y = min_x, min_z = min_x;
  float max_x = -std::numeric_limits<float>::max(), max_y = max_x, max_z = max_x;
  for (const pcl::PointXYZ& point : *input_) {
    pcl::PointXYZ p(point);
    if (transform_func_) transform_func_(p);
    if (!pcl::isFinite(p)) continue;
    min_x = std::min(min_x, p.x);
    min_y = std::min(min_y, p.y);
    min_z = std::min(min_z, p.z);
    max_x = std::max(max_x, p.x);
    max_y = std::max(max_y, p.y);
    max_z = std::max(max_z, p.z);
  }
  this->defineBoundingBox(min_x, min_y, min_z, max_x, max_y, max_z);
  OctreePointCloud<pcl::PointXYZ, SvLeaf, OctreeContainerEmpty>::addPointsFromInputCloud();

  struct KeyedLeaf {
    OctreeKey key;
    SvLeaf* leaf;
  };
  std::vector<KeyedLeaf> leaves;
  leaves.reserve(this->getLeafCount());
  for (auto it = this->leaf_depth_begin(); it != this->leaf_depth_end(); ++it) {
    leaves.push_back({it.getCurrentOctreeKey(), &it.getLeafContainer()});
  }
  if (leaves.empty()) return;
  // Leaves bucketed by their (x, y) key column, each column sorted by z.
  uindex_t x0 = leaves.front().key.x, x1 = x0, y0 = leaves.front().key.y, y1 = y0;
  for (const auto& l : leaves) {
    x0 = std::min(x0, l.key.x);
    x1 = std::max(x1, l.key.x);
    y0 = std::min(y0, l.key.y);
    y1 = std::max(y1, l.key.y);
  }
  const size_t nx = static_cast<size_t>(x1 - x0) + 1, ny = static_cast<size_t>(y1 - y0) + 1;
  auto column = [&](uindex_t x, uindex_t y) { return static_cast<size_t>(y - y0) * nx + (x - x0); };
  std::vector<size_t> start(nx * ny + 1, 0);
  for (const auto& l : leaves) ++start[column(l.key.x, l.key.y) + 1];
  for (size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
  std::vector<const KeyedLeaf*> by_column(leaves.size());
  {
    std::vector<size_t> fill(start.begin(), start.end() - 1);
    for (const auto& l : leaves) by_column[fill[column(l.key.x, l.key.y)]++] = &l;
  }
  for (size_t c = 0; c + 1 < start.size(); ++c) {
    std::sort(by_column.begin() + static_cast<std::ptrdiff_t>(start[c]),
              by_column.begin() + static_cast<std::ptrdiff_t>(start[c + 1]),
              [](const KeyedLeaf* a, const KeyedLeaf* b) { return a->key.z < b->key.z; });
  }

  leaf_vector_.reserve(leaves.size());
  for (const auto& [key, leaf] : leaves) {
    leaf->computeData();
    // computeNeighbors' bounds: no key below 0 or above max_key_.
    const int dx_min = key.x > 0 ? -1 : 0, dy_min = key.y > 0 ? -1 : 0, dz_min = key.z > 0 ? -1 : 0;
    const int dx_max = key.x == this->max_key_.x ? 0 : 1, dy_max = key.y == this->max_key_.y ? 0 : 1;
    const int dz_max = key.z == this->max_key_.z ? 0 : 1;
    for (int dx = dx_min; dx <= dx_max; ++dx) {
      const auto x = static_cast<uindex_t>(key.x + dx);
      if (x < x0 || x > x1) continue;
      for (int dy = dy_min; dy <= dy_max; ++dy) {
        const auto y = static_cast<uindex_t>(key.y + dy);
        if (y < y0 || y > y1) continue;
        const size_t c = column(x, y);
        size_t m = start[c];
        for (int dz = dz_min; dz <= dz_max; ++dz) {
          const auto z = static_cast<uindex_t>(key.z + dz);
          while (m < start[c + 1] && by_column[m]->key.z < z) ++m;
          if (m < start[c + 1] && by_column[m]->key.z == z) leaf->addNeighbor(by_column[m]->leaf);
        }
      }
    }
    leaf_vector_.push_back(leaf);
  }
}
}  // namespace octree
}  // namespace pcl

namespace leaf_probe {
namespace detail {

namespace {
constexpr double kDegToRad = M_PI / 180.0;
}

std::vector<std::vector<int>> supervoxelMembers(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud,
                                                const pcl::PointCloud<pcl::Normal>::Ptr& normals,
                                                const PclStageParams& config) {
  pcl::SupervoxelClustering<pcl::PointXYZ> vccs(static_cast<float>(config.sv_voxel_resolution_m),
                                                static_cast<float>(config.sv_seed_resolution_m));
  vccs.setUseSingleCameraTransform(config.sv_use_single_camera_transform);
  vccs.setInputCloud(cloud);
  if (normals) vccs.setNormalCloud(normals);
  vccs.setSpatialImportance(static_cast<float>(config.sv_spatial_importance));
  vccs.setNormalImportance(static_cast<float>(config.sv_normal_importance));
  vccs.setColorImportance(static_cast<float>(config.sv_color_importance));
  std::map<std::uint32_t, pcl::Supervoxel<pcl::PointXYZ>::Ptr> supervoxels;
  vccs.extract(supervoxels);
  const pcl::PointCloud<pcl::PointXYZL>::Ptr labeled = vccs.getLabeledCloud();
  std::map<std::uint32_t, std::vector<int>> members;
  for (size_t i = 0; i < labeled->size(); ++i) {
    const std::uint32_t label = (*labeled)[i].label;
    if (label != 0) members[label].push_back(static_cast<int>(i));
  }
  std::vector<std::vector<int>> out;
  out.reserve(members.size());
  for (auto& [label, indices] : members) out.push_back(std::move(indices));
  return out;
}

void pclNormals(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, int k, pcl::PointCloud<pcl::Normal>& normals) {
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> estimator;
  estimator.setInputCloud(cloud);
  estimator.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  estimator.setKSearch(k);
  estimator.compute(normals);
}

std::vector<pcl::PointIndices> pclRegionGrowing(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud,
                                                const pcl::PointCloud<pcl::Normal>::Ptr& normals,
                                                const PclStageParams& config) {
  pcl::RegionGrowing<pcl::PointXYZ, pcl::Normal> rg;
  rg.setMinClusterSize(config.min_cluster_points);
  rg.setMaxClusterSize(config.max_cluster_points);
  rg.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  rg.setNumberOfNeighbours(static_cast<unsigned>(config.rg_neighbours));
  rg.setInputCloud(cloud);
  rg.setInputNormals(normals);
  rg.setSmoothModeFlag(true);
  rg.setSmoothnessThreshold(static_cast<float>(config.rg_smoothness_deg * kDegToRad));
  rg.setCurvatureTestFlag(true);
  rg.setCurvatureThreshold(static_cast<float>(config.rg_curvature_threshold));
  rg.setResidualTestFlag(true);
  rg.setResidualThreshold(static_cast<float>(config.rg_residual_threshold_m));
  std::vector<pcl::PointIndices> clusters;
  rg.extract(clusters);
  return clusters;
}

pcl::PointCloud<pcl::PointXYZ>::Ptr pclVoxelGrid(const pcl::PointCloud<pcl::PointXYZ>& cloud, double voxel_size_m) {
  auto finite = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  finite->reserve(cloud.size());
  for (const auto& p : cloud) {
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) finite->push_back(p);
  }
  auto out = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  const auto leaf = static_cast<float>(voxel_size_m);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.setInputCloud(finite);
  grid.filter(*out);
  return out;
}

double pclMedianSpacing(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, size_t samples) {
  pcl::search::KdTree<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud);
  const size_t step = std::max<size_t>(1, cloud->size() / std::max<size_t>(1, samples));
  std::vector<float> spacing;
  pcl::Indices k_indices(2);
  std::vector<float> k_sqr(2);
  for (size_t i = 0; i < cloud->size(); i += step) {
    if (tree.nearestKSearch((*cloud)[i], 2, k_indices, k_sqr) == 2) spacing.push_back(std::sqrt(k_sqr[1]));
  }
  if (spacing.empty()) return 0.0;
  std::nth_element(spacing.begin(), spacing.begin() + spacing.size() / 2, spacing.end());
  return spacing[spacing.size() / 2];
}

}  // namespace detail
}  // namespace leaf_probe
