// Plant separation by connectivity. PCL's templates (Euclidean clustering, RANSAC circles, kd-tree) are
// instantiated here (PCL_NO_PRECOMPILE, as leaf_segmenter_pcl.cpp): the perception library links PCL's small core.
#define PCL_NO_PRECOMPILE
#include "leaf_probe/perception/plant_separation.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/sac_model_circle.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <optional>
#include <queue>
#include <string>
#include <unordered_map>

#include "leaf_probe/common/format.h"
#include "leaf_probe/geometry/cell_key.h"
#include "leaf_probe/perception/voxel_neighbours.h"

namespace leaf_probe {

namespace {

constexpr double kArcBinDeg = 5.0;       ///< arc coverage is counted in bins of this width
constexpr double kRimBinM = 0.005;       ///< the wall's height profile is counted in bins of this height
constexpr int kMaxCirclesPerGroup = 64;  ///< RANSAC rounds per group of slab points (pots in a touching row)

std::string where(const Eigen::Vector2d& p) { return "(" + formatFixed(p.x(), 3) + ", " + formatFixed(p.y(), 3) + ")"; }

std::vector<std::vector<int>> euclideanClusters(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, double gap_m,
                                                int min_size) {
  std::vector<std::vector<int>> out;
  if (cloud->empty()) return out;
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(cloud);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(gap_m);
  ec.setMinClusterSize(std::max(1, min_size));
  ec.setMaxClusterSize(std::numeric_limits<int>::max());
  ec.setSearchMethod(tree);
  ec.setInputCloud(cloud);
  std::vector<pcl::PointIndices> clusters;
  ec.extract(clusters);
  for (const pcl::PointIndices& c : clusters) out.push_back(c.indices);
  return out;
}

/// Share of the circle (in kArcBinDeg bins) that inliers cover, in degrees.
double arcCoverageDeg(const pcl::PointCloud<pcl::PointXYZ>& pts, const std::vector<int>& inliers, double cx,
                      double cy) {
  const int bins = static_cast<int>(std::lround(360.0 / kArcBinDeg));
  std::vector<bool> hit(bins, false);
  for (int i : inliers) {
    const double a = std::atan2(pts[i].y - cy, pts[i].x - cx) * 180.0 / M_PI + 180.0;
    hit[std::min(bins - 1, static_cast<int>(a / kArcBinDeg))] = true;
  }
  return kArcBinDeg * static_cast<double>(std::count(hit.begin(), hit.end(), true));
}

struct Circle {
  Eigen::Vector2d centre;
  double radius = 0.0;
  int inliers = 0;
  double slab_bottom_m = 0.0;  ///< the slab it was found in
};

/// Circles in one slab: per group of its points, RANSAC circles one after the other (a group may hold touching
/// pots); a circle counts when it has enough inliers spread over enough of its arc.
void slabCircles(const std::vector<Eigen::Vector3f>& cropped, double z0, double z1,
                 const ConnectivitySeparationConfig& c, std::vector<Circle>& circles) {
  auto slab = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const Eigen::Vector3f& p : cropped) {
    if (p.z() >= z0 && p.z() < z1) slab->push_back(pcl::PointXYZ(p.x(), p.y(), 0.0f));  // top view
  }
  for (const std::vector<int>& group : euclideanClusters(slab, c.pot_cluster_gap_m, c.min_pot_points)) {
    auto pts = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (int i : group) pts->push_back((*slab)[i]);
    std::vector<int> remaining(pts->size());
    std::iota(remaining.begin(), remaining.end(), 0);
    for (int attempt = 0; attempt < kMaxCirclesPerGroup && static_cast<int>(remaining.size()) >= c.min_pot_points;
         ++attempt) {
      auto model = std::make_shared<pcl::SampleConsensusModelCircle2D<pcl::PointXYZ>>(pts, remaining, false);
      model->setRadiusLimits(c.min_pot_radius_m, c.max_pot_radius_m);
      pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, c.pot_fit_tolerance_m);
      ransac.setMaxIterations(c.pot_ransac_iterations);
      if (!ransac.computeModel()) break;
      std::vector<int> inliers;
      ransac.getInliers(inliers);
      Eigen::VectorXf coefficients;
      ransac.getModelCoefficients(coefficients);
      if (static_cast<int>(inliers.size()) < c.min_pot_points) break;
      if (arcCoverageDeg(*pts, inliers, coefficients[0], coefficients[1]) >= c.min_pot_arc_deg) {
        circles.push_back(
            {Eigen::Vector2d(coefficients[0], coefficients[1]), coefficients[2], static_cast<int>(inliers.size()), z0});
      }
      // The inliers leave the group either way: a spurious arc must not be found again and again.
      std::sort(inliers.begin(), inliers.end());
      std::vector<int> rest;
      std::set_difference(remaining.begin(), remaining.end(), inliers.begin(), inliers.end(), std::back_inserter(rest));
      remaining.swap(rest);
    }
  }
}

/// Pots: the circles of the slabs from the floor up, each kept unless it overlaps one found lower
/// down or one with more inliers in the same slab.
std::vector<Circle> potCircles(const std::vector<Eigen::Vector3f>& cropped, double slab_bottom_m,
                               const ConnectivitySeparationConfig& c) {
  std::vector<Circle> pots;
  const double step = std::max(c.pot_slab_step_m, 1e-3);
  for (double z0 = slab_bottom_m; z0 + c.pot_slab_height_m <= slab_bottom_m + c.pot_search_height_m + 1e-9;
       z0 += step) {
    std::vector<Circle> found;
    slabCircles(cropped, z0, z0 + c.pot_slab_height_m, c, found);
    std::sort(found.begin(), found.end(), [](const Circle& a, const Circle& b) { return a.inliers > b.inliers; });
    for (const Circle& circle : found) {
      // Pots are solid: a circle that reaches into a pot found lower down is that pot seen again (its rim, its
      // soil) or leaves above it, never another pot.
      bool overlaps = false;
      for (const Circle& pot : pots) {
        overlaps |= (pot.centre - circle.centre).norm() < pot.radius + circle.radius - c.pot_overlap_m;
      }
      if (!overlaps) pots.push_back(circle);
    }
  }
  return pots;
}

/// The top of the pot's wall: from the slab it was found in up, the height bins in which the ring (the wall, the rim)
/// is dense (rim_density_fraction of the densest bin of that slab), up to the first run of rim_gap_m without one:
/// leaves hanging over the rim are sparse in the ring.
double rimHeight(const std::vector<Eigen::Vector3f>& cropped, double slab_bottom_m, const PotInfo& pot,
                 const ConnectivitySeparationConfig& c) {
  std::map<int, int> bins;
  double lowest_inside = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3f& p : cropped) {
    if (p.z() < slab_bottom_m) continue;
    const double r = (Eigen::Vector2d(p.x(), p.y()) - pot.centre_m).norm();
    if (r < pot.radius_m) lowest_inside = std::min(lowest_inside, static_cast<double>(p.z()));
    if (std::abs(r - pot.radius_m) > c.rim_ring_width_m) continue;
    ++bins[static_cast<int>(std::floor((p.z() - slab_bottom_m) / kRimBinM))];
  }
  // A known pot the map does not show (hidden, or gone from the map): the plant starts at its lowest point.
  if (bins.empty()) return std::isfinite(lowest_inside) ? lowest_inside : slab_bottom_m;
  const int slab_bins = std::max(1, static_cast<int>(std::lround(c.pot_slab_height_m / kRimBinM)));
  int densest = 0;
  for (const auto& [bin, count] : bins) {
    if (bin < slab_bins) densest = std::max(densest, count);
  }
  const double dense = c.rim_density_fraction * densest;
  const int gap_bins = std::max(1, static_cast<int>(std::ceil(c.rim_gap_m / kRimBinM)));
  int top = -1;
  for (int bin = 0; bin <= bins.rbegin()->first; ++bin) {
    auto it = bins.find(bin);
    if (it != bins.end() && it->second >= dense && it->second > 0) {
      top = bin;
    } else if (top >= 0 && bin - top > gap_bins) {
      break;
    }
  }
  return slab_bottom_m + (top + 1) * kRimBinM;
}

/// The cylinder about a pot's axis where its stems are looked for.
struct AxisRegion {
  Eigen::Vector2d centre;
  double radius;
  bool contains(const Eigen::Vector3f& p) const { return (Eigen::Vector2d(p.x(), p.y()) - centre).norm() <= radius; }
};

struct BandCluster {
  Eigen::Vector3d centroid;
  double height = 0.0;
  std::vector<Eigen::Vector3d> cores;  ///< narrow groups of its points at the band's bottom: stems rising into it
};

// The centroid of `core` (indices into `bottom`, a group at a band cluster's bottom) if it is a stem: narrow, and
// upright (the lower and the upper half of the core stand over each other; a leaf rising through the slice moves
// sideways).
std::optional<Eigen::Vector3d> stemCore(const pcl::PointCloud<pcl::PointXYZ>& bottom, const std::vector<int>& core,
                                        const ConnectivitySeparationConfig& c) {
  Eigen::Vector2d clo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), chi = -clo;
  Eigen::Vector3d csum = Eigen::Vector3d::Zero();
  double zsum = 0.0;
  for (int i : core) {
    const Eigen::Vector3d q(bottom[i].x, bottom[i].y, bottom[i].z);
    clo = clo.cwiseMin(q.head<2>());
    chi = chi.cwiseMax(q.head<2>());
    csum += q;
    zsum += q.z();
  }
  const double zmid = zsum / static_cast<double>(core.size());
  Eigen::Vector3d lower = Eigen::Vector3d::Zero(), upper = Eigen::Vector3d::Zero();
  int nl = 0, nu = 0;
  for (int i : core) {
    const Eigen::Vector3d q(bottom[i].x, bottom[i].y, bottom[i].z);
    if (q.z() < zmid) {
      lower += q;
      ++nl;
    } else {
      upper += q;
      ++nu;
    }
  }
  bool upright = nl > 0 && nu > 0;
  if (upright) {
    const Eigen::Vector3d d = upper / nu - lower / nl;
    upright = d.head<2>().norm() <= std::tan(c.max_stem_tilt_deg * M_PI / 180.0) * std::abs(d.z());
  }
  if ((chi - clo).maxCoeff() <= c.max_stem_width_m && upright) return csum / static_cast<double>(core.size());
  return std::nullopt;
}

// The clusters of the points near the axis in the band from z0 up by stem_band_height_m, each with its stem cores.
std::vector<BandCluster> bandClusters(const std::vector<Eigen::Vector3f>& cropped, const AxisRegion& axis, double z0,
                                      const ConnectivitySeparationConfig& c) {
  auto band = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const Eigen::Vector3f& p : cropped) {
    if (p.z() >= z0 && p.z() <= z0 + c.stem_band_height_m && axis.contains(p)) {
      band->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
  }
  std::vector<BandCluster> out;
  for (const std::vector<int>& cluster : euclideanClusters(band, c.stem_cluster_gap_m, c.min_stem_points)) {
    BandCluster bc;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    auto bottom = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (int i : cluster) {
      const pcl::PointXYZ& q = (*band)[i];
      lo = std::min(lo, static_cast<double>(q.z));
      hi = std::max(hi, static_cast<double>(q.z));
      sum += Eigen::Vector3d(q.x, q.y, q.z);
      if (q.z <= z0 + c.stem_base_slice_m) bottom->push_back(q);
    }
    bc.centroid = sum / static_cast<double>(cluster.size());
    bc.height = hi - lo;
    for (const std::vector<int>& core : euclideanClusters(bottom, c.stem_cluster_gap_m, c.min_stem_points)) {
      if (const auto stem = stemCore(*bottom, core, c)) bc.cores.push_back(*stem);
    }
    out.push_back(bc);
  }
  return out;
}

/// Stems: clusters of the points in the band above the rim near the pot's axis, narrow enough and standing through
/// the band. A camera from above rarely sees the stem: with no cluster in the band, the band moves up to the lowest
/// point near the axis (up to base_search_height_m above the rim), and the plant grows from the cluster there nearest
/// the axis (stem_seen false).
std::vector<Eigen::Vector3d> stemsAbove(const std::vector<Eigen::Vector3f>& cropped, PotInfo& pot,
                                        const ConnectivitySeparationConfig& c) {
  const AxisRegion axis{pot.centre_m, c.stem_search_radius_fraction * pot.radius_m};
  // Above the pot's own points (the soil's noise reaches the rim).
  const double above = pot.rim_z_m + c.pot_top_margin_m;
  auto clusters = bandClusters(cropped, axis, above, c);
  if (clusters.empty()) {
    double lowest = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3f& p : cropped) {
      if (p.z() > above + c.stem_cluster_gap_m && p.z() <= pot.rim_z_m + c.base_search_height_m && axis.contains(p)) {
        lowest = std::min(lowest, static_cast<double>(p.z()));
      }
    }
    if (std::isfinite(lowest)) clusters = bandClusters(cropped, axis, lowest, c);
  }
  std::vector<Eigen::Vector3d> stems;
  Eigen::Vector3d nearest = Eigen::Vector3d::Zero();
  double nearest_r = std::numeric_limits<double>::infinity();
  for (const BandCluster& bc : clusters) {
    // Stems rise from below through the band, narrow at its bottom; leaves joining them higher up may make the
    // cluster wide. A leaf's piece crossing the band is short, or has no narrow bottom.
    if (bc.height >= c.min_stem_height_fraction * c.stem_band_height_m) {
      for (const Eigen::Vector3d& core : bc.cores) {
        // Seeds span the band around the stem: centred on it in height.
        stems.emplace_back(core.x(), core.y(), bc.centroid.z());
      }
    }
    if (const double r = (bc.centroid.head<2>() - pot.centre_m).norm(); r < nearest_r) {
      nearest_r = r;
      nearest = bc.centroid;
    }
  }
  pot.stem_seen = !stems.empty();
  if (stems.empty() && std::isfinite(nearest_r)) stems.push_back(nearest);
  return stems;
}

}  // namespace

Result<PlantSeparationMethod> plantSeparationMethodFromString(const std::string& text) {
  if (text == "connectivity") return PlantSeparationMethod::kConnectivity;
  if (text == "kmeans") return PlantSeparationMethod::kKmeans;
  return Error{"unknown plant separation method '" + text + "' (connectivity or kmeans)", ErrorCode::kInvalidInput};
}

std::string toString(PlantSeparationMethod method) {
  return method == PlantSeparationMethod::kKmeans ? "kmeans" : "connectivity";
}

std::vector<PotInfo> findPots(const std::vector<Eigen::Vector3f>& cropped_base, double slab_bottom_m,
                              const std::vector<PotPrior>& priors, const ConnectivitySeparationConfig& config) {
  std::vector<PotInfo> pots;
  std::vector<double> found_at;
  for (const Circle& circle : potCircles(cropped_base, slab_bottom_m, config)) {
    PotInfo pot;
    pot.centre_m = circle.centre;
    pot.radius_m = circle.radius;
    pot.inliers = circle.inliers;
    pots.push_back(pot);
    found_at.push_back(circle.slab_bottom_m);
  }
  for (const PotPrior& prior : priors) {
    bool confirmed = false;
    for (PotInfo& pot : pots) {
      if ((pot.centre_m - prior.centre_m).norm() < std::max(pot.radius_m, prior.radius_m)) {
        pot.from_prior = true;
        confirmed = true;
      }
    }
    if (confirmed) continue;
    PotInfo pot;
    pot.centre_m = prior.centre_m;
    pot.radius_m = prior.radius_m;
    pot.from_prior = true;
    pots.push_back(pot);
    found_at.push_back(slab_bottom_m);
  }
  for (size_t i = 0; i < pots.size(); ++i) {
    pots[i].rim_z_m = rimHeight(cropped_base, found_at[i], pots[i], config);
    pots[i].stems_m = stemsAbove(cropped_base, pots[i], config);
  }
  std::sort(pots.begin(), pots.end(), [](const PotInfo& a, const PotInfo& b) {
    return a.centre_m.y() != b.centre_m.y() ? a.centre_m.y() < b.centre_m.y() : a.centre_m.x() < b.centre_m.x();
  });
  return pots;
}

namespace {

/// Boxes over each label's points (config.box_quantile per axis), numbered by y then x; relabels `labels`.
std::vector<PlantBox> boxesOfLabels(const std::vector<Eigen::Vector3f>& cloud, std::vector<int>& labels, int count,
                                    const PlantClusteringConfig& config) {
  std::vector<PlantBox> boxes(count);
  std::vector<std::array<std::vector<float>, 3>> coordinates(count);
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (labels[i] < 0) continue;
    PlantBox& b = boxes[labels[i]];
    b.centroid_m += cloud[i].cast<double>();
    ++b.points;
    for (int a = 0; a < 3; ++a) coordinates[labels[i]][a].push_back(cloud[i][a]);
  }
  for (int c = 0; c < count; ++c) {
    boxes[c].id = c;
    if (boxes[c].points > 0) boxes[c].centroid_m /= boxes[c].points;
    setQuantileExtent(coordinates[c], config.box_quantile, boxes[c]);
  }
  return boxes;
}

bool inCrop(const Eigen::Vector3f& p, const PlantClusteringConfig& config) {
  return p.allFinite() && (p.array() >= config.crop_min_m.cast<float>().array()).all() &&
         (p.array() <= config.crop_max_m.cast<float>().array()).all();
}

Result<PlantSeparation> byKmeans(const std::vector<Eigen::Vector3f>& cloud, int k,
                                 const PlantClusteringConfig& config) {
  PlantSeparation out;
  out.method = PlantSeparationMethod::kKmeans;
  auto boxes = clusterPlants(cloud, k, config, &out.labels);
  if (!boxes) return boxes.failure();
  out.plants = std::move(*boxes);
  for (size_t i = 0; i < cloud.size(); ++i) out.unassigned_points += out.labels[i] < 0 && inCrop(cloud[i], config);
  return out;
}

/// The points inside the crop box, each remembering its input index.
struct CroppedCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<int> of_input;  ///< per input point: its index in `points`, or -1
};

CroppedCloud cropCloud(const std::vector<Eigen::Vector3f>& cloud_base, const PlantClusteringConfig& common) {
  CroppedCloud out;
  out.of_input.assign(cloud_base.size(), -1);
  for (size_t i = 0; i < cloud_base.size(); ++i) {
    if (!inCrop(cloud_base[i], common)) continue;
    out.of_input[i] = static_cast<int>(out.points.size());
    out.points.push_back(cloud_base[i]);
  }
  return out;
}

// No pot with a stem: separated by k-means with the given number of plants (a warning says why), or an error.
Result<PlantSeparation> separateWithoutStems(const std::vector<Eigen::Vector3f>& cloud_base,
                                             const std::vector<PotInfo>& pots, double slab_bottom,
                                             const PlantSeparationRequest& request, const PlantClusteringConfig& common,
                                             const ConnectivitySeparationConfig& c) {
  const std::string why = pots.empty() ? "no pot found in the floor slab z " + formatFixed(slab_bottom, 2) + ".." +
                                             formatFixed(slab_bottom + c.pot_slab_height_m, 2) + " m"
                                       : std::to_string(pots.size()) + " pot(s) found but no stem above any rim";
  if (request.num_plants < 1) {
    return Error{"plant separation: " + why + "; give the number of plants (--plants) to separate by k-means",
                 ErrorCode::kInvalidInput};
  }
  auto fallback = byKmeans(cloud_base, request.num_plants, common);
  if (!fallback) return fallback.failure();
  fallback->pots = pots;
  fallback->warnings.push_back(why + ": separated by k-means with the given " + std::to_string(request.num_plants) +
                               " plants");
  return fallback;
}

/// Points inside a pot (up to its rim) are its plant's; the canopy holds the rest.
struct PotSplit {
  std::vector<int> plant_of_pot;  ///< per pot: its plant, or -1 (no stem: not a plant)
  int plants = 0;
  std::vector<int> pot_of_cropped;  ///< per cropped point: the pot it lies in, or -1
  pcl::PointCloud<pcl::PointXYZ> canopy;
  std::vector<int> cropped_of_canopy;
};

PotSplit splitAtPots(const std::vector<Eigen::Vector3f>& cropped, const std::vector<PotInfo>& pots,
                     const ConnectivitySeparationConfig& c) {
  PotSplit s;
  s.plant_of_pot.assign(pots.size(), -1);
  for (size_t p = 0; p < pots.size(); ++p) {
    if (!pots[p].stems_m.empty()) s.plant_of_pot[p] = s.plants++;
  }
  s.pot_of_cropped.assign(cropped.size(), -1);
  for (size_t i = 0; i < cropped.size(); ++i) {
    const Eigen::Vector3f& q = cropped[i];
    for (size_t p = 0; p < pots.size() && s.pot_of_cropped[i] < 0; ++p) {
      if (q.z() > pots[p].rim_z_m + c.pot_top_margin_m) continue;
      const double r = (Eigen::Vector2d(q.x(), q.y()) - pots[p].centre_m).norm();
      if (r <= pots[p].radius_m + c.rim_ring_width_m) s.pot_of_cropped[i] = static_cast<int>(p);
    }
    if (s.pot_of_cropped[i] >= 0) continue;
    s.canopy.push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
    s.cropped_of_canopy.push_back(static_cast<int>(i));
  }
  return s;
}

/// Voxel graph: centroids of the occupied voxels of the canopy, their normals, edges to the nearest voxels within
/// max_edge_m (both ways).
struct VoxelGraph {
  pcl::PointCloud<pcl::PointXYZ>::Ptr voxels;
  std::vector<int> voxel_of_cropped;  ///< per cropped point: its voxel, or -1 (in a pot)
  std::vector<Eigen::Vector3f> normals;
  std::vector<std::vector<int>> adjacent;  ///< per voxel: its neighbours, ascending
};

// The voxel of every canopy point: the lattice cell floor(p / size), as voxelGridFast.
std::vector<int> voxelOfCropped(const pcl::PointCloud<pcl::PointXYZ>& voxels, size_t cropped_points,
                                const PotSplit& split, double voxel_m) {
  auto keyOf = [&](const pcl::PointXYZ& p) {
    const auto cell = [&](float v) { return static_cast<int64_t>(std::floor(v / voxel_m)); };
    return cellKey(cell(p.x), cell(p.y), cell(p.z));
  };
  std::unordered_map<int64_t, int> cell_to_voxel;
  cell_to_voxel.reserve(voxels.size() * 2);
  for (size_t v = 0; v < voxels.size(); ++v) {
    const pcl::PointXYZ& q = voxels[v];
    cell_to_voxel.emplace(keyOf(q), static_cast<int>(v));
  }
  std::vector<int> voxel_of_cropped(cropped_points, -1);
  for (size_t j = 0; j < split.canopy.size(); ++j) {
    const pcl::PointXYZ& q = split.canopy[j];
    auto it = cell_to_voxel.find(keyOf(q));
    if (it != cell_to_voxel.end()) voxel_of_cropped[split.cropped_of_canopy[j]] = it->second;
  }
  return voxel_of_cropped;
}

// Each voxel's normal: the least principal axis of its `neighbours` nearest voxels (up, with fewer than 3).
std::vector<Eigen::Vector3f> voxelNormals(const pcl::PointCloud<pcl::PointXYZ>& voxels, const NeighbourLists& nn,
                                          int neighbours) {
  std::vector<Eigen::Vector3f> normals(voxels.size(), Eigen::Vector3f::UnitZ());
  for (size_t v = 0; v < voxels.size(); ++v) {
    const int count = std::min(nn.counts[v], neighbours);
    if (count < 3) continue;
    Eigen::Vector3f mean = Eigen::Vector3f::Zero();
    for (int j = 0; j < count; ++j) mean += voxels[nn.row(v)[j]].getVector3fMap();
    mean /= static_cast<float>(count);
    Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
    for (int j = 0; j < count; ++j) {
      const Eigen::Vector3f d = voxels[nn.row(v)[j]].getVector3fMap() - mean;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> eig(cov);
    normals[v] = eig.eigenvectors().col(0);
  }
  return normals;
}

VoxelGraph buildVoxelGraph(size_t cropped_points, const PotSplit& split, const ConnectivitySeparationConfig& c) {
  VoxelGraph g;
  g.voxels = voxelGridFast(split.canopy, c.graph_voxel_m);
  const size_t nv = g.voxels->size();
  g.voxel_of_cropped = voxelOfCropped(*g.voxels, cropped_points, split, c.graph_voxel_m);
  const int k_normal = std::max(c.normal_neighbours, c.graph_neighbours);
  const NeighbourLists nn = computeNeighbourLists(*g.voxels, c.graph_voxel_m, k_normal, 1, true);
  g.normals = voxelNormals(*g.voxels, nn, c.normal_neighbours);
  // Edges: the nearest voxels within max_edge_m, both ways.
  const float max_edge2 = static_cast<float>(c.max_edge_m * c.max_edge_m);
  g.adjacent.resize(nv);
  for (size_t v = 0; v < nv; ++v) {
    const int count = std::min(nn.counts[v], c.graph_neighbours + 1);  // the row starts with the voxel itself
    for (int j = 0; j < count; ++j) {
      const int u = nn.row(v)[j];
      if (u == static_cast<int>(v) || nn.sqrRow(v)[j] > max_edge2) continue;
      g.adjacent[v].push_back(u);
      g.adjacent[u].push_back(static_cast<int>(v));
    }
  }
  for (std::vector<int>& list : g.adjacent) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
  return g;
}

/// The fronts' state: per voxel the cheapest plant so far (`best`, `label`), and one growth's working arrays.
struct GrowthState {
  std::vector<float> best;
  std::vector<int> label;
  std::vector<float> distance;
  std::vector<int> parent;
  std::vector<char> settled;
};

// One plant's growth from its stems' voxels (see growPlants); voxels it reaches cheapest get `plant`.
void growPlant(const VoxelGraph& g, const std::vector<Eigen::Vector3d>& stems, int plant,
               const ConnectivitySeparationConfig& c, GrowthState& s) {
  const pcl::PointCloud<pcl::PointXYZ>& voxels = *g.voxels;
  const size_t nv = voxels.size();
  const float window = static_cast<float>(c.turn_window_m);
  const float limit = static_cast<float>(c.max_geodesic_m);
  using Entry = std::pair<float, int>;
  std::fill(s.distance.begin(), s.distance.end(), std::numeric_limits<float>::infinity());
  std::fill(s.parent.begin(), s.parent.end(), -1);
  std::fill(s.settled.begin(), s.settled.end(), 0);
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  // Seeds: the voxels within a stem's band and width around its centroid.
  for (size_t v = 0; v < nv; ++v) {
    const Eigen::Vector3d q = voxels[v].getVector3fMap().cast<double>();
    for (const Eigen::Vector3d& stem : stems) {
      if ((q.head<2>() - stem.head<2>()).norm() <= 0.5 * c.max_stem_width_m &&
          std::abs(q.z() - stem.z()) <= 0.5 * c.stem_band_height_m) {
        s.distance[v] = 0.0f;
        queue.emplace(0.0f, static_cast<int>(v));
        break;
      }
    }
  }
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (s.settled[v] || d > s.distance[v]) continue;
    s.settled[v] = 1;
    if (d < s.best[v]) {
      s.best[v] = d;
      s.label[v] = plant;
    }
    const Eigen::Vector3f a = voxels[v].getVector3fMap();
    // The path's direction: from the ancestor about turn_window_m back along it.
    int back = v;
    float walked = 0.0f;
    while (s.parent[back] >= 0 && walked < window) {
      walked += (voxels[back].getVector3fMap() - voxels[s.parent[back]].getVector3fMap()).norm();
      back = s.parent[back];
    }
    Eigen::Vector3f heading = a - voxels[back].getVector3fMap();
    const bool has_heading = heading.norm() > 0.5f * window;
    if (has_heading) heading.normalize();
    for (int u : g.adjacent[v]) {
      if (s.settled[u]) continue;
      const Eigen::Vector3f e = voxels[u].getVector3fMap() - a;
      const float length = e.norm();
      float w = length + static_cast<float>(c.off_surface_weight) * 0.5f *
                             (std::abs(e.dot(g.normals[v])) + std::abs(e.dot(g.normals[u])));
      if (has_heading && length > 0.0f) {
        w += static_cast<float>(c.turn_weight) * length * (1.0f - heading.dot(e) / length);
      }
      if (d + w < s.distance[u] && d + w <= limit) {
        s.distance[u] = d + w;
        s.parent[u] = v;
        queue.emplace(d + w, u);
      }
    }
  }
}

// Growth from each plant's stems over the whole canopy, shortest first (Dijkstra's order); every voxel goes to the
// plant that reaches it cheapest. One growth per plant, not one front for all: where two leaves cross, their voxels
// are shared, and a voxel settled by one plant's front must not block the other's path along its own leaf. An edge
// costs its length, plus off_surface_weight x its mean component along the two voxels' normals (a step between
// two leaves lying on each other), plus turn_weight x length x (1 - cos) of its angle to the path's direction over
// the last turn_window_m: a leaf is followed along itself, while a path that reaches a crossing leaf has to turn
// onto it. The turn cost depends on the path, which Boost's Dijkstra cannot express; each growth keeps Dijkstra's
// order and settles each voxel once (a greedy front with inertia, not a provably shortest path). Returns per voxel
// its plant, or -1.
std::vector<int> growPlants(const VoxelGraph& g, const std::vector<PotInfo>& pots, const std::vector<int>& plant_of_pot,
                            const ConnectivitySeparationConfig& c) {
  const size_t nv = g.voxels->size();
  GrowthState s;
  s.best.assign(nv, std::numeric_limits<float>::infinity());
  s.label.assign(nv, -1);
  s.distance.resize(nv);
  s.parent.resize(nv);
  s.settled.resize(nv);
  for (size_t p = 0; p < pots.size(); ++p) {
    if (plant_of_pot[p] >= 0) growPlant(g, pots[p].stems_m, plant_of_pot[p], c, s);
  }
  return std::move(s.label);
}

// The plants' boxes in visit order: by y, then x (as clusterPlants), the labels and the pots' plants renumbered to
// match.
void orderPlants(PlantSeparation& out, std::vector<PotInfo>& pots, const std::vector<int>& plant_of_pot, int plants) {
  std::vector<int> order(plants);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const Eigen::Vector3d& ca = out.plants[a].centroid_m;
    const Eigen::Vector3d& cb = out.plants[b].centroid_m;
    return ca.y() != cb.y() ? ca.y() < cb.y() : ca.x() < cb.x();
  });
  std::vector<int> new_id(plants);
  std::vector<PlantBox> sorted;
  for (int i = 0; i < plants; ++i) {
    new_id[order[i]] = i;
    sorted.push_back(out.plants[order[i]]);
    sorted.back().id = i;
  }
  out.plants = std::move(sorted);
  for (int& l : out.labels) {
    if (l >= 0) l = new_id[l];
  }
  for (size_t p = 0; p < pots.size(); ++p) {
    if (plant_of_pot[p] >= 0) pots[p].plant = new_id[plant_of_pot[p]];
  }
}

// What the operator should check: pots that are not plants or hold several stems, known pots not seen, small
// plants, and a plant count other than the one asked for.
void addSeparationWarnings(const std::vector<PotInfo>& pots, const PlantSeparationRequest& request,
                           const PlantClusteringConfig& common, int plants, PlantSeparation& out) {
  for (const PotInfo& pot : pots) {
    if (pot.stems_m.empty()) {
      out.warnings.push_back("pot at " + where(pot.centre_m) + " (" + (pot.from_prior ? "known" : "found") +
                             "): no stem above its rim (z " + formatFixed(pot.rim_z_m, 3) + " m): not a plant");
    } else if (pot.stem_seen && pot.stems_m.size() > 1) {
      out.warnings.push_back("pot at " + where(pot.centre_m) + " holds " + std::to_string(pot.stems_m.size()) +
                             " stems (closer than its radius " + formatFixed(pot.radius_m, 3) +
                             " m): one plant, plant " + std::to_string(pot.plant) + "; check the pot");
    }
    if (pot.from_prior && pot.inliers == 0) {
      out.warnings.push_back("known pot at " + where(pot.centre_m) + ": no circle found there in the map");
    }
  }
  for (const PlantBox& b : out.plants) {
    if (b.points < common.min_points_per_plant) {
      out.warnings.push_back("plant " + std::to_string(b.id) + " has only " + std::to_string(b.points) +
                             " points (minimum " + std::to_string(common.min_points_per_plant) + ")");
    }
  }
  if (request.num_plants > 0 && request.num_plants != plants) {
    out.warnings.push_back("asked for " + std::to_string(request.num_plants) + " plants, but " +
                           std::to_string(plants) + " pots with a stem were found: separated into " +
                           std::to_string(plants));
  }
}

}  // namespace

Result<PlantSeparation> separatePlants(const std::vector<Eigen::Vector3f>& cloud_base,
                                       const PlantSeparationRequest& request, const PlantClusteringConfig& common,
                                       const PlantSeparationConfig& separation) {
  if (request.num_plants < 0) {
    return Error{"the number of plants must be at least 1 (or 0: not given), got " + std::to_string(request.num_plants),
                 ErrorCode::kInvalidInput};
  }
  if (separation.method == PlantSeparationMethod::kKmeans) {
    if (request.num_plants < 1) {
      return Error{"k-means plant separation needs the number of plants (--plants)", ErrorCode::kInvalidInput};
    }
    return byKmeans(cloud_base, request.num_plants, common);
  }
  const ConnectivitySeparationConfig& c = separation.connectivity;
  const CroppedCloud cropped = cropCloud(cloud_base, common);
  if (static_cast<int>(cropped.points.size()) < common.min_points_per_plant) {
    return Error{"only " + std::to_string(cropped.points.size()) + " points inside the plant crop box"};
  }
  const double slab_bottom = common.crop_min_m.z();
  std::vector<PotInfo> pots = findPots(cropped.points, slab_bottom, request.prior_pots, c);
  int with_stems = 0;
  for (const PotInfo& pot : pots) with_stems += !pot.stems_m.empty();
  if (with_stems == 0) return separateWithoutStems(cloud_base, pots, slab_bottom, request, common, c);

  const PotSplit split = splitAtPots(cropped.points, pots, c);
  const VoxelGraph graph = buildVoxelGraph(cropped.points.size(), split, c);
  const std::vector<int> voxel_label = growPlants(graph, pots, split.plant_of_pot, c);

  PlantSeparation out;
  out.method = PlantSeparationMethod::kConnectivity;
  // Labels: a pot's points are its plant's, a canopy point its voxel's.
  out.labels.assign(cloud_base.size(), -1);
  for (size_t i = 0; i < cloud_base.size(); ++i) {
    const int ci = cropped.of_input[i];
    if (ci < 0) continue;
    const int v = graph.voxel_of_cropped[ci];
    if (split.pot_of_cropped[ci] >= 0) {
      out.labels[i] = split.plant_of_pot[split.pot_of_cropped[ci]];
    } else {
      out.labels[i] = v < 0 ? -1 : voxel_label[static_cast<size_t>(v)];
    }
    out.unassigned_points += out.labels[i] < 0;
  }
  out.plants = boxesOfLabels(cloud_base, out.labels, split.plants, common);
  orderPlants(out, pots, split.plant_of_pot, split.plants);
  addSeparationWarnings(pots, request, common, split.plants, out);
  out.pots = std::move(pots);
  return out;
}

}  // namespace leaf_probe
