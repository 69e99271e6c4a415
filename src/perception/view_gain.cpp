#include "leaf_probe/perception/view_gain.h"

#include <cmath>

#include "leaf_probe/geometry/cell_key.h"

namespace leaf_probe {

ViewGainModel::ViewGainModel(double voxel_m, double explain_radius_m, ProfilometerFan fan)
    : voxel_m_(voxel_m), explain_radius_m_(explain_radius_m), fan_(fan) {}

Eigen::Vector3i ViewGainModel::cellOf(const Eigen::Vector3d& p) const {
  return (p / voxel_m_).array().floor().cast<int>();
}

ViewGainModel::Key ViewGainModel::keyOf(const Eigen::Vector3i& c) { return cellKey(c); }

void ViewGainModel::addOccupied(const std::vector<Eigen::Vector3d>& points) {
  for (const Eigen::Vector3d& p : points) {
    if (p.allFinite()) occupied_.insert(keyOf(cellOf(p)));
  }
}

void ViewGainModel::addTargets(const std::vector<Eigen::Vector3d>& map_points, const Eigen::Vector3d& region_min,
                               const Eigen::Vector3d& region_max) {
  for (const Eigen::Vector3d& p : map_points) {
    if (!p.allFinite() || (p.array() < region_min.array()).any() || (p.array() > region_max.array()).any()) continue;
    const Key k = keyOf(cellOf(p));
    occupied_.insert(k);
    targets_[k].push_back(p);
  }
}

void ViewGainModel::markSeen(const std::vector<Eigen::Vector3d>& scan_points) {
  const int reach = static_cast<int>(std::ceil(explain_radius_m_ / voxel_m_));
  const double r2 = explain_radius_m_ * explain_radius_m_;
  for (const Eigen::Vector3d& p : scan_points) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3i c = cellOf(p);
    occupied_.insert(keyOf(c));
    if (targets_.empty()) continue;
    for (int dx = -reach; dx <= reach; ++dx) {
      for (int dy = -reach; dy <= reach; ++dy) {
        for (int dz = -reach; dz <= reach; ++dz) {
          auto it = targets_.find(keyOf(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == targets_.end()) continue;
          std::vector<Eigen::Vector3d>& pts = it->second;
          for (size_t i = 0; i < pts.size();) {
            if ((pts[i] - p).squaredNorm() <= r2) {
              pts[i] = pts.back();
              pts.pop_back();
            } else {
              ++i;
            }
          }
          if (pts.empty()) targets_.erase(it);
        }
      }
    }
  }
}

void ViewGainModel::setUnknown(const std::vector<Eigen::Vector3d>& points) {
  unknown_.clear();
  for (const Eigen::Vector3d& p : points) unknown_.insert(keyOf(cellOf(p)));
}

size_t ViewGainModel::predictedTargets(const CandidateSweep& sweep, double line_step_m, int rays_per_line) const {
  if ((targets_.empty() && unknown_.empty()) || !(line_step_m > 0.0) || rays_per_line < 1) return 0;
  std::unordered_set<Key> hit;
  const Eigen::Vector3d direction = sweep.direction.normalized();
  const Eigen::Matrix3d& R = sweep.T_base_scanner.linear();
  const double step = 0.5 * voxel_m_;  // along each ray: half a voxel, so no voxel is stepped over
  const double spread = (fan_.far_width_m - fan_.near_width_m) / (fan_.max_range_m - fan_.min_range_m);
  const int lines = static_cast<int>(std::floor(sweep.length_m / line_step_m)) + 1;
  for (int l = 0; l < lines; ++l) {
    const Eigen::Vector3d origin = sweep.T_base_scanner.translation() + direction * (l * line_step_m);
    for (int r = 0; r < rays_per_line; ++r) {
      // Across the line: -0.5..0.5 of its width, which grows linearly with the depth.
      const double u = rays_per_line == 1 ? 0.0 : (static_cast<double>(r) / (rays_per_line - 1) - 0.5);
      for (double d = step; d <= fan_.max_range_m; d += step) {
        const double width = fan_.near_width_m + (d - fan_.min_range_m) * spread;
        const Eigen::Vector3d p = origin + R * Eigen::Vector3d(u * std::max(width, 0.0), 0.0, d);
        const Key k = keyOf(cellOf(p));
        if (occupied_.count(k)) {
          // The first thing on the ray stops it; seen only inside the depth window.
          if (d >= fan_.min_range_m && targets_.count(k)) hit.insert(k);
          break;
        }
        // Unknown space reached: seen (what is there stops the ray; if nothing is, what lies behind is not counted).
        if (unknown_.count(k)) {
          if (d >= fan_.min_range_m) hit.insert(k);
          break;
        }
      }
    }
  }
  return hit.size();
}

}  // namespace leaf_probe
