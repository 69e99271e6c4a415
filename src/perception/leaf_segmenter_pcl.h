// Internal to the perception library: the stages of the leaf segmenter that run PCL algorithms (VCCS; the plain
// pipeline's NormalEstimation, RegionGrowing, kd-tree), in their own translation unit (leaf_segmenter_pcl.cpp),
// which instantiates PCL's templates itself (PCL_NO_PRECOMPILE) so that the library links PCL's small core only.
#pragma once

#include <pcl/PointIndices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <vector>

namespace leaf_probe {
namespace detail {

/// The parameters these stages use (a copy of LeafSegmenterConfig's, so that this heavy translation unit does not
/// depend on the segmenter's header).
struct PclStageParams {
  double sv_voxel_resolution_m = 0.001;
  double sv_seed_resolution_m = 0.02;
  double sv_spatial_importance = 0.5;
  double sv_normal_importance = 1.0;
  double sv_color_importance = 0.0;
  bool sv_use_single_camera_transform = false;
  int min_cluster_points = 1;
  int max_cluster_points = 1;
  int rg_neighbours = 6;
  double rg_smoothness_deg = 7.0;
  double rg_curvature_threshold = 1.0;
  double rg_residual_threshold_m = 0.01;
};

/// VCCS (Table 3) on one segment's points; `normals` (per point of `cloud`, may be null: VCCS computes its own).
/// Returns the member indices (into `cloud`) of every supervoxel.
std::vector<std::vector<int>> supervoxelMembers(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud,
                                                const pcl::PointCloud<pcl::Normal>::Ptr& normals,
                                                const PclStageParams& config);

/// pcl::NormalEstimation with its own kd-tree and k neighbours.
void pclNormals(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, int k, pcl::PointCloud<pcl::Normal>& normals);

/// pcl::RegionGrowing with the config's Table 2 parameters and size limits.
std::vector<pcl::PointIndices> pclRegionGrowing(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud,
                                                const pcl::PointCloud<pcl::Normal>::Ptr& normals,
                                                const PclStageParams& config);

/// pcl::VoxelGrid of the finite points (the plain pipeline's; the product uses voxelGridSafe, which gives the same
/// voxels in linear time and without PCL's 32-bit index limit).
pcl::PointCloud<pcl::PointXYZ>::Ptr pclVoxelGrid(const pcl::PointCloud<pcl::PointXYZ>& cloud, double voxel_size_m);

/// Median nearest-neighbour distance of up to `samples` points, by a kd-tree.
double pclMedianSpacing(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, size_t samples);

}  // namespace detail
}  // namespace leaf_probe
