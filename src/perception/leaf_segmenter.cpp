#include "leaf_probe/perception/leaf_segmenter.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <queue>
#include <sstream>
#include <thread>
#include <utility>

#include "leaf_probe/common/format.h"
#include "leaf_probe/common/parallel.h"
#include "leaf_probe/common/stopwatch.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/geometry/column_grid.h"
#include "leaf_probe/perception/region_growing.h"
#include "leaf_probe/perception/voxel_neighbours.h"
#include "leaf_segmenter_pcl.h"

namespace leaf_probe {

namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Normals = pcl::PointCloud<pcl::Normal>;
using Clock = std::chrono::steady_clock;
constexpr double kReferenceVoxelM = 0.001;  // Table 2 cluster sizes are for a 1 mm voxel grid
constexpr double kDegToRad = M_PI / 180.0;
constexpr size_t kSpacingSamples = 2000;
constexpr float kMaxCoordinateM = 1000.0f;  // keeps voxel indices far from int overflow
constexpr char kCoarsePreset[] = "coarse";  // what auto_resolution picks for noisy data

detail::PclStageParams pclParams(const LeafSegmenterConfig& c) {
  detail::PclStageParams p;
  p.sv_voxel_resolution_m = c.sv_voxel_resolution_m;
  p.sv_seed_resolution_m = c.sv_seed_resolution_m;
  p.sv_spatial_importance = c.sv_spatial_importance;
  p.sv_normal_importance = c.sv_normal_importance;
  p.sv_color_importance = c.sv_color_importance;
  p.sv_use_single_camera_transform = c.sv_use_single_camera_transform;
  p.min_cluster_points = c.minClusterPoints();
  p.max_cluster_points = c.maxClusterPoints();
  p.rg_neighbours = c.rg_neighbours;
  p.rg_smoothness_deg = c.rg_smoothness_deg;
  p.rg_curvature_threshold = c.rg_curvature_threshold;
  p.rg_residual_threshold_m = c.rg_residual_threshold_m;
  return p;
}

Eigen::Vector3d upVector(const LeafSegmenterConfig& config) {
  Eigen::Vector3d up(config.normal_up[0], config.normal_up[1], config.normal_up[2]);
  return up.norm() > 1e-9 ? up.normalized() : Eigen::Vector3d::UnitZ();
}

struct Prepared {
  Cloud::Ptr cloud;
  std::vector<std::string> warnings;
};

// Drops invalid points, checks the scale (metres expected), voxelises.
Result<Prepared> prepare(const Cloud& input, const LeafSegmenterConfig& config, bool pcl_voxel_grid) {
  if (input.empty()) return Error{"leaf segmentation: the cloud is empty"};
  size_t finite_points = 0;
  Eigen::Array3f lo = Eigen::Array3f::Constant(std::numeric_limits<float>::max());
  Eigen::Array3f hi = Eigen::Array3f::Constant(std::numeric_limits<float>::lowest());
  for (const auto& p : input) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    ++finite_points;
    lo = lo.min(p.getArray3fMap());
    hi = hi.max(p.getArray3fMap());
  }
  if (finite_points == 0) {
    return Error{"leaf segmentation: all " + std::to_string(input.size()) + " points are invalid (NaN or Inf)"};
  }
  Prepared prepared;
  if (finite_points < input.size()) {
    prepared.warnings.push_back(std::to_string(input.size() - finite_points) + " invalid point(s) dropped");
  }
  Eigen::Array3f extent = hi - lo;
  const float largest = extent.maxCoeff();
  if (largest > config.max_extent_m) {
    return Error{"leaf segmentation: the cloud spans " + formatShort(largest) + " m (limit " +
                 formatShort(config.max_extent_m) +
                 " m); it looks like millimetres, but coordinates must be in metres (scale by 0.001)"};
  }
  const float farthest = std::max(lo.abs().maxCoeff(), hi.abs().maxCoeff());
  if (farthest > kMaxCoordinateM) {
    return Error{"leaf segmentation: a point lies " + formatShort(farthest) + " m from the origin (limit " +
                 formatShort(kMaxCoordinateM) +
                 " m); coordinates must be metres in base_link (millimetres by mistake?)"};
  }
  // Spacing from the area of the two largest extents; an overestimate for sparse surfaces, so only a gross
  // mismatch (e.g. millimetre data of a small object) trips it.
  std::sort(extent.data(), extent.data() + 3);
  const double area = std::max(1e-12, static_cast<double>(extent[1]) * extent[2]);
  const double area_spacing = std::sqrt(area / static_cast<double>(finite_points));
  if (finite_points > 100 && area_spacing > config.max_median_spacing_m) {
    return Error{"leaf segmentation: typical point spacing is about " + formatShort(area_spacing) + " (limit " +
                 formatShort(config.max_median_spacing_m) +
                 " m); the cloud looks like millimetres, but coordinates must be in metres (scale by 0.001)"};
  }
  if (pcl_voxel_grid) {
    prepared.cloud = detail::pclVoxelGrid(input, config.voxel_size_m);
    return prepared;
  }
  auto voxelised = voxelGridSafe(input, config.voxel_size_m);
  if (!voxelised) return Error{"leaf segmentation: " + voxelised.error()};
  prepared.cloud = std::move(*voxelised);
  return prepared;
}

Status checkSpacing(double spacing, const LeafSegmenterConfig& config, std::vector<std::string>& warnings) {
  if (spacing > config.max_median_spacing_m) {
    return Error{"leaf segmentation: median point spacing is " + formatShort(spacing) + " (limit " +
                 formatShort(config.max_median_spacing_m) +
                 " m); is the cloud in millimetres? coordinates must be metres"};
  }
  if (spacing > 2.0 * config.voxel_size_m) {
    warnings.push_back("median point spacing " + formatShort(spacing) + " m is much coarser than voxel_size_m " +
                       formatShort(config.voxel_size_m) + " m; set voxel_size_m to the scan resolution");
  }
  return Status::Ok();
}

void orientNormals(Normals& normals, const Eigen::Vector3d& up) {
  const Eigen::Vector3f upf = up.cast<float>();
  for (auto& n : normals) {
    if (!std::isfinite(n.normal_x)) continue;
    if (n.getNormalVector3fMap().dot(upf) < 0.0f) n.getNormalVector3fMap() *= -1.0f;
  }
}

// PCA normals (eigenvector of the smallest eigenvalue of the neighbourhood covariance) and PCL's curvature
// (smallest eigenvalue / sum), from the shared neighbour lists.
void normalsFromLists(const Cloud& cloud, const NeighbourLists& lists, int k, const Eigen::Vector3d& up, int threads,
                      Normals& normals) {
  normals.resize(cloud.size());
  const Eigen::Vector3f upf = up.cast<float>();
  const size_t blocks = (cloud.size() + 4095) / 4096;
  parallelFor(blocks, threads, [&](size_t b) {
    for (size_t i = b * 4096; i < std::min(cloud.size(), (b + 1) * 4096); ++i) {
      const int count = std::min(k, lists.counts[i]);
      pcl::Normal& out = normals[i];
      if (count < 3) {
        // Isolated point: no plane. A finite placeholder (up, maximal curvature: never a seed) keeps NaN out of
        // region growing and VCCS.
        out.normal_x = static_cast<float>(up.x());
        out.normal_y = static_cast<float>(up.y());
        out.normal_z = static_cast<float>(up.z());
        out.curvature = 1.0f;
        continue;
      }
      const int* row = lists.row(i);
      // Float maths on coordinates relative to the point itself (mm-scale neighbourhoods, no cancellation).
      const Eigen::Vector3f origin = cloud[i].getVector3fMap();
      Eigen::Vector3f mean = Eigen::Vector3f::Zero();
      for (int j = 0; j < count; ++j) mean += cloud[row[j]].getVector3fMap() - origin;
      mean /= static_cast<float>(count);
      Eigen::Matrix3f covariance = Eigen::Matrix3f::Zero();
      for (int j = 0; j < count; ++j) {
        const Eigen::Vector3f d = cloud[row[j]].getVector3fMap() - origin - mean;
        covariance.noalias() += d * d.transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> solver;
      solver.computeDirect(covariance);
      Eigen::Vector3f n = solver.eigenvectors().col(0);
      if (n.dot(upf) < 0.0f) n = -n;
      const float sum = solver.eigenvalues().sum();
      out.normal_x = n.x();
      out.normal_y = n.y();
      out.normal_z = n.z();
      out.curvature = sum > 0.0f ? std::max(0.0f, solver.eigenvalues()(0)) / sum : 0.0f;
    }
  });
}

struct Clusters {
  std::vector<pcl::PointIndices> kept;
  size_t rejected_size = 0;
  size_t rejected_position = 0;
  size_t total = 0;
};

Clusters filterClusters(std::vector<pcl::PointIndices> clusters, const Cloud::Ptr& cloud,
                        const LeafSegmenterConfig& config) {
  Clusters result;
  result.total = clusters.size();
  const Eigen::Vector3d box_min(config.segment_box_min_m[0], config.segment_box_min_m[1], config.segment_box_min_m[2]);
  const Eigen::Vector3d box_max(config.segment_box_max_m[0], config.segment_box_max_m[1], config.segment_box_max_m[2]);
  const size_t min_points = static_cast<size_t>(config.minClusterPoints());
  const size_t max_points = static_cast<size_t>(config.maxClusterPoints());
  for (auto& cluster : clusters) {
    if (cluster.indices.size() < min_points || cluster.indices.size() > max_points) {
      ++result.rejected_size;
      continue;
    }
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int i : cluster.indices) centroid += (*cloud)[i].getVector3fMap().cast<double>();
    centroid /= static_cast<double>(cluster.indices.size());
    if ((centroid.array() < box_min.array()).any() || (centroid.array() > box_max.array()).any()) {
      ++result.rejected_position;
      continue;
    }
    result.kept.push_back(std::move(cluster));
  }
  return result;
}

// The points of `subset` in a ColumnGrid of `cell` cells, reported by their cloud index.
ColumnGrid columnGrid(const Cloud& cloud, const std::vector<int>& subset, double cell) {
  std::vector<Eigen::Vector3f> points;
  points.reserve(subset.size());
  for (int i : subset) points.push_back(cloud[i].getVector3fMap());
  return ColumnGrid(points, subset, static_cast<float>(cell));
}

// Median spacing and noise of a sample of points: the surface area per point and the RMS distance of the 16
// nearest neighbours from their least-squares plane (corrected for the 3 fitted degrees of freedom).
CloudFigures measureFigures(const Cloud& cloud, double cell_guess_m, int threads) {
  constexpr int kNoiseNeighbours = 16;
  constexpr size_t kSamplesPerBlock = 256;
  CloudFigures figures;
  if (cloud.size() < static_cast<size_t>(kNoiseNeighbours) + 1) return figures;
  std::vector<int> all(cloud.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const size_t step = std::max<size_t>(1, cloud.size() / kSpacingSamples);
  const size_t samples = (cloud.size() + step - 1) / step;  // points 0, step, 2 step, ...
  double cell = std::max(1e-4, cell_guess_m) * 4.0;
  for (int attempt = 0; attempt < 5; ++attempt, cell *= 2.0) {
    const ColumnGrid grid = columnGrid(cloud, all, cell);
    // Blocks of samples in parallel; the figures are medians and counts, whatever the order of the samples.
    struct Block {
      std::vector<double> spacing, noise;
      size_t short_of_neighbours = 0;
    };
    std::vector<Block> blocks((samples + kSamplesPerBlock - 1) / kSamplesPerBlock);
    parallelFor(blocks.size(), threads, [&](size_t b) {
      Block& block = blocks[b];
      std::vector<std::pair<float, int>> near;
      for (size_t s = b * kSamplesPerBlock; s < std::min(samples, (b + 1) * kSamplesPerBlock); ++s) {
        const size_t i = s * step;
        near.clear();
        grid.forEachWithin(cloud[i].getVector3fMap(), cell, [&](int j, float d2) { near.emplace_back(d2, j); });
        if (near.size() < static_cast<size_t>(kNoiseNeighbours)) {
          ++block.short_of_neighbours;
          continue;
        }
        std::partial_sort(near.begin(), near.begin() + kNoiseNeighbours, near.end());
        // Area per point: 16 neighbours within the 16th neighbour's distance r cover pi r^2 of surface (the nearest
        // neighbour distance of irregular samples is well below their spacing).
        block.spacing.push_back(std::sqrt(M_PI * near[kNoiseNeighbours - 1].first / kNoiseNeighbours));
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (int k = 0; k < kNoiseNeighbours; ++k) mean += cloud[near[k].second].getVector3fMap().cast<double>();
        mean /= kNoiseNeighbours;
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (int k = 0; k < kNoiseNeighbours; ++k) {
          const Eigen::Vector3d d = cloud[near[k].second].getVector3fMap().cast<double>() - mean;
          cov.noalias() += d * d.transpose();
        }
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
        block.noise.push_back(std::sqrt(std::max(0.0, solver.eigenvalues()(0)) / (kNoiseNeighbours - 3)));
      }
    });
    std::vector<double> spacing, noise;
    size_t short_of_neighbours = 0;
    for (const Block& block : blocks) {
      spacing.insert(spacing.end(), block.spacing.begin(), block.spacing.end());
      noise.insert(noise.end(), block.noise.begin(), block.noise.end());
      short_of_neighbours += block.short_of_neighbours;
    }
    // Most samples need their 16 neighbours inside the cell cube; otherwise the cells are too small.
    if (short_of_neighbours * 4 > spacing.size() + short_of_neighbours) continue;
    if (spacing.empty()) break;
    auto median = [](std::vector<double>& v) {
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      return v[v.size() / 2];
    };
    figures.samples = spacing.size();
    figures.spacing_m = median(spacing);
    // Noise from the smoother quarter of the surface (rough soil, edges and tubes would dominate a median), scaled
    // so that a surface of pure noise gives its sigma (the 25th percentile of a chi with 13 degrees of freedom is
    // 0.85 of its typical value).
    std::nth_element(noise.begin(), noise.begin() + noise.size() / 4, noise.end());
    figures.noise_m = noise[noise.size() / 4] / 0.85;
    return figures;
  }
  return figures;
}

struct PlaneFit {
  Eigen::Vector3d centroid;
  Eigen::Vector3d normal;
  double rms_m;
  Eigen::Matrix3d axes;  ///< columns: normal, then the two in-plane axes (largest spread first)
};

template <typename Points>
PlaneFit fitPlanePoints(const Points& points) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto& p : points) covariance.noalias() += (p - mean) * (p - mean).transpose();
  covariance /= static_cast<double>(points.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  PlaneFit fit;
  fit.centroid = mean;
  fit.normal = solver.eigenvectors().col(0);
  // The RMS point-to-plane distance of the least-squares plane is the root of the smallest eigenvalue.
  fit.rms_m = std::sqrt(std::max(0.0, solver.eigenvalues()(0)));
  fit.axes.col(0) = solver.eigenvectors().col(0);
  fit.axes.col(1) = solver.eigenvectors().col(2);
  fit.axes.col(2) = solver.eigenvectors().col(1);
  return fit;
}

PlaneFit fitPlane(const Cloud& cloud, const std::vector<int>& indices) {
  std::vector<Eigen::Vector3d> points;
  points.reserve(indices.size());
  for (int i : indices) points.push_back(cloud[i].getVector3fMap().cast<double>());
  return fitPlanePoints(points);
}

struct PatchCurvature {
  double per_m = std::numeric_limits<double>::infinity();  ///< largest absolute principal curvature
  double standard_error_per_m = 0.0;                       ///< of per_m, from the measured noise
};

// Largest absolute principal curvature of the quadric h = a u^2 + b uv + c v^2 + d u + e v + f fitted to the
// points in the plane's frame (u, v in-plane, h along the normal), and the standard error the cloud's noise alone
// gives it (covariance noise^2 (A^T A)^-1; not the residuals: a patch straddling two organs fits badly and must
// not earn a larger allowance for it).
PatchCurvature patchCurvature(const std::vector<Eigen::Vector3d>& points, const PlaneFit& plane, double noise_m) {
  PatchCurvature out;
  if (points.size() < 10) return out;
  Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> atb = Eigen::Matrix<double, 6, 1>::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d local = plane.axes.transpose() * (p - plane.centroid);
    const double h = local(0), u = local(1), v = local(2);
    Eigen::Matrix<double, 6, 1> row;
    row << u * u, u * v, v * v, u, v, 1.0;
    ata.noalias() += row * row.transpose();
    atb.noalias() += row * h;
  }
  const auto solver = ata.ldlt();
  const Eigen::Matrix<double, 6, 1> q = solver.solve(atb);
  if (!q.allFinite()) return out;
  Eigen::Matrix2d hessian;
  hessian << 2.0 * q(0), q(1), q(1), 2.0 * q(2);
  const Eigen::Vector2d k = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(hessian).eigenvalues();
  out.per_m = std::max(std::abs(k(0)), std::abs(k(1)));
  if (noise_m > 0.0) {
    const Eigen::Matrix<double, 6, 6> covariance =
        noise_m * noise_m * solver.solve(Eigen::Matrix<double, 6, 6>::Identity());
    // Principal curvatures are eigenvalues of [[2a, b], [b, 2c]]: their error is about that of 2a or 2c and b.
    const double se2 = 4.0 * std::max(covariance(0, 0), covariance(2, 2)) + covariance(1, 1);
    out.standard_error_per_m = std::isfinite(se2) ? std::sqrt(std::max(0.0, se2)) : 0.0;
  }
  return out;
}

constexpr float kRightAngle = 0.5f * static_cast<float>(M_PI);
// Far above approxAtan2's error (1e-5 rad) and float rounding, so that a gap it puts past the limit is past it.
constexpr float kApproxGapMargin = 1e-3f;

// atan2(y, x) to within 1e-5 rad (Abramowitz & Stegun 4.4.47 on [0, 1], then by octant): std::atan2 took most of
// the edge test's time. The axes' signs follow std::atan2 (-pi for y = -0, x < 0).
float approxAtan2(float y, float x) {
  const float ax = std::abs(x), ay = std::abs(y);
  const float longer = std::max(ax, ay);
  if (!(longer > 0.0f) || !std::isfinite(longer)) return std::atan2(y, x);
  const float t = std::min(ax, ay) / longer;
  const float t2 = t * t;
  float angle = t * (0.9998660f + t2 * (-0.3302995f + t2 * (0.1801410f + t2 * (-0.0851330f + t2 * 0.0208351f))));
  if (ay > ax) angle = kRightAngle - angle;
  if (std::signbit(x)) angle = static_cast<float>(M_PI) - angle;
  return std::copysign(angle, y);
}

// The largest gap between neighbouring directions (angles in radians, sorted here), the wrap-around included.
float largestAngularGap(std::vector<float>& angles) {
  std::sort(angles.begin(), angles.end());
  float gap = angles.front() + 2.0f * static_cast<float>(M_PI) - angles.back();
  for (size_t a = 1; a < angles.size(); ++a) gap = std::max(gap, angles[a] - angles[a - 1]);
  return gap;
}

// The largest gap between the directions (offsets on a tangent plane: along e1, along e2), from approxAtan2: within
// 2 x 1e-5 rad of the gap of std::atan2's angles.
float approxLargestGap(const std::vector<std::pair<float, float>>& planar, std::vector<float>& angles) {
  angles.clear();
  for (const auto& [along_e1, along_e2] : planar) angles.push_back(approxAtan2(along_e2, along_e1));
  return largestAngularGap(angles);
}

// Whether the directions leave a gap of more than 90 degrees between std::atan2's angles. The approximate gap decides
// unless it is near the limit; there the exact angles do.
bool hasWideGap(const std::vector<std::pair<float, float>>& planar, std::vector<float>& angles) {
  const float gap = approxLargestGap(planar, angles);
  if (std::abs(gap - kRightAngle) > kApproxGapMargin) return gap > kRightAngle;
  angles.clear();
  for (const auto& [along_e1, along_e2] : planar) angles.push_back(std::atan2(along_e2, along_e1));
  return largestAngularGap(angles) > kRightAngle;
}

// Per point of the segment (same order as segment.indices): the distance to the segment's edge along the
// surface. Edge points have an angular gap of more than 90 degrees among their segment neighbours within 2.5
// voxels, projected on their tangent plane (the test of pcl::BoundaryEstimation); distances spread from them by
// Dijkstra over the shared neighbour lists. `position` maps a cloud index to its place in segment.indices.
std::vector<float> edgeDistances(const Cloud& cloud, const Normals& normals, const NeighbourLists& lists,
                                 const std::vector<int>& labels, const std::vector<int>& position,
                                 const LeafSegmentInfo& segment, double voxel_m, int edge_neighbours) {
  const size_t n = segment.indices.size();
  const int id = static_cast<int>(segment.id);
  std::vector<float> distance(n, std::numeric_limits<float>::infinity());
  const double base_radius = 2.5 * voxel_m;
  const ColumnGrid grid = columnGrid(cloud, segment.indices, base_radius);
  using Item = std::pair<float, int>;  // distance, position in segment.indices
  std::vector<Item> heap;
  std::vector<std::pair<float, float>> planar;  // neighbour offsets on the tangent plane (along e1, e2)
  std::vector<float> angles;
  for (size_t k = 0; k < n; ++k) {
    const int i = segment.indices[k];
    const Eigen::Vector3f p = cloud[i].getVector3fMap();
    const Eigen::Vector3f normal = normals[i].getNormalVector3fMap();
    const Eigen::Vector3f e1 = normal.unitOrthogonal();
    const Eigen::Vector3f e2 = normal.cross(e1);
    // Irregular, uneven samples (photogrammetry) leave gaps between close neighbours inside a surface: there the
    // test looks as far as the edge_neighbours-th nearest point of the cloud.
    double radius = base_radius;
    if (edge_neighbours > 0 && lists.counts[i] > 1) {
      const int k = std::min(edge_neighbours, lists.counts[i] - 1);
      radius = std::max(radius, static_cast<double>(std::sqrt(lists.sqrRow(i)[k])));
    }
    planar.clear();
    grid.forEachWithin(p, radius, [&](int j, float d2) {
      if (d2 <= 0.0f) return;
      const Eigen::Vector3f d = cloud[j].getVector3fMap() - p;
      planar.push_back({d.dot(e1), d.dot(e2)});
    });
    const bool edge = planar.size() < 3 || hasWideGap(planar, angles);
    if (edge) {
      distance[k] = 0.0f;
      heap.push_back({0.0f, static_cast<int>(k)});
    }
  }
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue(std::greater<Item>(), std::move(heap));
  while (!queue.empty()) {
    const auto [d, k] = queue.top();
    queue.pop();
    if (d > distance[k]) continue;
    const int i = segment.indices[k];
    const int* row = lists.row(i);
    const float* sqr = lists.sqrRow(i);
    for (int j = 1; j < lists.counts[i]; ++j) {
      if (labels[row[j]] != id) continue;
      const int m = position[row[j]];
      const float nd = d + std::sqrt(sqr[j]);
      if (nd < distance[m]) {
        distance[m] = nd;
        queue.push({nd, m});
      }
    }
  }
  return distance;
}

// The probe-scale test of a candidate at `candidate.position` (a point of `segment`, `edge_m` from its edge): edge
// distance, patch flatness, curvature, tilt and organ shape; on success fills the patch fields, the patch normal and
// the score. The segmenter's supervoxel candidates and ProbeSpotTester's spots both go through it.
SpotRejection probeScaleTest(const Cloud& cloud, const ColumnGrid& grid, float edge_m, const LeafSegmentInfo& segment,
                             const LeafSegmenterConfig& config, const Eigen::Vector3d& up, double noise_m,
                             ProbeTarget& candidate, std::vector<Eigen::Vector3d>& patch) {
  const double radius = config.patchRadius();
  const double cos_tilt = std::cos(config.max_normal_tilt_deg * kDegToRad);
  candidate.edge_distance_m = std::isfinite(edge_m) ? edge_m : segment.length_m;
  if (candidate.edge_distance_m < radius) return SpotRejection::kNearEdge;
  // The patch holds every point of the cloud within the radius, whatever its segment: another organ inside the
  // footprint makes it rough.
  auto gather = [&](double r) {
    patch.clear();
    grid.forEachWithin(candidate.position.cast<float>(), r,
                       [&](int j, float) { patch.push_back(cloud[j].getVector3fMap().cast<double>()); });
  };
  gather(radius);
  const PlaneFit fit = fitPlanePoints(patch);
  candidate.patch_rms_m = fit.rms_m;
  const PatchCurvature curvature = patchCurvature(patch, fit, noise_m);
  candidate.patch_curvature_per_m = curvature.per_m;
  const Eigen::Vector3d normal = fit.normal.dot(up) < 0.0 ? -fit.normal : fit.normal;
  // A noisy sample is off the surface by the noise; its foot on the patch's plane is off by noise / sqrt(n).
  if (config.project_target_to_patch) {
    candidate.position -= (candidate.position - fit.centroid).dot(fit.normal) * fit.normal;
  }
  if (!(fit.rms_m < config.max_plane_rms_m)) return SpotRejection::kRoughPatch;
  // Curved beyond the limit by more than the noise can bend a quadric (curvature_noise_z standard errors).
  if (!(candidate.patch_curvature_per_m - config.curvature_noise_z * curvature.standard_error_per_m <=
        config.max_patch_curvature_per_m)) {
    return SpotRejection::kCurvedPatch;
  }
  if (normal.dot(up) < cos_tilt) return SpotRejection::kTilted;
  // Organ scale: around a stem, sheath, stake or rim the surface turns about the organ's axis (principal
  // curvature 1 / radius) even where a probe-sized patch of noisy points looks flat; a blade bends gently.
  if (config.organ_radius_m > radius) {
    gather(config.organ_radius_m);
    const PatchCurvature organ = patchCurvature(patch, fitPlanePoints(patch), noise_m);
    if (!(organ.per_m - config.curvature_noise_z * organ.standard_error_per_m <= config.max_organ_curvature_per_m)) {
      return SpotRejection::kRoundOrgan;
    }
  }
  candidate.normal = normal;
  candidate.patch_radius_m = radius;
  // Grow the patch while it stays flat and inside the leaf (up to twice the required radius); the direction is
  // the normal of the largest flat patch (a probe-sized average, steadier than the required radius alone).
  for (double r = radius * 1.25; r <= 2.0 * radius + 1e-9 && r <= candidate.edge_distance_m; r += 0.25 * radius) {
    gather(r);
    const PlaneFit grown = fitPlanePoints(patch);
    if (!(grown.rms_m < config.max_plane_rms_m)) break;
    candidate.patch_radius_m = r;
    candidate.normal = grown.normal.dot(up) < 0.0 ? -grown.normal : grown.normal;
  }
  candidate.score = candidate.patch_radius_m / radius + std::min(candidate.edge_distance_m, 3.0 * radius) / radius -
                    candidate.patch_rms_m / config.max_plane_rms_m -
                    candidate.patch_curvature_per_m / config.max_patch_curvature_per_m;
  return SpotRejection::kNone;
}

void countRejection(SpotRejection rejection, CandidateRejections& rejected) {
  switch (rejection) {
    case SpotRejection::kNearEdge:
      ++rejected.near_edge;
      break;
    case SpotRejection::kRoughPatch:
      ++rejected.rough_patch;
      break;
    case SpotRejection::kCurvedPatch:
      ++rejected.curved_patch;
      break;
    case SpotRejection::kTilted:
      ++rejected.tilted;
      break;
    case SpotRejection::kRoundOrgan:
      ++rejected.round_organ;
      break;
    case SpotRejection::kNone:
    case SpotRejection::kOffSegment:
      break;
  }
}

struct SegmentCandidates {
  std::vector<ProbeTarget> targets;
  CandidateRejections rejected;
};

// VCCS on one segment and a plane fit per supervoxel (paper); then the probe-scale test at the supervoxel's most
// central member: edge distance, patch flatness, curvature and tilt. `normals` may be null (plain pipeline: no
// probe-scale test, the paper's target = the point closest to the supervoxel centroid).
SegmentCandidates segmentCandidates(const Cloud& cloud, const Normals* normals, const std::vector<float>* edges,
                                    const ColumnGrid* grid, const LeafSegmentInfo& segment,
                                    const LeafSegmenterConfig& config, const Eigen::Vector3d& up, double noise_m) {
  SegmentCandidates out;
  auto sub_cloud = std::make_shared<Cloud>();
  sub_cloud->reserve(segment.indices.size());
  for (int i : segment.indices) sub_cloud->push_back(cloud[i]);
  Normals::Ptr sub_normals;
  if (normals) {
    sub_normals = std::make_shared<Normals>();
    sub_normals->reserve(segment.indices.size());
    for (int i : segment.indices) sub_normals->push_back((*normals)[i]);
  }
  const std::vector<std::vector<int>> supervoxels =
      detail::supervoxelMembers(sub_cloud, sub_normals, pclParams(config));
  const bool probe_scale = normals && edges && grid;
  static const std::vector<float> kNoEdges;
  const std::vector<float>& edge = probe_scale ? *edges : kNoEdges;
  const double radius = config.patchRadius();
  std::vector<Eigen::Vector3d> patch;
  for (const auto& indices : supervoxels) {
    if (indices.size() < static_cast<size_t>(std::max(3, config.sv_min_points))) {
      ++out.rejected.small_or_rough_supervoxel;
      continue;
    }
    const PlaneFit plane = fitPlane(*sub_cloud, indices);
    if (!(plane.rms_m < config.max_plane_rms_m)) {
      ++out.rejected.small_or_rough_supervoxel;
      continue;
    }
    // Paper's target: the member closest to the centroid; probe-scale: the most central member (largest edge
    // distance), closer to the centroid on ties.
    int chosen = indices.front();
    float best = std::numeric_limits<float>::max();
    float best_edge = -1.0f;
    const Eigen::Vector3f centroid = plane.centroid.cast<float>();
    for (int i : indices) {
      const float d = ((*sub_cloud)[i].getVector3fMap() - centroid).squaredNorm();
      const float e = probe_scale ? std::min(edge[i], static_cast<float>(2.0 * radius)) : 0.0f;
      if (e > best_edge || (e == best_edge && d < best)) {
        best = d;
        best_edge = e;
        chosen = i;
      }
    }
    ProbeTarget candidate;
    candidate.segment = segment.id;
    candidate.position = (*sub_cloud)[chosen].getVector3fMap().cast<double>();
    candidate.normal = plane.normal.dot(up) < 0.0 ? -plane.normal : plane.normal;
    candidate.rms_m = plane.rms_m;
    candidate.supervoxel_points = indices.size();
    if (!probe_scale) {
      out.targets.push_back(candidate);
      continue;
    }
    const SpotRejection rejection =
        probeScaleTest(cloud, *grid, edge[chosen], segment, config, up, noise_m, candidate, patch);
    if (rejection != SpotRejection::kNone) {
      countRejection(rejection, out.rejected);
      continue;
    }
    out.targets.push_back(candidate);
  }
  std::stable_sort(out.targets.begin(), out.targets.end(),
                   [](const ProbeTarget& a, const ProbeTarget& b) { return a.score > b.score; });
  return out;
}

// The soil (or a pot's flat top) as found in the cloud: the 3-bin window of heights (along up) holding the most
// near-horizontal points (normal within 20 deg of up), accepted when it holds >= 15 % of them, lies in the lowest
// 30 % of their height range with >= 5 cm above it, and surrounds the plant.
void findSoil(const Cloud& cloud, const Normals& normals, const Eigen::Vector3d& up, double bin_m,
              CloudFigures& figures) {
  const Eigen::Vector3f upf = up.cast<float>();
  const float cos_horizontal = std::cos(static_cast<float>(20.0 * kDegToRad));
  // Heights of near-horizontal points only (pot walls below the soil, seen by photogrammetry, do not count).
  std::vector<float> heights;
  float lo = std::numeric_limits<float>::max(), hi = std::numeric_limits<float>::lowest();
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (normals[i].getNormalVector3fMap().dot(upf) <= cos_horizontal) continue;
    const float h = cloud[i].getVector3fMap().dot(upf);
    lo = std::min(lo, h);
    hi = std::max(hi, h);
    heights.push_back(h);
  }
  if (heights.size() < 100 || hi - lo < 0.05f) return;
  const int bins = static_cast<int>((hi - lo) / bin_m) + 1;
  std::vector<size_t> count(static_cast<size_t>(bins) + 2, 0);
  for (float h : heights) ++count[static_cast<size_t>((h - lo) / bin_m) + 1];
  size_t best = 0;
  int best_bin = 0;
  for (int b = 1; b <= bins; ++b) {
    const size_t window = count[b - 1] + count[b] + count[b + 1];
    if (window > best) {
      best = window;
      best_bin = b;
    }
  }
  const double centre = lo + (best_bin - 0.5) * bin_m;
  if (best * 100 < heights.size() * 15 || centre > lo + 0.3 * (hi - lo) || hi - centre < 0.05) return;
  // Soil lies all around the plant: the level's points must cover at least 6 of 8 sectors around the cloud's
  // centre (a large flat leaf at the bottom of a scan that misses the soil covers one or two).
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  for (const auto& p : cloud) centroid += p.getVector3fMap();
  centroid /= static_cast<float>(cloud.size());
  const Eigen::Vector3f e1 = upf.unitOrthogonal(), e2 = upf.cross(e1);
  std::array<size_t, 8> sectors{};
  double sum = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const float h = cloud[i].getVector3fMap().dot(upf);
    if (std::abs(h - centre) > 1.5 * bin_m || normals[i].getNormalVector3fMap().dot(upf) <= cos_horizontal) continue;
    sum += h;
    ++n;
    const Eigen::Vector3f d = cloud[i].getVector3fMap() - centroid;
    const double azimuth = std::atan2(d.dot(e2), d.dot(e1)) + M_PI;
    ++sectors[std::min<size_t>(7, static_cast<size_t>(azimuth / (0.25 * M_PI)))];
  }
  const auto covered = std::count_if(sectors.begin(), sectors.end(), [&](size_t c) { return c * 100 >= n; });
  if (covered < 6) return;
  figures.soil_found = true;
  figures.soil_height_m = sum / static_cast<double>(std::max<size_t>(1, n));
}

// Principal extents of a segment (4 sigma along the first two principal axes).
void segmentShape(const Cloud& cloud, LeafSegmentInfo& segment) {
  if (segment.indices.size() < 3) return;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (int i : segment.indices) {
    const Eigen::Vector3d d = cloud[i].getVector3fMap().cast<double>() - segment.centroid;
    covariance.noalias() += d * d.transpose();
  }
  covariance /= static_cast<double>(segment.indices.size());
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance).eigenvalues();
  segment.length_m = 4.0 * std::sqrt(std::max(0.0, ev(2)));
  segment.width_m = 4.0 * std::sqrt(std::max(0.0, ev(1)));
  segment.elongation = segment.width_m > 0.0 ? segment.length_m / segment.width_m : 0.0;
}

LeafSegmentInfo makeSegment(const Cloud& cloud, std::vector<int> indices, uint32_t id, double voxel_size_m) {
  LeafSegmentInfo segment;
  segment.id = id;
  segment.points = indices.size();
  segment.area_m2 = static_cast<double>(indices.size()) * voxel_size_m * voxel_size_m;
  for (int i : indices) segment.centroid += cloud[i].getVector3fMap().cast<double>();
  segment.centroid /= static_cast<double>(std::max<size_t>(1, indices.size()));
  segment.indices = std::move(indices);
  segmentShape(cloud, segment);
  return segment;
}

void explainEmpty(LeafSegmentation& result, const Clusters& clusters, const LeafSegmenterConfig& config) {
  if (result.segments.empty()) {
    result.empty_reason = "no leaf segment: region growing found " + std::to_string(clusters.total) + " cluster(s); " +
                          std::to_string(clusters.rejected_size) + " outside " +
                          std::to_string(config.minClusterPoints()) + ".." + std::to_string(config.maxClusterPoints()) +
                          " points, " + std::to_string(clusters.rejected_position) + " outside the position box, " +
                          std::to_string(result.rejected_clusters_soil) + " at the soil, " +
                          std::to_string(result.rejected_clusters_shape) + " narrower than the probe patch";
  } else if (result.candidates.empty()) {
    const CandidateRejections& r = result.rejected_candidates;
    result.empty_reason = "no probing candidate in " + std::to_string(result.segments.size()) +
                          " segment(s): supervoxels too small or with a plane-fit RMS above " +
                          formatShort(config.max_plane_rms_m) + " m: " + std::to_string(r.small_or_rough_supervoxel) +
                          "; probe patch (radius " + formatShort(config.patchRadius()) + " m) near the edge " +
                          std::to_string(r.near_edge) + ", rough " + std::to_string(r.rough_patch) + ", curved " +
                          std::to_string(r.curved_patch) + ", tilted " + std::to_string(r.tilted);
  }
}

}  // namespace

struct ProbeSpotTester::Data {
  Cloud::Ptr cloud;
  std::vector<int> labels;    ///< per point of cloud: segment id or -1
  std::vector<float> edge_m;  ///< per point of cloud: distance to its segment's edge (0 off every segment)
  std::vector<LeafSegmentInfo> segments;
  LeafSegmenterConfig config;  ///< as the segmentation ran (presets and derived parameters applied)
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  double noise_m = 0.0;
  std::unique_ptr<ColumnGrid> grid;  ///< every point of cloud, cells of a patch radius
};

std::string toString(SpotRejection rejection) {
  switch (rejection) {
    case SpotRejection::kNone:
      return "candidate";
    case SpotRejection::kOffSegment:
      return "off the segment";
    case SpotRejection::kNearEdge:
      return "near the edge";
    case SpotRejection::kRoughPatch:
      return "rough patch";
    case SpotRejection::kCurvedPatch:
      return "curved patch";
    case SpotRejection::kTilted:
      return "tilted";
    case SpotRejection::kRoundOrgan:
      return "round organ";
  }
  return "?";
}

double ProbeSpotTester::patchRadius() const { return data_->config.patchRadius(); }

ProbeSpotTester::Spot ProbeSpotTester::test(uint32_t segment, const Eigen::Vector3d& point) const {
  const Data& d = *data_;
  Spot spot;
  const auto info =
      std::find_if(d.segments.begin(), d.segments.end(), [&](const LeafSegmentInfo& s) { return s.id == segment; });
  int nearest = -1;
  float best = std::numeric_limits<float>::max();
  if (info != d.segments.end()) {
    d.grid->forEachWithin(point.cast<float>(), d.config.patchRadius(), [&](int j, float d2) {
      if (d.labels[static_cast<size_t>(j)] == static_cast<int>(segment) && d2 < best) {
        best = d2;
        nearest = j;
      }
    });
  }
  if (nearest < 0) {
    spot.rejection = SpotRejection::kOffSegment;
    return spot;
  }
  ProbeTarget candidate;
  candidate.segment = segment;
  candidate.position = (*d.cloud)[static_cast<size_t>(nearest)].getVector3fMap().cast<double>();
  candidate.normal = d.up;
  std::vector<Eigen::Vector3d> patch;
  spot.rejection = probeScaleTest(*d.cloud, *d.grid, d.edge_m[static_cast<size_t>(nearest)], *info, d.config, d.up,
                                  d.noise_m, candidate, patch);
  if (spot.rejection == SpotRejection::kNone) {
    candidate.rms_m = candidate.patch_rms_m;  // no supervoxel: the patch's fit is the plane fit at this spot
    spot.target = candidate;
  }
  return spot;
}

std::vector<ProbeTarget> ProbeSpotTester::candidatesAround(uint32_t segment, const Eigen::Vector3d& centre,
                                                           double spacing_m, double max_distance_m,
                                                           AroundCounts* counts) const {
  const Data& d = *data_;
  std::vector<ProbeTarget> out;
  const auto info =
      std::find_if(d.segments.begin(), d.segments.end(), [&](const LeafSegmentInfo& s) { return s.id == segment; });
  if (info == d.segments.end()) return out;
  // The segment's points by distance from the centre; each point farther than spacing_m from every spot picked
  // before is the next spot (the first: the point nearest the centre).
  std::vector<std::pair<double, int>> by_distance;
  for (int i : info->indices) {
    const double r = ((*d.cloud)[static_cast<size_t>(i)].getVector3fMap().cast<double>() - centre).norm();
    if (r <= max_distance_m) by_distance.emplace_back(r, i);
  }
  std::sort(by_distance.begin(), by_distance.end());
  std::vector<Eigen::Vector3d> picked;
  const double spacing2 = spacing_m * spacing_m;
  for (const auto& [r, i] : by_distance) {
    const Eigen::Vector3d p = (*d.cloud)[static_cast<size_t>(i)].getVector3fMap().cast<double>();
    if (std::any_of(picked.begin(), picked.end(),
                    [&](const Eigen::Vector3d& q) { return (q - p).squaredNorm() < spacing2; })) {
      continue;
    }
    picked.push_back(p);
    Spot spot = test(segment, p);
    if (counts) {
      ++counts->spots;
      spot.target ? ++counts->passed : ++counts->rejected[spot.rejection];
    }
    if (spot.target) out.push_back(std::move(*spot.target));
  }
  return out;
}

LeafSegmenterConfig deriveConfigFromData(const LeafSegmenterConfig& base, const CloudFigures& figures,
                                         std::vector<std::string>* warnings) {
  LeafSegmenterConfig c = base;
  auto warn = [&](const std::string& text) {
    if (warnings) warnings->push_back(text);
  };
  if (figures.samples == 0 || !(figures.spacing_m > 0.0)) {
    warn("auto resolution: the point spacing could not be measured; the configured parameters are used");
    return c;
  }
  // Voxel: the data's spacing when it is coarser than the configured voxel (a finer grid only adds empty cells).
  const double spacing = std::ceil(figures.spacing_m * 1e4) * 1e-4;
  if (spacing > 1.2 * base.voxel_size_m) c.voxel_size_m = spacing;
  c.sv_voxel_resolution_m = c.voxel_size_m;
  // Normals: the PCA normal of k points at spacing s with noise sigma errs by about 2 sqrt(pi) sigma / (s k)
  // radians; k is chosen so that this is a quarter of the smoothness angle (never below the configured count).
  const double smooth_rad = base.rg_smoothness_deg * kDegToRad;
  const double ratio = figures.noise_m / c.voxel_size_m;
  const int k_noise = static_cast<int>(std::ceil(2.0 * std::sqrt(M_PI) * ratio / (0.25 * smooth_rad)));
  c.normal_neighbours = std::clamp(k_noise, base.normal_neighbours, 80);
  c.exact_neighbours = c.exact_neighbours || c.normal_neighbours > base.normal_neighbours;
  // Supervoxels: seeds at least 8 voxels and two probe patches apart; the minimum size keeps its area.
  c.sv_seed_resolution_m = std::max({base.sv_seed_resolution_m, 8.0 * c.voxel_size_m, 2.0 * base.patchRadius()});
  const double area_scale = (base.voxel_size_m / c.voxel_size_m) * (base.voxel_size_m / c.voxel_size_m);
  c.sv_min_points = std::max(8, static_cast<int>(std::lround(base.sv_min_points * area_scale)));
  // The patch must hold enough points to measure its flatness and curvature: radius >= 2.5 voxels (~20 points).
  if (base.patchRadius() < 2.5 * c.voxel_size_m) c.patch_margin_m = 2.5 * c.voxel_size_m - 0.5 * base.probe_footprint_m;
  // Flatness cannot be checked below the noise.
  c.max_plane_rms_m = std::max(base.max_plane_rms_m, base.noise_rms_factor * figures.noise_m);
  if (c.max_plane_rms_m > base.max_plane_rms_m) {
    warn("auto resolution: measured noise " + formatShort(figures.noise_m) + " m exceeds what the " +
         formatShort(base.max_plane_rms_m) + " m flatness limit can tell apart; the RMS limit is raised to " +
         formatShort(c.max_plane_rms_m) + " m (flatness is checked only to the noise)");
  }
  // Outside what the method can handle.
  const double radius = base.patchRadius();
  if (c.patchRadius() > radius) {
    warn("point spacing " + formatShort(c.voxel_size_m) + " m is coarse for the probe patch (radius " +
         formatShort(radius) + " m): the patch radius is raised to " + formatShort(c.patchRadius()) +
         " m (2.5 voxels) so that its flatness and curvature can be measured");
  }
  if (figures.noise_m > 0.25 * radius) {
    warn("noise " + formatShort(figures.noise_m) + " m is large against the probe patch (radius " +
         formatShort(radius) + " m): tubes and leaves cannot be told apart reliably");
  }
  if (c.normal_neighbours >= 80) {
    warn("noise " + formatShort(figures.noise_m) + " m against spacing " + formatShort(c.voxel_size_m) +
         " m needs more than 80 neighbours per normal; region growing will fragment");
  }
  return c;
}

int LeafSegmenterConfig::minClusterPoints() const {
  const double scale = (kReferenceVoxelM / voxel_size_m) * (kReferenceVoxelM / voxel_size_m);
  return std::max(1, static_cast<int>(std::lround(rg_min_cluster_points_at_1mm * scale)));
}

int LeafSegmenterConfig::maxClusterPoints() const {
  const double scale = (kReferenceVoxelM / voxel_size_m) * (kReferenceVoxelM / voxel_size_m);
  return std::max(1, static_cast<int>(std::lround(rg_max_cluster_points_at_1mm * scale)));
}

namespace {

// Every key of the leaf_segmentation section (and of a preset) with its range and the cross-field checks.
void readLeafSegmenterKeys(YamlReader& r, LeafSegmenterConfig& c) {
  r.read("voxel_size_m", c.voxel_size_m, 1e-4, 0.02);
  r.read("normal_neighbours", c.normal_neighbours, 3, 200);
  r.read("exact_neighbours", c.exact_neighbours);
  r.read("normal_up", c.normal_up);
  r.read("rg_neighbours", c.rg_neighbours, 1, 200);
  r.read("rg_residual_threshold_m", c.rg_residual_threshold_m, 0.0, 1.0);
  r.read("rg_smoothness_deg", c.rg_smoothness_deg, 0.1, 90.0);
  r.read("rg_curvature_threshold", c.rg_curvature_threshold, 0.0, 1.0);
  r.read("rg_min_cluster_points_at_1mm", c.rg_min_cluster_points_at_1mm, 1, 100000000);
  r.read("rg_max_cluster_points_at_1mm", c.rg_max_cluster_points_at_1mm, 1, 100000000);
  r.read("segment_box_min_m", c.segment_box_min_m);
  r.read("segment_box_max_m", c.segment_box_max_m);
  r.read("sv_voxel_resolution_m", c.sv_voxel_resolution_m, 1e-4, 0.05);
  r.read("sv_seed_resolution_m", c.sv_seed_resolution_m, 1e-3, 0.5);
  r.read("sv_spatial_importance", c.sv_spatial_importance, 0.0, 100.0);
  r.read("sv_normal_importance", c.sv_normal_importance, 0.0, 100.0);
  r.read("sv_color_importance", c.sv_color_importance, 0.0, 100.0);
  r.read("sv_use_single_camera_transform", c.sv_use_single_camera_transform);
  r.read("sv_min_points", c.sv_min_points, 3, 1000000);
  r.read("max_plane_rms_m", c.max_plane_rms_m, 1e-6, 0.1);
  r.read("threads", c.threads, 0, 256);
  r.read("max_extent_m", c.max_extent_m, 0.01, 1000.0);
  r.read("max_median_spacing_m", c.max_median_spacing_m, 1e-4, 10.0);
  r.read("probe_footprint_m", c.probe_footprint_m, 0.0, 0.2);
  r.read("patch_margin_m", c.patch_margin_m, 0.0, 0.1);
  r.read("max_patch_curvature_per_m", c.max_patch_curvature_per_m, 0.0, 1e4);
  r.read("max_normal_tilt_deg", c.max_normal_tilt_deg, 0.0, 90.0);
  r.read("reject_narrow_segments", c.reject_narrow_segments);
  r.read("soil_clearance_m", c.soil_clearance_m, 0.0, 1.0);
  r.read("auto_resolution", c.auto_resolution);
  r.read("noise_rms_factor", c.noise_rms_factor, 0.5, 10.0);
  r.read("edge_neighbours", c.edge_neighbours, 0, 200);
  r.read("curvature_noise_z", c.curvature_noise_z, 0.0, 10.0);
  r.read("organ_radius_m", c.organ_radius_m, 0.0, 0.1);
  r.read("max_organ_curvature_per_m", c.max_organ_curvature_per_m, 0.0, 1e4);
  r.read("project_target_to_patch", c.project_target_to_patch);
  if (c.rg_min_cluster_points_at_1mm > c.rg_max_cluster_points_at_1mm) {
    r.fail("rg_min_cluster_points_at_1mm", "must not exceed rg_max_cluster_points_at_1mm");
  }
  if (c.sv_seed_resolution_m <= c.sv_voxel_resolution_m) {
    r.fail("sv_seed_resolution_m", "must be larger than sv_voxel_resolution_m");
  }
  for (int i = 0; i < 3; ++i) {
    if (c.segment_box_min_m[i] > c.segment_box_max_m[i]) r.fail("segment_box_min_m", "must not exceed the max");
  }
  if (Eigen::Vector3d(c.normal_up[0], c.normal_up[1], c.normal_up[2]).norm() < 1e-9) {
    r.fail("normal_up", "must not be the zero vector");
  }
}

Result<LeafSegmenterConfig> applyPresetNode(const LeafSegmenterConfig& base, const YAML::Node& node,
                                            const std::string& file, const std::string& name) {
  LeafSegmenterConfig c = base;
  YamlReader r(node, file, "leaf_segmentation.presets." + name);
  readLeafSegmenterKeys(r, c);
  if (auto status = r.finish(); !status) return Error{status.error()};
  c.preset = name;
  return c;
}

}  // namespace

Result<LeafSegmenterConfig> loadLeafSegmenterConfig(const YAML::Node& node, const std::string& file) {
  LeafSegmenterConfig c;
  YamlReader r(node, file, "leaf_segmentation");
  readLeafSegmenterKeys(r, c);
  const YAML::Node presets = r.raw("presets");
  if (auto status = r.finish(); !status) return Error{status.error()};
  if (presets && !presets.IsNull()) {
    if (!presets.IsMap()) return Error{file + ": leaf_segmentation.presets must be a map of named presets"};
    for (const auto& entry : presets) {
      const std::string name = entry.first.as<std::string>();
      if (!entry.second.IsMap()) return Error{file + ": leaf_segmentation.presets." + name + " must be a map"};
      // Checked now, applied later onto the config as the caller leaves it (e.g. with a probe's footprint).
      if (auto checked = applyPresetNode(c, entry.second, file, name); !checked) return Error{checked.error()};
      c.presets[name] = std::make_shared<const YAML::Node>(YAML::Clone(entry.second));
      c.presets_file = file;
    }
  }
  return c;
}

Result<LeafSegmenterConfig> applyLeafSegmenterPreset(const LeafSegmenterConfig& base, const std::string& name) {
  const auto found = base.presets.find(name);
  if (found == base.presets.end()) {
    std::string known;
    for (const auto& [preset, node] : base.presets) known += (known.empty() ? "" : ", ") + preset;
    return Error{"unknown leaf segmentation preset '" + name + "' (known: " + (known.empty() ? "none" : known) + ")"};
  }
  return applyPresetNode(base, *found->second, base.presets_file, name);
}

namespace {

// The stages of LeafSegmenter::segment, in order; each fills its part of the result.

// The configuration the data asks for: the coarse preset for noise the paper's flatness limit cannot tell apart
// (auto), parameters derived from the measured spacing and noise (auto), a patch large enough to measure. May
// re-voxelise result.cloud at the derived voxel size.
Result<LeafSegmenterConfig> configForData(const Cloud& input, const LeafSegmenterConfig& configured,
                                          LeafSegmentation& result) {
  LeafSegmenterConfig config = configured;
  if (configured.auto_resolution && configured.preset.empty() && configured.presets.count(kCoarsePreset) &&
      result.figures.samples > 0 && configured.noise_rms_factor * result.figures.noise_m > configured.max_plane_rms_m) {
    // Noise the paper's flatness limit cannot tell apart: coarse data (photogrammetry, depth cameras).
    auto coarse = applyLeafSegmenterPreset(configured, kCoarsePreset);
    if (!coarse) return Error{coarse.error()};
    config = std::move(*coarse);
    result.warnings.push_back("auto resolution: measured noise " + formatShort(result.figures.noise_m) +
                              " m needs an RMS limit above " + formatShort(configured.max_plane_rms_m) + " m: the '" +
                              kCoarsePreset + "' preset is used");
  }
  if (config.auto_resolution) {
    const double configured_voxel_m = config.voxel_size_m;
    config = deriveConfigFromData(config, result.figures, &result.warnings);
    if (config.voxel_size_m != configured_voxel_m) result.cloud = voxelGridFast(input, config.voxel_size_m);
  } else if (result.figures.samples > 0) {
    if (result.figures.spacing_m > 1.5 * configured.voxel_size_m ||
        configured.noise_rms_factor * result.figures.noise_m > configured.max_plane_rms_m) {
      result.warnings.push_back("measured spacing " + formatShort(result.figures.spacing_m) + " m and noise " +
                                formatShort(result.figures.noise_m) + " m do not suit voxel_size_m " +
                                formatShort(configured.voxel_size_m) + " m / max_plane_rms_m " +
                                formatShort(configured.max_plane_rms_m) +
                                " m; run with auto_resolution (segment_leaves --auto)");
    }
  }
  if (config.patchRadius() < 2.5 * config.voxel_size_m) {
    // The patch must hold enough points (~20) to measure its flatness and curvature.
    config.patch_margin_m = 2.5 * config.voxel_size_m - 0.5 * config.probe_footprint_m;
    result.warnings.push_back("the probe patch is raised to a radius of " + formatShort(config.patchRadius()) +
                              " m (2.5 voxels of " + formatShort(config.voxel_size_m) +
                              " m) so that its flatness and curvature can be measured");
  }
  return config;
}

EffectiveParameters effectiveParameters(const LeafSegmenterConfig& config) {
  EffectiveParameters used;
  used.auto_resolution = config.auto_resolution;
  used.preset = config.preset;
  used.voxel_size_m = config.voxel_size_m;
  used.normal_neighbours = config.normal_neighbours;
  used.rg_neighbours = config.rg_neighbours;
  used.min_cluster_points = config.minClusterPoints();
  used.max_cluster_points = config.maxClusterPoints();
  used.sv_voxel_resolution_m = config.sv_voxel_resolution_m;
  used.sv_seed_resolution_m = config.sv_seed_resolution_m;
  used.sv_min_points = config.sv_min_points;
  used.max_plane_rms_m = config.max_plane_rms_m;
  used.patch_radius_m = config.patchRadius();
  return used;
}

// The median nearest-neighbour distance of a sample, from the shared neighbour lists, against the configured
// voxel size: an error for millimetre data, a warning for a much coarser scan.
Status checkListSpacing(const NeighbourLists& lists, size_t points, const LeafSegmenterConfig& config,
                        std::vector<std::string>& warnings) {
  std::vector<float> spacing;
  size_t sampled = 0;
  for (size_t i = 0; i < points; i += std::max<size_t>(1, points / kSpacingSamples)) {
    ++sampled;
    if (lists.counts[i] > 1) spacing.push_back(std::sqrt(lists.sqrRow(i)[1]));
  }
  // Without exact neighbours the search stops a few voxels out: many lonely points mean a much coarser scan.
  if (spacing.size() * 2 < sampled) {
    warnings.push_back(std::to_string(sampled - spacing.size()) + " of " + std::to_string(sampled) +
                       " sampled points have no neighbour within a few voxels of " + formatShort(config.voxel_size_m) +
                       " m; set voxel_size_m to the scan resolution");
    return Status::Ok();
  }
  if (spacing.empty()) return Status::Ok();
  std::nth_element(spacing.begin(), spacing.begin() + spacing.size() / 2, spacing.end());
  return checkSpacing(spacing[spacing.size() / 2], config, warnings);
}

// A segment more than this share of whose points is steeper than the tilt limit is a wall, not a leaf: a pot's
// outer wall 98.5 % on a coarse Kinect-class cloud; leaf segments up to 66 % (maize_twisted), 51 % (dense_six_plants).
constexpr double kMaxSteepShareOfALeaf = 0.9;

// The share of a segment's points whose normal is steeper than max_tilt_deg from up (either side facing up).
double steepShare(const Normals& normals, const LeafSegmentInfo& segment, const Eigen::Vector3d& up,
                  double max_tilt_deg) {
  if (segment.indices.empty()) return 0.0;
  const Eigen::Vector3f upf = up.cast<float>();
  const float cos_tilt = static_cast<float>(std::cos(max_tilt_deg * kDegToRad));
  size_t steep = 0;
  for (int i : segment.indices) steep += std::abs(normals[i].getNormalVector3fMap().dot(upf)) < cos_tilt;
  return static_cast<double>(steep) / static_cast<double>(segment.indices.size());
}

// Region growing over the shared lists; the regions within the size limits and the box become segments unless
// they lie on the soil, are narrower than the probe patch or are walls. Fills result.segments and result.labels.
Clusters growSegments(const Normals& normals, const NeighbourLists& lists, const LeafSegmenterConfig& config,
                      const Eigen::Vector3d& up, LeafSegmentation& result) {
  const Cloud::Ptr& cloud = result.cloud;
  RegionGrowingParams params;
  params.neighbours = config.rg_neighbours;
  params.smoothness_deg = config.rg_smoothness_deg;
  params.curvature_threshold = config.rg_curvature_threshold;
  params.residual_threshold_m = config.rg_residual_threshold_m;
  const SmoothRegions regions = growSmoothRegionLabels(*cloud, normals, lists, params);
  // Only regions within the size limits become index lists (most regions are a few points of rough surfaces).
  std::vector<pcl::PointIndices> sized;
  std::vector<int> slot(regions.sizes.size(), -1);
  for (size_t r = 0; r < regions.sizes.size(); ++r) {
    if (regions.sizes[r] < config.minClusterPoints() || regions.sizes[r] > config.maxClusterPoints()) continue;
    slot[r] = static_cast<int>(sized.size());
    sized.emplace_back();
    sized.back().indices.reserve(static_cast<size_t>(regions.sizes[r]));
  }
  for (size_t i = 0; i < regions.labels.size(); ++i) {
    if (slot[regions.labels[i]] >= 0) sized[slot[regions.labels[i]]].indices.push_back(static_cast<int>(i));
  }
  Clusters clusters = filterClusters(std::move(sized), cloud, config);
  clusters.total = regions.sizes.size();
  clusters.rejected_size = static_cast<size_t>(std::count(slot.begin(), slot.end(), -1));
  result.rejected_clusters_size = clusters.rejected_size;
  result.rejected_clusters_position = clusters.rejected_position;
  for (const auto& cluster : clusters.kept) {
    const auto id = static_cast<uint32_t>(result.segments.size());
    LeafSegmentInfo segment = makeSegment(*cloud, cluster.indices, id, config.voxel_size_m);
    // By position relative to the soil found in the cloud.
    if (result.figures.soil_found &&
        segment.centroid.dot(up) < result.figures.soil_height_m + config.soil_clearance_m) {
      ++result.rejected_clusters_soil;
      continue;
    }
    // By shape: a segment narrower than the probe patch (rim strips, petioles, thin stems) cannot hold one.
    if (config.reject_narrow_segments && segment.width_m < 2.0 * config.patchRadius()) {
      ++result.rejected_clusters_shape;
      continue;
    }
    // By orientation: a wall (a pot's side, a stake's) is steeper than the probe's tilt limit almost all over; a
    // patch of it passes the tilt test only where the noise tips its normal up (a coarse scan in which the soil,
    // and with it the pot below it, was not found). Erect leaves are steep over much of their surface too (maize:
    // up to 66 % of a segment's points), and their flatter parts can be probed.
    if (config.reject_narrow_segments &&
        steepShare(normals, segment, up, config.max_normal_tilt_deg) > kMaxSteepShareOfALeaf) {
      ++result.rejected_clusters_shape;
      continue;
    }
    for (int i : segment.indices) result.labels[i] = static_cast<int>(id);
    result.segments.push_back(std::move(segment));
  }
  return clusters;
}

// Segment indices, largest segment first, so that the parallel workers finish together.
std::vector<size_t> largestFirst(const std::vector<LeafSegmentInfo>& segments) {
  std::vector<size_t> order(segments.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return segments[a].points > segments[b].points; });
  return order;
}

// Distances to each segment's edge (per segment, per point in its index order). A segment with no point a patch
// radius inside it (a rim ring, a strip) is narrow wherever it is and cannot hold a candidate: it is dropped
// (reject_narrow_segments) and the others renumbered.
std::vector<std::vector<float>> segmentEdges(const Normals& normals, const NeighbourLists& lists,
                                             const LeafSegmenterConfig& config, int threads, LeafSegmentation& result) {
  const Cloud& cloud = *result.cloud;
  std::vector<int> position(cloud.size(), -1);  // place of each point in its segment's index list
  for (const auto& segment : result.segments) {
    for (size_t k = 0; k < segment.indices.size(); ++k) position[segment.indices[k]] = static_cast<int>(k);
  }
  std::vector<std::vector<float>> edges(result.segments.size());
  const std::vector<size_t> order = largestFirst(result.segments);
  parallelFor(order.size(), threads, [&](size_t k) {
    const size_t s = order[k];
    edges[s] = edgeDistances(cloud, normals, lists, result.labels, position, result.segments[s], config.voxel_size_m,
                             config.edge_neighbours);
  });
  if (!config.reject_narrow_segments) return edges;
  std::vector<LeafSegmentInfo> kept;
  std::vector<std::vector<float>> kept_edges;
  for (size_t s = 0; s < result.segments.size(); ++s) {
    float deepest = 0.0f;
    for (float e : edges[s]) deepest = std::max(deepest, std::isfinite(e) ? e : std::numeric_limits<float>::max());
    LeafSegmentInfo& segment = result.segments[s];
    if (deepest < config.patchRadius()) {
      ++result.rejected_clusters_shape;
      for (int i : segment.indices) result.labels[i] = -1;
      continue;
    }
    segment.id = static_cast<uint32_t>(kept.size());
    for (int i : segment.indices) result.labels[i] = static_cast<int>(segment.id);
    kept.push_back(std::move(segment));
    kept_edges.push_back(std::move(edges[s]));
  }
  result.segments = std::move(kept);
  return kept_edges;
}

// What the ProbeSpotTester of `result` repeats the probe-scale test on: its cloud, labels and segments, each point's
// distance to its segment's edge, the config as the segmentation ran, and a grid of patch-radius cells.
std::shared_ptr<ProbeSpotTester::Data> spotData(const LeafSegmentation& result,
                                                const std::vector<std::vector<float>>& edges,
                                                const LeafSegmenterConfig& config, const Eigen::Vector3d& up) {
  const Cloud::Ptr& cloud = result.cloud;
  std::vector<int> all(cloud->size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  auto data = std::make_shared<ProbeSpotTester::Data>();
  data->cloud = cloud;
  data->labels = result.labels;
  data->edge_m.assign(cloud->size(), 0.0f);
  for (size_t s = 0; s < result.segments.size(); ++s) {
    for (size_t k = 0; k < result.segments[s].indices.size(); ++k) {
      data->edge_m[static_cast<size_t>(result.segments[s].indices[k])] = edges[s][k];
    }
  }
  data->segments = result.segments;
  data->config = config;
  data->up = up;
  data->noise_m = result.figures.noise_m;
  data->grid = std::make_unique<ColumnGrid>(columnGrid(*cloud, all, config.patchRadius()));
  return data;
}

// Supervoxels and the probe-scale test on every segment (in parallel), and the ProbeSpotTester that repeats the test
// anywhere later on the same grid, edge distances and config. Fills result.candidates and their rejection counts.
void findCandidates(const Normals& normals, const std::vector<std::vector<float>>& edges,
                    const LeafSegmenterConfig& config, const Eigen::Vector3d& up, int threads,
                    LeafSegmentation& result) {
  const Cloud::Ptr& cloud = result.cloud;
  std::shared_ptr<ProbeSpotTester::Data> spot_data = spotData(result, edges, config, up);
  const ColumnGrid& grid = *spot_data->grid;
  std::vector<SegmentCandidates> per_segment(result.segments.size());
  const std::vector<size_t> order = largestFirst(result.segments);
  parallelFor(order.size(), threads, [&](size_t k) {
    const size_t s = order[k];
    per_segment[s] =
        segmentCandidates(*cloud, &normals, &edges[s], &grid, result.segments[s], config, up, result.figures.noise_m);
  });
  result.spot_tester = std::make_shared<ProbeSpotTester>(std::move(spot_data));
  for (auto& found : per_segment) {
    result.candidates.insert(result.candidates.end(), found.targets.begin(), found.targets.end());
    CandidateRejections& r = result.rejected_candidates;
    r.small_or_rough_supervoxel += found.rejected.small_or_rough_supervoxel;
    r.near_edge += found.rejected.near_edge;
    r.rough_patch += found.rejected.rough_patch;
    r.curved_patch += found.rejected.curved_patch;
    r.tilted += found.rejected.tilted;
    r.round_organ += found.rejected.round_organ;
  }
}

}  // namespace

LeafSegmenter::LeafSegmenter(LeafSegmenterConfig config) : config_(std::move(config)) {}

Result<LeafSegmentation> LeafSegmenter::segment(const Cloud& input) const {
  const auto start = Clock::now();
  LeafSegmentation result;
  auto prepared = prepare(input, config_, false);
  if (!prepared) return Error{prepared.error()};
  result.cloud = prepared->cloud;
  result.warnings = std::move(prepared->warnings);
  // The data's own spacing and noise decide the resolution-dependent parameters (auto) or are checked against them.
  result.figures = measureFigures(*result.cloud, config_.voxel_size_m, threadCount(config_.threads));
  auto config_used = configForData(input, config_, result);
  if (!config_used) return Error{config_used.error()};
  const LeafSegmenterConfig& config = *config_used;
  result.parameters = effectiveParameters(config);
  const Cloud::Ptr& cloud = result.cloud;
  result.labels.assign(cloud->size(), -1);
  const int threads = threadCount(config.threads);
  const Eigen::Vector3d up = upVector(config);
  result.timings.preprocess_ms = msSince(start);

  auto t = Clock::now();
  // One set of neighbour lists serves the spacing check, the normals and region growing.
  const NeighbourLists lists =
      computeNeighbourLists(*cloud, config.voxel_size_m, std::max(config.normal_neighbours, config.rg_neighbours),
                            threads, config.exact_neighbours);
  if (auto status = checkListSpacing(lists, cloud->size(), config, result.warnings); !status) {
    return Error{status.error()};
  }
  if (cloud->size() < static_cast<size_t>(config.normal_neighbours) + 1) {
    result.empty_reason = "no leaf segment: only " + std::to_string(cloud->size()) + " point(s) after the voxel grid";
    result.timings.total_ms = msSince(start);
    return result;
  }
  result.timings.neighbours_ms = msSince(t);

  t = Clock::now();
  auto normals = std::make_shared<Normals>();
  normalsFromLists(*cloud, lists, config.normal_neighbours, up, threads, *normals);
  findSoil(*cloud, *normals, up, std::max(0.002, 3.0 * result.figures.noise_m), result.figures);
  result.timings.normals_ms = msSince(t);

  t = Clock::now();
  const Clusters clusters = growSegments(*normals, lists, config, up, result);
  result.timings.region_growing_ms = msSince(t);

  t = Clock::now();
  const std::vector<std::vector<float>> edges = segmentEdges(*normals, lists, config, threads, result);
  findCandidates(*normals, edges, config, up, threads, result);
  result.timings.supervoxels_ms = msSince(t);
  explainEmpty(result, clusters, config);
  result.timings.total_ms = msSince(start);
  return result;
}

Result<std::shared_ptr<const ProbeSpotTester>> LeafSegmenter::spotTesterFor(const LeafSegmentation& received) const {
  if (!received.cloud || received.cloud->empty()) return Error{"the segmentation holds no cloud"};
  const Cloud::Ptr& cloud = received.cloud;
  if (received.labels.size() != cloud->size()) {
    return Error{std::to_string(received.labels.size()) + " labels for " + std::to_string(cloud->size()) + " points"};
  }
  for (const LeafSegmentInfo& segment : received.segments) {
    for (int i : segment.indices) {
      if (i < 0 || static_cast<size_t>(i) >= cloud->size()) {
        return Error{"segment " + std::to_string(segment.id) + ": index " + std::to_string(i) + " outside the cloud"};
      }
    }
  }
  // The config segment() would have used for data of the answer's figures (its own cloud is voxelised already).
  LeafSegmentation work;
  work.cloud = cloud;
  work.labels = received.labels;
  work.segments = received.segments;
  work.figures = received.figures;
  auto config_used = configForData(*cloud, config_, work);
  if (!config_used) return Error{config_used.error()};
  work.cloud = cloud;  // configForData may have voxelised it again: the answer's indices refer to its own
  LeafSegmenterConfig config = *config_used;
  const EffectiveParameters mine = effectiveParameters(config);
  const EffectiveParameters& theirs = received.parameters;
  const auto differs = [](double a, double b) { return std::abs(a - b) > 1e-9 * std::max(1.0, std::abs(b)); };
  std::string mismatch;
  const auto check = [&](const char* name, double a, double b) {
    if (mismatch.empty() && differs(a, b)) {
      mismatch = std::string(name) + " " + formatShort(b) + " in the answer, " + formatShort(a) + " here";
    }
  };
  check("voxel_size_m", mine.voxel_size_m, theirs.voxel_size_m);
  check("normal_neighbours", mine.normal_neighbours, theirs.normal_neighbours);
  check("rg_neighbours", mine.rg_neighbours, theirs.rg_neighbours);
  check("max_plane_rms_m", mine.max_plane_rms_m, theirs.max_plane_rms_m);
  check("patch_radius_m", mine.patch_radius_m, theirs.patch_radius_m);
  check("sv_voxel_resolution_m", mine.sv_voxel_resolution_m, theirs.sv_voxel_resolution_m);
  if (mismatch.empty() && mine.preset != theirs.preset) {
    mismatch = "preset '" + theirs.preset + "' in the answer, '" + mine.preset + "' here";
  }
  if (!mismatch.empty()) return Error{"the segmentation ran with other parameters: " + mismatch};
  // The same neighbour lists, normals and edge distances as segment() computes on this cloud. The segments passed
  // the narrow-segment test already.
  config.reject_narrow_segments = false;
  const int threads = threadCount(config.threads);
  const Eigen::Vector3d up = upVector(config);
  const NeighbourLists lists =
      computeNeighbourLists(*cloud, config.voxel_size_m, std::max(config.normal_neighbours, config.rg_neighbours),
                            threads, config.exact_neighbours);
  Normals normals;
  normalsFromLists(*cloud, lists, config.normal_neighbours, up, threads, normals);
  const std::vector<std::vector<float>> edges = segmentEdges(normals, lists, config, threads, work);
  return std::shared_ptr<const ProbeSpotTester>(std::make_shared<ProbeSpotTester>(spotData(work, edges, config, up)));
}

Result<LeafSegmentation> segmentLeavesPlainPcl(const Cloud& input, const LeafSegmenterConfig& config) {
  const auto start = Clock::now();
  LeafSegmentation result;
  auto prepared = prepare(input, config, true);
  if (!prepared) return Error{prepared.error()};
  result.cloud = prepared->cloud;
  const Cloud::Ptr& cloud = result.cloud;
  result.labels.assign(cloud->size(), -1);
  const Eigen::Vector3d up = upVector(config);
  if (auto status = checkSpacing(detail::pclMedianSpacing(cloud, kSpacingSamples), config, result.warnings); !status) {
    return Error{status.error()};
  }
  if (cloud->size() < static_cast<size_t>(config.normal_neighbours) + 1) {
    result.empty_reason = "no leaf segment: too few points";
    return result;
  }
  result.timings.preprocess_ms = msSince(start);

  auto t = Clock::now();
  auto normals = std::make_shared<Normals>();
  detail::pclNormals(cloud, config.normal_neighbours, *normals);
  orientNormals(*normals, up);
  result.timings.normals_ms = msSince(t);

  t = Clock::now();
  const Clusters clusters = filterClusters(detail::pclRegionGrowing(cloud, normals, pclParams(config)), cloud, config);
  for (const auto& cluster : clusters.kept) {
    const auto id = static_cast<uint32_t>(result.segments.size());
    result.segments.push_back(makeSegment(*cloud, cluster.indices, id, config.voxel_size_m));
    for (int i : cluster.indices) result.labels[i] = static_cast<int>(id);
  }
  result.timings.region_growing_ms = msSince(t);

  t = Clock::now();
  for (const auto& segment : result.segments) {
    auto found = segmentCandidates(*cloud, nullptr, nullptr, nullptr, segment, config, up, 0.0);
    result.candidates.insert(result.candidates.end(), found.targets.begin(), found.targets.end());
  }
  result.timings.supervoxels_ms = msSince(t);
  explainEmpty(result, clusters, config);
  result.timings.total_ms = msSince(start);
  return result;
}

}  // namespace leaf_probe
