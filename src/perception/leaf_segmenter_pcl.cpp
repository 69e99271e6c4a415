// PCL's algorithm templates are instantiated here (not taken from libpcl_features/filters/segmentation, whose
// load-time relocations cost ~50 ms per process start): the perception library links PCL's small core only.
#define PCL_NO_PRECOMPILE
#include "leaf_segmenter_pcl.h"

#include <pcl/features/normal_3d.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/region_growing.h>
#include <pcl/segmentation/supervoxel_clustering.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

// VCCS's voxel container for PointXYZ is an explicit specialisation that PCL defines in libpcl_segmentation
// (declared in supervoxel_clustering.hpp); without that library it is defined here: a voxel's data is the mean of
// its points.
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
