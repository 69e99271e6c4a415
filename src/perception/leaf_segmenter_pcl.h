// Internal to the perception library: the stages of the leaf segmenter that run PCL algorithms (VCCS; the plain
// pipeline's NormalEstimation, RegionGrowing, kd-tree), in their own translation unit (leaf_segmenter_pcl.cpp),
// which instantiates PCL's templates itself (PCL_NO_PRECOMPILE) so that the library links PCL's small core only.
#pragma once

#include <pcl/PointIndices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <vector>

#include "leaf_probe/perception/leaf_segmenter.h"

namespace leaf_probe {
namespace detail {

/// VCCS (Table 3) on one segment's points; `normals` (per point of `cloud`, may be null: VCCS computes its own).
/// Returns the member indices (into `cloud`) of every supervoxel.
std::vector<std::vector<int>> supervoxelMembers(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud,
                                                const pcl::PointCloud<pcl::Normal>::Ptr& normals,
                                                const LeafSegmenterConfig& config);

/// pcl::NormalEstimation with its own kd-tree and k neighbours.
void pclNormals(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, int k, pcl::PointCloud<pcl::Normal>& normals);

/// pcl::RegionGrowing with the config's Table 2 parameters and size limits.
std::vector<pcl::PointIndices> pclRegionGrowing(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud,
                                                const pcl::PointCloud<pcl::Normal>::Ptr& normals,
                                                const LeafSegmenterConfig& config);

/// Median nearest-neighbour distance of up to `samples` points, by a kd-tree.
double pclMedianSpacing(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, size_t samples);

}  // namespace detail
}  // namespace leaf_probe
