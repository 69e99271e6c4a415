#include "leaf_probe/perception/scan_coverage.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_set>

#include "leaf_probe/geometry/cell_key.h"
#include "leaf_probe/geometry/point_grid.h"

namespace leaf_probe {

namespace {

using Interval = std::pair<double, double>;

void mergeSorted(std::vector<Interval>& intervals) {
  std::sort(intervals.begin(), intervals.end());
  std::vector<Interval> merged;
  for (const Interval& i : intervals) {
    if (!merged.empty() && i.first <= merged.back().second) {
      merged.back().second = std::max(merged.back().second, i.second);
    } else {
      merged.push_back(i);
    }
  }
  intervals = std::move(merged);
}

}  // namespace

void SweepStrip::addCovered(const std::vector<CoveredStretch>& stretches, double pad_m) {
  for (const CoveredStretch& c : stretches) {
    const double a = (c.from_m - start_m).dot(direction), b = (c.to_m - start_m).dot(direction);
    covered_s.emplace_back(std::min(a, b) - pad_m, std::max(a, b) + pad_m);
  }
  mergeSorted(covered_s);
}

std::vector<Interval> SweepStrip::uncovered(double min_gap_m) const {
  std::vector<Interval> out;
  double from = 0.0;
  for (const Interval& c : covered_s) {
    if (c.first - from >= min_gap_m) out.emplace_back(from, std::min(c.first, length_m));
    from = std::max(from, c.second);
    if (from >= length_m) break;
  }
  if (length_m - from >= min_gap_m) out.emplace_back(from, length_m);
  return out;
}

double SweepStrip::uncoveredLength(double min_gap_m) const {
  double total = 0.0;
  for (const Interval& u : uncovered(min_gap_m)) total += u.second - u.first;
  return total;
}

bool SweepStrip::observed(const Eigen::Vector3d& p_m) const {
  const Eigen::Vector3d d = p_m - start_m;
  if (std::abs(d.dot(across)) > half_width_m) return false;
  const double s = d.dot(direction);
  // covered_s is sorted and disjoint: the first interval ending at or after s is the only candidate.
  auto it = std::lower_bound(covered_s.begin(), covered_s.end(), s,
                             [](const Interval& i, double value) { return i.second < value; });
  return it != covered_s.end() && it->first <= s;
}

bool PlantCoverage::observed(const Eigen::Vector3d& p_m) const {
  return std::any_of(strips.begin(), strips.end(), [&](const SweepStrip& s) { return s.observed(p_m); });
}

std::vector<Eigen::Vector3d> PlantCoverage::unobservedPoints(const std::vector<Eigen::Vector3d>& map_points,
                                                             const ScanCoverageConfig& config) const {
  const double h = config.lattice_m;
  auto cell = [h](double v) { return static_cast<int64_t>(std::floor(v / h)); };
  std::unordered_set<int64_t> taken;  // lattice cells already emitted (strips overlap)
  std::vector<Eigen::Vector3d> out;
  for (const SweepStrip& strip : strips) {
    for (const Interval& gap : strip.uncovered(config.min_gap_m)) {
      // The gap's footprint: the stretch of the strip, one lattice step wider on every side so that neighbouring
      // strips' unobserved parts meet.
      const Eigen::Vector3d a = strip.start_m + (gap.first - h) * strip.direction;
      const Eigen::Vector3d b = strip.start_m + (gap.second + h) * strip.direction;
      const Eigen::Vector3d w = (strip.half_width_m + h) * strip.across;
      Eigen::Vector3d lo = a.cwiseMin(b) - w.cwiseAbs(), hi = a.cwiseMax(b) + w.cwiseAbs();
      lo = lo.cwiseMax(region.min_m);
      hi = hi.cwiseMin(region.max_m);
      if ((lo.head<2>().array() > hi.head<2>().array()).any()) continue;
      // Up to just above what the Kinect saw there (it saw the free space above the canopy).
      double top = -std::numeric_limits<double>::infinity();
      for (const Eigen::Vector3d& p : map_points) {
        if (p.x() >= lo.x() && p.x() <= hi.x() && p.y() >= lo.y() && p.y() <= hi.y()) top = std::max(top, p.z());
      }
      if (!std::isfinite(top)) top = region.max_m.z();
      const double z_hi = std::min(top, region.max_m.z()) + config.top_margin_m;
      for (int64_t i = cell(lo.x()); i <= cell(hi.x()) + 1; ++i) {
        for (int64_t j = cell(lo.y()); j <= cell(hi.y()) + 1; ++j) {
          for (int64_t k = cell(region.min_m.z()); k <= cell(z_hi) + 1; ++k) {
            const Eigen::Vector3d p(i * h, j * h, k * h);
            if (p.x() < lo.x() || p.x() > hi.x() || p.y() < lo.y() || p.y() > hi.y()) continue;
            if (p.z() < region.min_m.z() || p.z() > z_hi) continue;
            // In this gap's part of the strip (or just beside it), and seen by no placed line.
            const Eigen::Vector3d d = p - strip.start_m;
            const double s = d.dot(strip.direction);
            if (s < gap.first - h || s > gap.second + h) continue;
            if (std::abs(d.dot(strip.across)) > strip.half_width_m + h) continue;
            if (observed(p) || !taken.insert(cellKey(i, j, k)).second) continue;
            out.push_back(p);
          }
        }
      }
    }
  }
  return out;
}

ObservedSpace::Key ObservedSpace::keyOf(const Eigen::Vector3d& p) const {
  return cellKey((p / cell_m_).array().floor().cast<int>().matrix());
}

Eigen::Vector3d ObservedSpace::centreOf(Key key) const {
  return (cellOfKey(key).cast<double>().array() + 0.5).matrix() * cell_m_;
}

void ObservedSpace::addRay(const Eigen::Vector3d& origin_m, const Eigen::Vector3d& hit_m) {
  const Eigen::Vector3d d = hit_m - origin_m;
  const double length = d.norm();
  if (!(length > 0.0) || !hit_m.allFinite() || !origin_m.allFinite()) return;
  const Eigen::Vector3d u = d / length;
  // Half-cell steps: a cell the ray only grazes at a corner may be missed, which leaves it unknown (conservative
  // for free space); behind the hit the same steps mark the shadow.
  const double step = 0.5 * cell_m_;
  const Key hit = keyOf(hit_m);
  hit_.insert(hit);
  for (double t = 0.0; t < length; t += step) {
    const Key k = keyOf(origin_m + t * u);
    if (k != hit) free_.insert(k);
  }
  for (double t = length + step; t <= length + max_depth_m_; t += step) {
    const Key k = keyOf(origin_m + t * u);
    if (k != hit) shadow_.insert(k);
  }
}

std::vector<Eigen::Vector3d> ObservedSpace::unknownPoints(const CoverageRegion& region, const KinectSpace* kinect,
                                                          size_t* seen_by_kinect) const {
  std::vector<Eigen::Vector3d> out;
  size_t seen = 0;
  for (const Key k : shadow_) {
    if (free_.count(k) || hit_.count(k)) continue;
    const Eigen::Vector3d c = centreOf(k);
    if ((c.array() < region.min_m.array()).any() || (c.array() > region.max_m.array()).any()) continue;
    if (kinect && kinect->seenFree(c)) {
      ++seen;
      continue;
    }
    out.push_back(c);
  }
  // Hash order is not an order: sorted, so that the same scans give the same obstacles in the same order.
  std::sort(out.begin(), out.end(), [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  });
  if (seen_by_kinect) *seen_by_kinect = seen;
  return out;
}

std::vector<Eigen::Vector3d> fuseScansIntoMap(const std::vector<Eigen::Vector3d>& map_points,
                                              const std::vector<std::vector<Eigen::Vector3f>>& scans,
                                              const std::vector<PlantCoverage>& coverage, double radius_m) {
  std::vector<Eigen::Vector3d> scanned;
  for (const auto& scan : scans) {
    for (const Eigen::Vector3f& p : scan) scanned.push_back(p.cast<double>());
  }
  const PointGrid grid(scanned, radius_m);
  std::vector<Eigen::Vector3d> fused;
  fused.reserve(map_points.size() + scanned.size());
  for (const Eigen::Vector3d& p : map_points) {
    const bool seen =
        std::any_of(coverage.begin(), coverage.end(), [&](const PlantCoverage& c) { return c.observed(p); });
    if (!(seen && grid.anyWithin(p, radius_m))) fused.push_back(p);
  }
  fused.insert(fused.end(), scanned.begin(), scanned.end());
  return fused;
}

}  // namespace leaf_probe
