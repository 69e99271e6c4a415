// Leaf tracking across days: registration (coarse turn search + trimmed 4-DoF ICP) and segment assignment. The
// nearest-point queries go to FLANN's k-d tree directly (header-only), with a result set that neither allocates nor
// walks past the distance the caller caps at.
#include "leaf_probe/perception/leaf_tracking.h"

#include <flann/algorithms/dist.h>
#include <flann/algorithms/kdtree_single_index.h>
#include <flann/util/result_set.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numeric>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include "leaf_probe/common/parallel.h"
#include "leaf_probe/common/stopwatch.h"
#include "leaf_probe/geometry/cell_key.h"
#include "leaf_probe/perception/leaf_segmenter.h"

namespace leaf_probe {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kRadToDeg = 180.0 / M_PI;
/// Points of the coarse turn search and of the overlap test per segment: enough for a stable share, few enough
/// to stay well inside the time budget.
constexpr size_t kCoarseSamples = 600;
constexpr size_t kStartSamples = 1000;  // ICP from each start
constexpr size_t kIcpSamples = 2500;    // the final refinement of the best start
constexpr int kStartIterations = 12;
constexpr size_t kOverlapSamplesPerSegment = 400;
constexpr size_t kShiftGridSamples = 150;  // per shift of the coarse grid
/// Share of a segment's points nearest the plant axis whose mean is "where the leaf joins the stem".
constexpr double kBaseShare = 0.05;
/// Turns of the coarse search closer than this to a better one are not separate starts.
constexpr double kStartSeparationDeg = 10.0;

using Clock = std::chrono::steady_clock;

/// One point per occupied voxel (the first), so that dense and sparse parts weigh by area, not by sampling.
std::vector<Eigen::Vector3f> thin(const std::vector<Eigen::Vector3f>& points, double voxel_m) {
  std::unordered_set<int64_t> seen;
  seen.reserve(points.size());
  std::vector<Eigen::Vector3f> out;
  const float inv = static_cast<float>(1.0 / voxel_m);
  for (const auto& p : points) {
    if (seen.insert(cellKey((p * inv).array().floor().cast<int>().matrix())).second) out.push_back(p);
  }
  return out;
}

/// Every k-th element so that at most `count` remain.
template <typename T>
std::vector<T> everyKth(const std::vector<T>& in, size_t count) {
  if (in.size() <= count) return in;
  std::vector<T> out;
  out.reserve(count);
  const double step = static_cast<double>(in.size()) / count;
  for (size_t i = 0; i < count; ++i) out.push_back(in[static_cast<size_t>(i * step)]);
  return out;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

/// Where the plant stands: pot centre if given, else the median across the up axis of the points above `cut_h`, at
/// height `floor_h`. Not the lowest points themselves: seen from above, the soil and the rim show through the leaves
/// in patches that change from day to day (on the mock-up their median moved 5-13 cm between two days while the pots
/// moved 1-2 cm); the plant above them is balanced about its stem to within a few cm, and the coarse search's shift
/// grid takes up the rest.
Eigen::Vector3d plantPivot(const std::vector<Eigen::Vector3f>& points, const std::optional<PotAnchor>& pot,
                           const Eigen::Vector3d& up, double floor_h, double cut_h) {
  if (pot) return pot->centre_m;
  const Eigen::Vector3d e1 = up.unitOrthogonal();
  const Eigen::Vector3d e2 = up.cross(e1);
  std::vector<double> la, lb, a, b;
  la.reserve(points.size());
  lb.reserve(points.size());
  for (const auto& pf : points) {
    const Eigen::Vector3d p = pf.cast<double>();
    a.push_back(p.dot(e1));
    b.push_back(p.dot(e2));
    if (p.dot(up) <= cut_h) continue;
    la.push_back(a.back());
    lb.push_back(b.back());
  }
  if (la.empty()) {  // a flat cloud: all of it
    la = a;
    lb = b;
  }
  return quantile(la, 0.5) * e1 + quantile(lb, 0.5) * e2 + floor_h * up;
}

constexpr double kFloorQuantile = 0.01;
constexpr size_t kMinRegistrationPoints = 200;

/// Height along `up` of the lowest `q` share of the points.
double lowestOf(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& up, double q) {
  std::vector<double> h;
  h.reserve(points.size());
  for (const auto& p : points) h.push_back(p.cast<double>().dot(up));
  return quantile(h, q);
}

/// A cloud's floor for registration: its lowest 1 %, or the pot centre's height when that is higher.
double floorOf(const std::vector<Eigen::Vector3f>& points, const std::optional<PotAnchor>& pot,
               const Eigen::Vector3d& up) {
  const double lowest = lowestOf(points, up, kFloorQuantile);
  return pot ? std::max(pot->centre_m.dot(up), lowest) : lowest;
}

Eigen::Isometry3d turnAbout(const Eigen::Vector3d& pivot_before, const Eigen::Vector3d& pivot_after,
                            const Eigen::Vector3d& up, double turn_rad) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(turn_rad, up).toRotationMatrix();
  T.translation() = pivot_before - T.linear() * pivot_after;
  return T;
}

struct WeightedPair {
  Eigen::Vector3d p;  // after (current estimate applied)
  Eigen::Vector3d q;  // before
  double w;
};

/// Turn about `up` and shift minimising sum w |R p + t - q|^2 (closed form: the turn only acts across the axis).
Eigen::Isometry3d fitTurnAndShift(const std::vector<WeightedPair>& pairs, const Eigen::Vector3d& up) {
  double wsum = 0.0;
  Eigen::Vector3d pm = Eigen::Vector3d::Zero(), qm = Eigen::Vector3d::Zero();
  for (const auto& x : pairs) {
    wsum += x.w;
    pm += x.w * x.p;
    qm += x.w * x.q;
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (wsum <= 0.0) return T;
  pm /= wsum;
  qm /= wsum;
  double s = 0.0, c = 0.0;
  for (const auto& x : pairs) {
    Eigen::Vector3d p = x.p - pm, q = x.q - qm;
    p -= p.dot(up) * up;
    q -= q.dot(up) * up;
    s += x.w * up.dot(p.cross(q));
    c += x.w * p.dot(q);
  }
  T.linear() = Eigen::AngleAxisd(std::atan2(s, c), up).toRotationMatrix();
  T.translation() = qm - T.linear() * pm;
  return T;
}

/// FLANN's result set for the single nearest point closer than a bound: no allocation per query (PCL's searches
/// allocate their answers), and the bound prunes the tree walk from the start.
class NearestWithinResult : public flann::ResultSet<float> {
 public:
  explicit NearestWithinResult(float max_sqr) : best_sqr_(max_sqr) {}
  bool full() const override { return true; }
  void addPoint(float sqr, size_t index) override {
    if (sqr < best_sqr_) {
      best_sqr_ = sqr;
      index_ = static_cast<int>(index);
    }
  }
  float worstDist() const override { return best_sqr_; }
  int index() const { return index_; }
  float sqr() const { return best_sqr_; }

 private:
  float best_sqr_;
  int index_ = -1;
};

/// Exact nearest-point queries on a fixed cloud (a FLANN k-d tree; read-only, so threads may share it).
class NearestPoints {
 public:
  explicit NearestPoints(const std::vector<Eigen::Vector3f>& points) : xyz_(3 * points.size()) {
    for (size_t i = 0; i < points.size(); ++i) {
      for (int c = 0; c < 3; ++c) xyz_[3 * i + c] = points[i][c];
    }
    if (points.empty()) return;
    index_ = std::make_unique<flann::KDTreeSingleIndex<flann::L2_Simple<float>>>(
        flann::Matrix<float>(xyz_.data(), points.size(), 3), flann::KDTreeSingleIndexParams(kKdLeafSize));
    index_->buildIndex();
  }
  /// Index and squared distance of the nearest point (-1 when the cloud is empty).
  std::pair<int, float> nearest(const Eigen::Vector3d& p) const {
    return nearestWithin(p, std::numeric_limits<double>::infinity());
  }
  /// The same, but only within `radius` (-1 and max beyond it): what a caller that caps or gates the distance
  /// needs; the walk stops at the radius instead of going on to a far nearest point.
  std::pair<int, float> nearestWithin(const Eigen::Vector3d& p, double radius) const {
    if (!index_) return {-1, std::numeric_limits<float>::max()};
    const float bound = std::isfinite(radius) ? static_cast<float>(radius * radius) : std::numeric_limits<float>::max();
    NearestWithinResult result(bound);
    const float q[3] = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
    index_->findNeighbors(result, q, flann::SearchParams());
    if (result.index() < 0) return {-1, std::numeric_limits<float>::max()};
    return {result.index(), result.sqr()};
  }
  Eigen::Vector3d point(int index) const {
    return Eigen::Vector3d(xyz_[3 * index], xyz_[3 * index + 1], xyz_[3 * index + 2]);
  }

 private:
  static constexpr int kKdLeafSize = 15;  // PCL's choice for its FLANN trees
  std::vector<float> xyz_;
  std::unique_ptr<flann::KDTreeSingleIndex<flann::L2_Simple<float>>> index_;
};

/// Trimmed mean closest-point distance (capped) of `samples` under T: the coarse search's score.
double trimmedScore(const NearestPoints& before, const std::vector<Eigen::Vector3f>& samples,
                    const Eigen::Isometry3d& T, double cap_m, double trim) {
  std::vector<double> d;
  d.reserve(samples.size());
  for (const auto& p : samples)
    d.push_back(
        std::min(cap_m, std::sqrt(static_cast<double>(before.nearestWithin(T * p.cast<double>(), cap_m).second))));
  const size_t keep = std::max<size_t>(1, static_cast<size_t>(trim * d.size()));
  std::nth_element(d.begin(), d.begin() + (keep - 1), d.end());
  return std::accumulate(d.begin(), d.begin() + keep, 0.0) / keep;
}

/// A few trimmed translation-only steps from T (the coarse search's shift per turn).
Eigen::Isometry3d shiftOnly(const NearestPoints& before, const std::vector<Eigen::Vector3f>& samples,
                            Eigen::Isometry3d T, const LeafTrackingConfig& config) {
  constexpr int kShiftSteps = 3;
  std::vector<std::pair<double, Eigen::Vector3d>> offsets;
  const double max_d2 = config.icp_max_correspondence_m * config.icp_max_correspondence_m;
  for (int step = 0; step < kShiftSteps; ++step) {
    offsets.clear();
    for (const auto& a : samples) {
      const Eigen::Vector3d p = T * a.cast<double>();
      const auto [index, sqr] = before.nearestWithin(p, config.icp_max_correspondence_m);
      if (index >= 0 && sqr <= max_d2) offsets.push_back({sqr, before.point(index) - p});
    }
    if (offsets.size() < 3) break;
    const size_t keep = std::max<size_t>(3, static_cast<size_t>(config.icp_trim_fraction * offsets.size()));
    std::nth_element(offsets.begin(), offsets.begin() + (keep - 1), offsets.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < keep; ++k) mean += offsets[k].second;
    T.pretranslate(mean / static_cast<double>(keep));
  }
  return T;
}

struct IcpResult {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  double rms_m = 0.0;
  double inliers = 0.0;
  int iterations = 0;
};

IcpResult trimmedIcp(const NearestPoints& before, const std::vector<Eigen::Vector3f>& after,
                     const std::vector<double>& weights, Eigen::Isometry3d T, const Eigen::Vector3d& up,
                     const LeafTrackingConfig& config) {
  IcpResult result;
  double max_d = config.icp_max_correspondence_m;
  std::vector<std::pair<double, WeightedPair>> candidates;
  candidates.reserve(after.size());
  std::vector<WeightedPair> pairs;
  for (int it = 0; it < config.icp_max_iterations; ++it) {
    candidates.clear();
    for (size_t i = 0; i < after.size(); ++i) {
      const Eigen::Vector3d p = T * after[i].cast<double>();
      const auto [index, sqr] = before.nearestWithin(p, max_d);
      if (index < 0 || sqr > max_d * max_d) continue;
      candidates.push_back({sqr, {p, before.point(index), weights[i]}});
    }
    if (candidates.size() < 3) break;
    const size_t keep = std::max<size_t>(3, static_cast<size_t>(config.icp_trim_fraction * candidates.size()));
    std::nth_element(candidates.begin(), candidates.begin() + (keep - 1), candidates.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    pairs.clear();
    for (size_t k = 0; k < keep; ++k) pairs.push_back(candidates[k].second);
    const Eigen::Isometry3d step = fitTurnAndShift(pairs, up);
    T = step * T;
    result.iterations = it + 1;
    const double moved_m = step.translation().norm();
    const double turned_deg = Eigen::AngleAxisd(step.linear()).angle() * kRadToDeg;
    const bool small = moved_m < config.icp_converged_m && turned_deg < config.icp_converged_deg;
    if (small && max_d <= config.icp_min_correspondence_m) break;
    // Shrink the gate as the fit settles: wide to pull in, narrow to ignore what grew.
    constexpr double kShrink = 0.8;
    max_d = std::max(config.icp_min_correspondence_m, max_d * kShrink);
  }
  // Fit figures at the final transform.
  std::vector<double> d;
  d.reserve(after.size());
  size_t inliers = 0;
  for (const auto& a : after) {
    const double dist = std::sqrt(before.nearest(T * a.cast<double>()).second);
    d.push_back(dist);
    inliers += dist <= config.icp_min_correspondence_m;
  }
  const size_t keep = std::max<size_t>(1, static_cast<size_t>(config.icp_trim_fraction * d.size()));
  std::nth_element(d.begin(), d.begin() + (keep - 1), d.end());
  double sq = 0.0;
  for (size_t k = 0; k < keep; ++k) sq += d[k] * d[k];
  result.T = T;
  result.rms_m = std::sqrt(sq / keep);
  result.inliers = after.empty() ? 0.0 : static_cast<double>(inliers) / after.size();
  return result;
}

Eigen::Vector3d upOf(const PlantLeaves& before, const PlantLeaves& after, const LeafTrackingConfig& config) {
  Eigen::Vector3d up = config.up;
  if (before.pot && after.pot) up = before.pot->axis;
  if (!(up.norm() > 0.0) || !up.allFinite()) up = Eigen::Vector3d::UnitZ();
  return up.normalized();
}

struct SegmentFigures {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d base = Eigen::Vector3d::Zero();
  double area_m2 = 0.0;
  std::vector<int> samples;  // indices for the overlap test
};

Eigen::Vector3d pcaNormal(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& up) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
  Eigen::Vector3d n = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
  return n.dot(up) < 0.0 ? Eigen::Vector3d(-n) : n;
}

/// Segment figures in the before frame (T applied to the points), the base relative to the plant axis there.
SegmentFigures figuresOf(const PlantLeaves& plant, const TrackedSegment& segment, const Eigen::Isometry3d& T,
                         const Eigen::Vector3d& axis_point, const Eigen::Vector3d& up) {
  SegmentFigures f;
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(segment.indices.size());
  for (int i : segment.indices) pts.push_back(T * plant.points[i].cast<double>());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  f.centroid = mean;
  const bool given_normal = segment.normal.norm() > 0.5;
  f.normal = given_normal ? (T.linear() * segment.normal.normalized()).eval() : pcaNormal(pts, up);
  f.area_m2 = segment.area_m2;
  std::vector<std::pair<double, int>> radial;
  radial.reserve(pts.size());
  for (size_t k = 0; k < pts.size(); ++k) {
    Eigen::Vector3d r = pts[k] - axis_point;
    r -= r.dot(up) * up;
    radial.push_back({r.norm(), static_cast<int>(k)});
  }
  const size_t n_base = std::max<size_t>(1, static_cast<size_t>(kBaseShare * radial.size()));
  std::nth_element(radial.begin(), radial.begin() + (n_base - 1), radial.end());
  for (size_t k = 0; k < n_base; ++k) f.base += pts[radial[k].second];
  f.base /= static_cast<double>(n_base);
  f.samples = everyKth(segment.indices, kOverlapSamplesPerSegment);
  return f;
}

/// Per segment point, how deep inside the segment it lies (chamfer distance to its outline, in the segment's PCA
/// plane on a grid of `cell_m`): the deepest spot is well inside one leaf, also when a segment holds several.
std::vector<int> interiorDepths(const PlantLeaves& plant, const TrackedSegment& segment, double cell_m,
                                double layer_m) {
  const size_t n = segment.indices.size();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : segment.indices) mean += plant.points[i].cast<double>();
  mean /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : segment.indices) {
    const Eigen::Vector3d d = plant.points[i].cast<double>() - mean;
    cov += d * d.transpose();
  }
  const Eigen::Matrix3d basis = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors();
  const Eigen::Vector3d e1 = basis.col(2), e2 = basis.col(1), e3 = basis.col(0);
  std::vector<Eigen::Vector2d> uv;
  std::vector<double> depth;
  uv.reserve(n);
  depth.reserve(n);
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::max()), hi = -lo;
  for (int i : segment.indices) {
    const Eigen::Vector3d d = plant.points[i].cast<double>() - mean;
    uv.emplace_back(d.dot(e1), d.dot(e2));
    depth.push_back(d.dot(e3));
    lo = lo.cwiseMin(uv.back());
    hi = hi.cwiseMax(uv.back());
  }
  constexpr int kMaxCells = 400;  // per axis: a 0.8 m leaf at 2 mm
  const int w = std::min(kMaxCells, static_cast<int>((hi.x() - lo.x()) / cell_m) + 3);
  const int h = std::min(kMaxCells, static_cast<int>((hi.y() - lo.y()) / cell_m) + 3);
  auto cellOf = [&](const Eigen::Vector2d& q) {
    const int x = std::clamp(static_cast<int>((q.x() - lo.x()) / cell_m) + 1, 1, w - 2);
    const int y = std::clamp(static_cast<int>((q.y() - lo.y()) / cell_m) + 1, 1, h - 2);
    return y * w + x;
  };
  // Chamfer distance (3-4) to the nearest empty cell, two passes; the border row and column stay empty. Cells
  // where the segment has two layers (leaves lying over each other) count as empty: the spot stays on one leaf.
  constexpr int kFar = 1 << 28;
  const size_t cells = static_cast<size_t>(w) * h;
  std::vector<double> low(cells, std::numeric_limits<double>::max()), high(cells, -std::numeric_limits<double>::max());
  for (size_t k = 0; k < n; ++k) {
    const int c = cellOf(uv[k]);
    low[c] = std::min(low[c], depth[k]);
    high[c] = std::max(high[c], depth[k]);
  }
  std::vector<int> dist(cells, 0);
  for (size_t c = 0; c < cells; ++c) {
    if (high[c] >= low[c] && high[c] - low[c] <= layer_m) dist[c] = kFar;
  }
  for (int y = 1; y < h - 1; ++y) {
    for (int x = 1; x < w - 1; ++x) {
      int& d = dist[y * w + x];
      if (d == 0) continue;
      d = std::min({d, dist[y * w + x - 1] + 3, dist[(y - 1) * w + x] + 3, dist[(y - 1) * w + x - 1] + 4,
                    dist[(y - 1) * w + x + 1] + 4});
    }
  }
  for (int y = h - 2; y >= 1; --y) {
    for (int x = w - 2; x >= 1; --x) {
      int& d = dist[y * w + x];
      if (d == 0) continue;
      d = std::min({d, dist[y * w + x + 1] + 3, dist[(y + 1) * w + x] + 3, dist[(y + 1) * w + x + 1] + 4,
                    dist[(y + 1) * w + x - 1] + 4});
    }
  }
  std::vector<int> out(n);
  for (size_t k = 0; k < n; ++k) out[k] = dist[cellOf(uv[k])];
  return out;
}

int interiorPoint(const PlantLeaves& plant, const TrackedSegment& segment, double cell_m, double layer_m) {
  const std::vector<int> depth = interiorDepths(plant, segment, cell_m, layer_m);
  return segment.indices[std::max_element(depth.begin(), depth.end()) - depth.begin()];
}

Status checkSegments(const PlantLeaves& plant, const char* day) {
  if (plant.segments.empty()) return Error{std::string("the ") + day + " plant has no leaf segments"};
  for (const auto& s : plant.segments) {
    if (s.indices.empty()) return Error{std::string(day) + " segment " + std::to_string(s.id) + " has no points"};
    for (int i : s.indices) {
      if (i < 0 || static_cast<size_t>(i) >= plant.points.size()) {
        return Error{std::string(day) + " segment " + std::to_string(s.id) + " indexes point " + std::to_string(i) +
                     " of " + std::to_string(plant.points.size())};
      }
    }
  }
  return Status::Ok();
}

}  // namespace

Status checkPlantCloudMetres(const std::vector<Eigen::Vector3f>& points, const LeafTrackingConfig& config) {
  if (points.empty()) return Error{"the cloud is empty"};
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  Eigen::Vector3f hi = -lo;
  for (const auto& p : points) {
    if (!p.allFinite()) return Error{"the cloud has non-finite points"};
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double extent = (hi - lo).cast<double>().maxCoeff();
  const double largest = std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff());
  if (extent > config.max_plant_extent_m || largest > config.max_coordinate_m) {
    return Error{"the cloud spans " + std::to_string(extent) + " m with coordinates up to " + std::to_string(largest) +
                 ": a plant in metres spans well under " + std::to_string(config.max_plant_extent_m) +
                 " m (is it in millimetres?)"};
  }
  return Status::Ok();
}

PlantLeaves plantLeavesFromSegmentation(const LeafSegmentation& segmentation, const std::optional<PotAnchor>& pot) {
  PlantLeaves plant;
  plant.pot = pot;
  if (segmentation.cloud) {
    plant.points.reserve(segmentation.cloud->size());
    for (const auto& p : *segmentation.cloud) plant.points.emplace_back(p.x, p.y, p.z);
  }
  for (const auto& s : segmentation.segments) {
    TrackedSegment t;
    t.id = s.id;
    t.indices = s.indices;
    t.centroid = s.centroid;
    t.area_m2 = s.area_m2;
    // The PCA normal (oriented up, or along the pot's axis): the same one matching would compute from the points,
    // kept so that a study stores each observation's normal.
    if (!t.indices.empty()) {
      std::vector<Eigen::Vector3d> pts;
      pts.reserve(t.indices.size());
      for (int i : t.indices) pts.push_back(plant.points[i].cast<double>());
      t.normal = pcaNormal(pts, pot ? pot->axis.normalized() : Eigen::Vector3d::UnitZ());
    }
    plant.segments.push_back(std::move(t));
  }
  return plant;
}

std::vector<int> solveAssignment(const Eigen::MatrixXd& cost, double forbidden) {
  const int rows = static_cast<int>(cost.rows()), cols = static_cast<int>(cost.cols());
  std::vector<int> assignment(rows, -1);
  if (rows == 0 || cols == 0) return assignment;
  // Kuhn-Munkres with potentials on n <= m (transposed otherwise); forbidden entries cost more than any sum of
  // allowed ones, so they are chosen only when nothing else is left and are then dropped.
  const bool transposed = rows > cols;
  const Eigen::MatrixXd a = transposed ? Eigen::MatrixXd(cost.transpose()) : cost;
  const int n = static_cast<int>(a.rows()), m = static_cast<int>(a.cols());
  double largest = 0.0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      if (a(i, j) < forbidden) largest = std::max(largest, std::abs(a(i, j)));
    }
  }
  const double big = (largest + 1.0) * (n + 1) * 2.0;
  auto c = [&](int i, int j) { return a(i, j) >= forbidden || !std::isfinite(a(i, j)) ? big : a(i, j); };
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0.0), v(m + 1, 0.0);
  std::vector<int> p(m + 1, 0), way(m + 1, 0);  // p[j]: row (1-based) assigned to column j; 0 = none
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(m + 1, inf);
    std::vector<char> used(m + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = c(i0 - 1, j - 1) - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  for (int j = 1; j <= m; ++j) {
    if (p[j] == 0) continue;
    const int i = p[j] - 1, col = j - 1;
    if (c(i, col) >= big) continue;
    if (transposed) {
      assignment[col] = i;
    } else {
      assignment[i] = col;
    }
  }
  return assignment;
}

namespace {

/// What the coarse turn search works on: the before day's tree, the after day's samples, the pivots, the vertical
/// and the shift grids' axes and reach.
struct CoarseSearch {
  const NearestPoints& tree;
  const std::vector<Eigen::Vector3f>& samples;       ///< for the closest-point shift and the turn's score
  const std::vector<Eigen::Vector3f>& grid_samples;  ///< for the shift grids
  Eigen::Vector3d pivot_b, pivot_a, up;
  Eigen::Vector3d e1, e2;  ///< across the axis
  int shift_steps = 0;     ///< grid steps across the axis, each way
  int lift_steps = 0;      ///< grid steps along it, each way
};

// The turn by `turn` rad about the vertical through the pivots, with its best shift (T); returns its score. The
// pivots are only estimates: growth and occlusion move the plant's centre by a few cm, and the floors they stand on
// differ too (soil seen through the leaves on one day, not the next: 2.5 cm on the mock-up). So each turn gets its
// best shift on grids first (across the axis, along it, across again next to the best; the closest-point steps
// after them only reach ~2 cm).
double shiftedTurn(const CoarseSearch& s, double turn, const LeafTrackingConfig& config, Eigen::Isometry3d& T) {
  const Eigen::Isometry3d T0 = turnAbout(s.pivot_b, s.pivot_a, s.up, turn);
  T = T0;
  double best_grid = std::numeric_limits<double>::max();
  auto tryShift = [&](const Eigen::Isometry3d& from, const Eigen::Vector3d& shift, Eigen::Isometry3d& to) {
    Eigen::Isometry3d C = from;
    C.pretranslate(shift);
    const double score =
        trimmedScore(s.tree, s.grid_samples, C, config.icp_max_correspondence_m, config.icp_trim_fraction);
    if (score < best_grid) {
      best_grid = score;
      to = C;
    }
  };
  auto across = [&](int reach) {
    const Eigen::Isometry3d from = T;
    for (int i = -reach; i <= reach; ++i) {
      for (int j = -reach; j <= reach; ++j) {
        if (i != 0 || j != 0) tryShift(from, (i * s.e1 + j * s.e2) * config.coarse_shift_step_m, T);
      }
    }
  };
  tryShift(T0, Eigen::Vector3d::Zero(), T);
  across(s.shift_steps);
  {
    const Eigen::Isometry3d from = T;
    for (int l = -s.lift_steps; l <= s.lift_steps; ++l) {
      if (l != 0) tryShift(from, l * config.coarse_shift_step_m * s.up, T);
    }
  }
  across(std::min(1, s.shift_steps));  // the neighbours of the best only
  T = shiftOnly(s.tree, s.samples, T, config);
  return trimmedScore(s.tree, s.samples, T, config.icp_max_correspondence_m, config.icp_trim_fraction);
}

// Coarse: the turn about the vertical axis through the pivots, scored by the trimmed closest-point distance. The
// best-scoring turns, kStartSeparationDeg apart, with their shifts: the ICP starts (at most icp_starts).
std::vector<Eigen::Isometry3d> coarseStarts(const CoarseSearch& s, const LeafTrackingConfig& config) {
  const int steps = static_cast<int>(std::floor(config.yaw_search_range_deg / config.yaw_search_step_deg));
  const size_t turns = static_cast<size_t>(2 * steps + 1);
  std::vector<std::pair<double, double>> scored(turns);  // score, turn (rad)
  std::vector<Eigen::Isometry3d> shifts(turns);          // per turn of the grid, in grid order
  auto coarseTurn = [&](size_t index) {
    const int k = static_cast<int>(index) - steps;
    const double turn = k * config.yaw_search_step_deg * kDegToRad;
    scored[index] = {shiftedTurn(s, turn, config, shifts[index]), turn};
  };
  // The turns are independent (the tree is only read): spread over the cores, the same result in any order.
  parallelFor(turns, threadCount(config.threads), coarseTurn);
  std::vector<size_t> order(scored.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t x, size_t y) { return scored[x].first < scored[y].first; });
  std::vector<double> start_turns;
  std::vector<Eigen::Isometry3d> starts;
  for (size_t k : order) {
    if (static_cast<int>(starts.size()) >= config.icp_starts) break;
    const double turn = scored[k].second;
    bool separate = true;
    for (double st : start_turns) separate &= std::abs(st - turn) * kRadToDeg >= kStartSeparationDeg;
    if (!separate) continue;
    start_turns.push_back(turn);
    starts.push_back(shifts[k]);
  }
  return starts;
}

// Fine: trimmed ICP from each start; the lower structure weighs more. A short ICP from every start on few points
// (a_start) picks the basin; the best is refined on more (a).
IcpResult fineRegistration(const NearestPoints& tree, const std::vector<Eigen::Vector3f>& a,
                           const std::vector<Eigen::Vector3f>& a_start, const std::vector<Eigen::Isometry3d>& starts,
                           const Eigen::Vector3d& up, const LeafTrackingConfig& config) {
  double lowest = std::numeric_limits<double>::max();
  for (const auto& p : a) lowest = std::min(lowest, p.cast<double>().dot(up));
  auto weightsOf = [&](const std::vector<Eigen::Vector3f>& pts) {
    std::vector<double> w(pts.size(), 1.0);
    for (size_t i = 0; i < pts.size(); ++i) {
      if (pts[i].cast<double>().dot(up) - lowest <= config.low_band_m) w[i] = config.icp_low_weight;
    }
    return w;
  };
  LeafTrackingConfig short_run = config;
  short_run.icp_max_iterations = std::min(config.icp_max_iterations, kStartIterations);
  const std::vector<double> start_weights = weightsOf(a_start);
  IcpResult best;
  bool have = false;
  for (const Eigen::Isometry3d& start : starts) {
    const IcpResult r = trimmedIcp(tree, a_start, start_weights, start, up, short_run);
    if (!have || r.inliers > best.inliers + 1e-9 ||
        (std::abs(r.inliers - best.inliers) <= 1e-9 && r.rms_m < best.rms_m)) {
      best = r;
      have = true;
    }
  }
  LeafTrackingConfig refine = config;
  refine.icp_max_correspondence_m = std::max(config.icp_min_correspondence_m, 2.0 * best.rms_m);
  const int start_iterations = best.iterations;
  best = trimmedIcp(tree, a, weightsOf(a), best.T, up, refine);
  best.iterations += start_iterations;
  return best;
}

// The registration the fit gives: its turn about the vertical, its figures, and a refusal past the limits.
PlantRegistration registrationOf(const IcpResult& best, const Eigen::Vector3d& up, const LeafTrackingConfig& config) {
  PlantRegistration out;
  out.T_before_after = best.T;
  const Eigen::AngleAxisd turn(best.T.linear());
  out.turn_deg = turn.angle() * kRadToDeg * (turn.axis().dot(up) < 0.0 ? -1.0 : 1.0);
  out.fitness_rms_m = best.rms_m;
  out.inlier_fraction = best.inliers;
  out.iterations = best.iterations;
  if (out.fitness_rms_m > config.max_registration_rms_m || out.inlier_fraction < config.min_registration_inliers) {
    out.accepted = false;
    char text[200];
    std::snprintf(text, sizeof text,
                  "registration refused: fit %.2f mm RMS with %.0f %% inliers (limits %.1f mm, %.0f %%); the "
                  "leaves are not re-identified",
                  out.fitness_rms_m * 1e3, out.inlier_fraction * 100.0, config.max_registration_rms_m * 1e3,
                  config.min_registration_inliers * 100.0);
    out.refusal = text;
  }
  return out;
}

}  // namespace

Result<PlantRegistration> registerPlant(const PlantLeaves& before, const PlantLeaves& after,
                                        const LeafTrackingConfig& config) {
  if (auto s = checkPlantCloudMetres(before.points, config); !s) return Error{"before: " + s.error()};
  if (auto s = checkPlantCloudMetres(after.points, config); !s) return Error{"after: " + s.error()};
  if (!(config.registration_voxel_m > 0.0) || !(config.yaw_search_step_deg > 0.0) || config.icp_starts < 1 ||
      !(config.icp_trim_fraction > 0.0 && config.icp_trim_fraction <= 1.0)) {
    return Error{
        "leaf tracking: registration_voxel_m, yaw_search_step_deg, icp_starts and icp_trim_fraction "
        "must be positive (trim at most 1)"};
  }
  const Eigen::Vector3d up = upOf(before, after, config);
  // The soil, the rim and the stem's foot are round about the axis: they hold no turn, only a shift, and a scanned
  // soil disc outweighs the plant. The turn and shift are fitted on what stands above them.
  // One cut for both days: the two scans share the vertical reference (the chamber's frame; a pot is turned and
  // moved on its shelf, not lifted). Each day's own floor is not enough: seen from above, the soil shows through one
  // day's leaves and not through the next day's grown ones, and then the lowest points of the two days lie 4-9 cm
  // apart (soybean, 3 pots over 3 days). Cut at each, one day keeps its lowest leaves and the other does not, and the
  // search starts that far off in height: turns of 40 deg instead of -23 were fitted, 2 cm RMS. The higher of the two
  // floors cuts both alike.
  const double floor_h = std::max(floorOf(before.points, before.pot, up), floorOf(after.points, after.pot, up));
  const double cut_h = floor_h + config.registration_floor_m;
  const Eigen::Vector3d pivot_b = plantPivot(before.points, before.pot, up, floor_h, cut_h);
  const Eigen::Vector3d pivot_a = plantPivot(after.points, after.pot, up, floor_h, cut_h);
  auto above = [&](const std::vector<Eigen::Vector3f>& pts) {
    std::vector<Eigen::Vector3f> out;
    out.reserve(pts.size());
    for (const auto& p : pts) {
      if (p.cast<double>().dot(up) > cut_h) out.push_back(p);
    }
    return out.size() >= kMinRegistrationPoints ? out : pts;
  };
  const std::vector<Eigen::Vector3f> b = thin(above(before.points), config.registration_voxel_m);
  const std::vector<Eigen::Vector3f> a = everyKth(thin(above(after.points), config.registration_voxel_m), kIcpSamples);
  const std::vector<Eigen::Vector3f> a_start = everyKth(a, kStartSamples);
  const NearestPoints tree(b);

  const std::vector<Eigen::Vector3f> samples = everyKth(a, kCoarseSamples);
  const std::vector<Eigen::Vector3f> grid_samples = everyKth(a, kShiftGridSamples);
  CoarseSearch coarse{tree, samples, grid_samples, pivot_b, pivot_a, up, up.unitOrthogonal(), Eigen::Vector3d::Zero()};
  coarse.e2 = up.cross(coarse.e1);
  if (config.coarse_shift_step_m > 0.0) {
    coarse.shift_steps = static_cast<int>(std::floor(config.coarse_shift_range_m / config.coarse_shift_step_m));
    coarse.lift_steps = static_cast<int>(std::floor(config.coarse_lift_range_m / config.coarse_shift_step_m));
  }
  const std::vector<Eigen::Isometry3d> starts = coarseStarts(coarse, config);
  return registrationOf(fineRegistration(tree, a, a_start, starts, up, config), up, config);
}

namespace {

// Per point of the plant: the index of its segment, or -1.
std::vector<int> segmentLabels(const PlantLeaves& plant) {
  std::vector<int> labels(plant.points.size(), -1);
  for (size_t k = 0; k < plant.segments.size(); ++k) {
    for (int i : plant.segments[k].indices) labels[i] = static_cast<int>(k);
  }
  return labels;
}

/// Overlap both ways, per (before, after) segment pair: the share of the after segment's samples whose nearest
/// before point lies in the before segment (share_a), and the other way round (share_b), within
/// overlap_distance_m.
struct Overlaps {
  Eigen::MatrixXd share_a, share_b;
};

Overlaps overlapShares(const std::vector<SegmentFigures>& fb, const std::vector<SegmentFigures>& fa,
                       const PlantLeaves& before, const std::vector<Eigen::Vector3f>& after_in_before,
                       const NearestPoints& tree_b, const NearestPoints& tree_a, const std::vector<int>& labels_b,
                       const std::vector<int>& labels_a, double overlap_distance_m) {
  const size_t nb = fb.size(), na = fa.size();
  const double d2 = overlap_distance_m * overlap_distance_m;
  Overlaps o{Eigen::MatrixXd::Zero(nb, na), Eigen::MatrixXd::Zero(nb, na)};
  for (size_t j = 0; j < na; ++j) {
    for (int i : fa[j].samples) {
      const auto [k, sqr] = tree_b.nearest(after_in_before[i].cast<double>());
      if (k >= 0 && sqr <= d2 && labels_b[k] >= 0) o.share_a(labels_b[k], j) += 1.0 / fa[j].samples.size();
    }
  }
  for (size_t i = 0; i < nb; ++i) {
    for (int k0 : fb[i].samples) {
      const auto [k, sqr] = tree_a.nearest(before.points[k0].cast<double>());
      if (k >= 0 && sqr <= d2 && labels_a[k] >= 0) o.share_b(i, labels_a[k]) += 1.0 / fb[i].samples.size();
    }
  }
  return o;
}

// The figures and the cost of every (before, after) pair into `pairs`, and the assignment's cost matrix: a pair
// past a gate, or any pair when the registration was refused, is `forbidden`; columns na.. are "not seen today"
// for any before segment, at the price of the costliest acceptable pair.
Eigen::MatrixXd pairCosts(const PlantLeaves& before, const PlantLeaves& after, const std::vector<SegmentFigures>& fb,
                          const std::vector<SegmentFigures>& fa, const Overlaps& o, bool registration_accepted,
                          double forbidden, const LeafTrackingConfig& config,
                          std::vector<std::vector<LeafPair>>& pairs) {
  const size_t nb = fb.size(), na = fa.size();
  Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(nb, na + nb, config.max_pair_cost);
  pairs.assign(nb, std::vector<LeafPair>(na));
  const double log_area_gate = std::log(std::max(config.max_area_ratio, 1.0 / config.min_area_ratio));
  for (size_t i = 0; i < nb; ++i) {
    for (size_t j = 0; j < na; ++j) {
      LeafPair& q = pairs[i][j];
      q.before_id = before.segments[i].id;
      q.after_id = after.segments[j].id;
      q.overlap = std::max(o.share_a(i, j), o.share_b(i, j));
      q.centroid_distance_m = (fa[j].centroid - fb[i].centroid).norm();
      q.normal_angle_deg = std::acos(std::clamp(std::abs(fa[j].normal.dot(fb[i].normal)), 0.0, 1.0)) * kRadToDeg;
      const bool areas = fb[i].area_m2 > 0.0 && fa[j].area_m2 > 0.0;
      q.area_ratio = areas ? fa[j].area_m2 / fb[i].area_m2 : 1.0;
      q.base_distance_m = (fa[j].base - fb[i].base).norm();
      const bool gated = q.centroid_distance_m > config.max_centroid_distance_m ||
                         q.normal_angle_deg > config.max_normal_angle_deg ||
                         q.base_distance_m > config.max_base_distance_m || q.area_ratio < config.min_area_ratio ||
                         q.area_ratio > config.max_area_ratio ||
                         (q.overlap < config.min_overlap && q.centroid_distance_m > config.close_centroid_m);
      q.cost = config.weight_overlap * (1.0 - q.overlap) +
               config.weight_centroid * q.centroid_distance_m / config.max_centroid_distance_m +
               config.weight_normal * q.normal_angle_deg / config.max_normal_angle_deg +
               config.weight_area * std::abs(std::log(q.area_ratio)) / log_area_gate +
               config.weight_base * q.base_distance_m / config.max_base_distance_m;
      cost(i, j) = gated || !registration_accepted ? forbidden : q.cost;
    }
  }
  return cost;
}

// The segment point nearest `target` (given in the before frame; to_before maps the segment's points there).
Eigen::Vector3d nearestSegmentPoint(const PlantLeaves& plant, const TrackedSegment& segment,
                                    const Eigen::Isometry3d& to_before, const Eigen::Vector3d& target) {
  int best = segment.indices.front();
  double best_d = std::numeric_limits<double>::max();
  for (int k : segment.indices) {
    const double d = (to_before * plant.points[k].cast<double>() - target).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = k;
    }
  }
  return plant.points[best].cast<double>();
}

/// The after day as the same-spot search sees it: its points in the before frame (as a tree, T: after -> before),
/// their segment labels.
struct AfterDay {
  const PlantLeaves& plant;
  const Eigen::Isometry3d& T;
  const NearestPoints& tree;
  const std::vector<int>& labels;
};

// The two points of matched pair (before segment i, after segment j): the deepest spot of the before segment where
// today's surface lies on yesterday's (the leaf did not move there): the two points then name the same spot, also
// when a segment holds several leaves.
void placeSameSpot(const PlantLeaves& before, size_t i, const SegmentFigures& fb_i, const AfterDay& after, int j,
                   const SegmentFigures& fa_j, const LeafTrackingConfig& config, LeafPair& pair) {
  const TrackedSegment& seg = before.segments[i];
  const std::vector<int> depth = interiorDepths(before, seg, config.interior_cell_m, config.interior_layer_m);
  std::vector<size_t> order(depth.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t x, size_t y) { return depth[x] > depth[y]; });
  // The spot must lie inside one leaf on both days: deep in the after segment too (not where a neighbouring
  // leaf grew over it).
  const TrackedSegment& seg_a = after.plant.segments[j];
  const std::vector<int> depth_a = interiorDepths(after.plant, seg_a, config.interior_cell_m, config.interior_layer_m);
  std::unordered_map<int, int> depth_at;
  for (size_t k = 0; k < seg_a.indices.size(); ++k) depth_at[seg_a.indices[k]] = depth_a[k];
  constexpr int kMinAfterDepth = 9;  // chamfer units: 3 per cell, so 3 cells from the outline or an overlap
  const double stable2 = config.same_spot_m * config.same_spot_m;
  for (size_t k : order) {
    const Eigen::Vector3d p = before.points[seg.indices[k]].cast<double>();
    const auto [q, sqr] = after.tree.nearest(p);
    if (q < 0 || sqr > stable2 || after.labels[q] != j) continue;
    if (depth_at[q] < std::min(kMinAfterDepth, depth[k])) continue;
    pair.before_point = p;
    pair.after_point = after.plant.points[q].cast<double>();
    return;
  }
  // Nowhere the same surface: the deepest spot, moved as the leaf grows out from where it joins the stem.
  pair.before_point = before.points[seg.indices[order.front()]].cast<double>();
  constexpr double kMaxLinearGrowth = 1.6;
  const double scale = std::clamp(std::sqrt(pair.area_ratio), 1.0 / kMaxLinearGrowth, kMaxLinearGrowth);
  const Eigen::Vector3d expected = fa_j.base + scale * (pair.before_point - fb_i.base);
  pair.after_point = nearestSegmentPoint(after.plant, seg_a, after.T, expected);
}

}  // namespace

Result<LeafMatching> matchLeaves(const PlantLeaves& before, const PlantLeaves& after,
                                 const LeafTrackingConfig& config) {
  const auto t0 = Clock::now();
  if (auto s = checkPlantCloudMetres(before.points, config); !s) return Error{"before: " + s.error()};
  if (auto s = checkPlantCloudMetres(after.points, config); !s) return Error{"after: " + s.error()};
  if (auto s = checkSegments(before, "before"); !s) return Error{s.error()};
  if (auto s = checkSegments(after, "after"); !s) return Error{s.error()};
  auto registration = registerPlant(before, after, config);
  if (!registration) return Error{registration.error()};
  LeafMatching out;
  out.registration = *registration;
  out.timings.registration_ms = msSince(t0);
  const auto t1 = Clock::now();

  const Eigen::Vector3d up = upOf(before, after, config);
  const Eigen::Isometry3d& T = registration->T_before_after;
  const double floor_b = floorOf(before.points, before.pot, up);
  const Eigen::Vector3d axis_point =
      plantPivot(before.points, before.pot, up, floor_b, floor_b + config.registration_floor_m);
  const size_t nb = before.segments.size(), na = after.segments.size();
  std::vector<SegmentFigures> fb, fa;
  for (const auto& s : before.segments)
    fb.push_back(figuresOf(before, s, Eigen::Isometry3d::Identity(), axis_point, up));
  for (const auto& s : after.segments) fa.push_back(figuresOf(after, s, T, axis_point, up));

  const std::vector<int> labels_b = segmentLabels(before), labels_a = segmentLabels(after);
  std::vector<Eigen::Vector3f> after_in_before;
  after_in_before.reserve(after.points.size());
  for (const auto& p : after.points) after_in_before.push_back((T * p.cast<double>()).cast<float>());
  const NearestPoints tree_b(before.points), tree_a(after_in_before);
  const Overlaps overlaps =
      overlapShares(fb, fa, before, after_in_before, tree_b, tree_a, labels_b, labels_a, config.overlap_distance_m);

  const double forbidden = 1e9;
  std::vector<std::vector<LeafPair>> pairs;
  const Eigen::MatrixXd cost =
      pairCosts(before, after, fb, fa, overlaps, registration->accepted, forbidden, config, pairs);
  const std::vector<int> assignment = solveAssignment(cost, forbidden);
  const AfterDay after_day{after, T, tree_a, labels_a};
  std::vector<char> taken(na, 0);
  for (size_t i = 0; i < nb; ++i) {
    const int j = assignment[i];
    if (j >= 0 && static_cast<size_t>(j) < na) {
      LeafPair pair = pairs[i][j];
      placeSameSpot(before, i, fb[i], after_day, j, fa[j], config, pair);
      out.pairs.push_back(pair);
      taken[j] = 1;
    } else {
      out.missing_ids.push_back(before.segments[i].id);
      const int k = interiorPoint(before, before.segments[i], config.interior_cell_m, config.interior_layer_m);
      out.missing_leaves.push_back({before.segments[i].id, before.points[k].cast<double>()});
    }
  }
  for (size_t j = 0; j < na; ++j) {
    if (taken[j]) continue;
    out.new_ids.push_back(after.segments[j].id);
    const int k = interiorPoint(after, after.segments[j], config.interior_cell_m, config.interior_layer_m);
    out.new_leaves.push_back({after.segments[j].id, after.points[k].cast<double>()});
  }
  std::sort(out.pairs.begin(), out.pairs.end(),
            [](const LeafPair& x, const LeafPair& y) { return x.before_id < y.before_id; });
  out.timings.matching_ms = msSince(t1);
  out.timings.total_ms = msSince(t0);
  return out;
}

}  // namespace leaf_probe
