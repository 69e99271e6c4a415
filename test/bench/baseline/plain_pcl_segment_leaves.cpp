// The paper's leaf segmentation done as a plain single-threaded PCL program (the whole-process baseline for
// segment_leaves, scripts/bench/segment_leaves_vs_pcl): pcl::io reads the cloud, VoxelGrid 1 mm, NormalEstimation
// (k 9), RegionGrowing (Table 2: K 6, smoothness 7 deg, residual 0.01, 1000..10000 points), VCCS per segment
// (Table 3: voxel 1 mm, seed 20 mm, spatial 0.5, normal 1.0), a plane fit per supervoxel, candidates where the RMS
// is below 0.5 mm. Links PCL as a PCL user would (${PCL_LIBRARIES}). Nothing of leaf_probe is used.
//   plain_pcl_segment_leaves cloud.pcd result.json
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/region_growing.h>
#include <pcl/segmentation/supervoxel_clustering.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: plain_pcl_segment_leaves cloud.pcd result.json\n";
    return 2;
  }
  using Cloud = pcl::PointCloud<pcl::PointXYZ>;
  auto input = std::make_shared<Cloud>();
  if (pcl::io::loadPCDFile(argv[1], *input) < 0) return 1;
  auto cloud = std::make_shared<Cloud>();
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(input);
  grid.setLeafSize(0.001f, 0.001f, 0.001f);
  grid.filter(*cloud);

  auto normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> estimator;
  estimator.setInputCloud(cloud);
  estimator.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  estimator.setKSearch(9);
  estimator.compute(*normals);
  for (auto& n : *normals) {
    if (n.normal_z < 0.0f) n.getNormalVector3fMap() *= -1.0f;
  }

  pcl::RegionGrowing<pcl::PointXYZ, pcl::Normal> rg;
  rg.setMinClusterSize(1000);
  rg.setMaxClusterSize(10000);
  rg.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  rg.setNumberOfNeighbours(6);
  rg.setInputCloud(cloud);
  rg.setInputNormals(normals);
  rg.setSmoothnessThreshold(static_cast<float>(7.0 * M_PI / 180.0));
  rg.setCurvatureThreshold(1.0f);
  rg.setResidualTestFlag(true);
  rg.setResidualThreshold(0.01f);
  std::vector<pcl::PointIndices> clusters;
  rg.extract(clusters);

  std::ofstream out(argv[2]);
  nlohmann::json json = {{"segments", clusters.size()}, {"candidates", nlohmann::json::array()}};
  size_t candidates = 0;
  for (size_t s = 0; s < clusters.size(); ++s) {
    auto segment = std::make_shared<Cloud>();
    for (int i : clusters[s].indices) segment->push_back((*cloud)[i]);
    pcl::SupervoxelClustering<pcl::PointXYZ> vccs(0.001f, 0.02f);
    vccs.setUseSingleCameraTransform(false);
    vccs.setInputCloud(segment);
    vccs.setSpatialImportance(0.5f);
    vccs.setNormalImportance(1.0f);
    vccs.setColorImportance(0.0f);
    std::map<std::uint32_t, pcl::Supervoxel<pcl::PointXYZ>::Ptr> supervoxels;
    vccs.extract(supervoxels);
    const auto labeled = vccs.getLabeledCloud();
    std::map<std::uint32_t, std::vector<int>> members;
    for (size_t i = 0; i < labeled->size(); ++i) {
      if ((*labeled)[i].label != 0) members[(*labeled)[i].label].push_back(static_cast<int>(i));
    }
    for (const auto& [label, indices] : members) {
      if (indices.size() < 30) continue;
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int i : indices) mean += (*segment)[i].getVector3fMap().cast<double>();
      mean /= static_cast<double>(indices.size());
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (int i : indices) {
        const Eigen::Vector3d d = (*segment)[i].getVector3fMap().cast<double>() - mean;
        cov += d * d.transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov / static_cast<double>(indices.size()));
      const double rms = std::sqrt(std::max(0.0, solver.eigenvalues()(0)));
      if (!(rms < 0.0005)) continue;
      const Eigen::Vector3d n = solver.eigenvectors().col(0);
      ++candidates;
      json["candidates"].push_back({{"segment", s},
                                    {"position", {mean.x(), mean.y(), mean.z()}},
                                    {"normal", {n.x(), n.y(), n.z()}},
                                    {"rms_m", rms}});
    }
  }
  out << json.dump() << "\n";  // non-finite numbers as null
  std::cout << input->size() << " points -> " << cloud->size() << " voxels, " << clusters.size() << " segments, "
            << candidates << " candidates\n";
  return out ? 0 : 1;
}
