#include "leaf_probe/geometry/point_grid.h"

#include <cmath>

namespace leaf_probe {

PointGrid::PointGrid(const std::vector<Eigen::Vector3d>& points, double bucket_m) : bucket_m_(bucket_m) {
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) continue;
    buckets_[cellKey(cell(p.x()), cell(p.y()), cell(p.z()))].push_back(p);
    ++size_;
  }
}

template <typename Visit>
bool PointGrid::anyInRange(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, Visit visit) const {
  for (int64_t k = cell(lo.z()); k <= cell(hi.z()); ++k) {
    for (int64_t j = cell(lo.y()); j <= cell(hi.y()); ++j) {
      for (int64_t i = cell(lo.x()); i <= cell(hi.x()); ++i) {
        auto it = buckets_.find(cellKey(i, j, k));
        if (it == buckets_.end()) continue;
        for (const Eigen::Vector3d& p : it->second) {
          if (visit(p)) return true;
        }
      }
    }
  }
  return false;
}

std::optional<Eigen::Vector3d> PointGrid::firstInside(const Obb& box) const {
  const Eigen::Vector3d extent = box.axes.cwiseAbs() * box.half_extents_m;
  std::optional<Eigen::Vector3d> found;
  anyInRange(box.center - extent, box.center + extent, [&](const Eigen::Vector3d& p) {
    if (box.contains(p)) found = p;
    return found.has_value();
  });
  return found;
}

bool PointGrid::anyWithin(const Eigen::Vector3d& p, double radius_m) const {
  const double r2 = radius_m * radius_m;
  const Eigen::Vector3d r = Eigen::Vector3d::Constant(radius_m);
  return anyInRange(p - r, p + r, [&](const Eigen::Vector3d& q) { return (q - p).squaredNorm() <= r2; });
}

}  // namespace leaf_probe
