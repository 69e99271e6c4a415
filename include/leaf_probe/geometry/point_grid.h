// Points bucketed in a hash grid, for the two queries the pipeline asks of a point set: is any point inside a box
// (the exact collision test of the validator and the job) and is any point within a radius (fusion).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

#include "leaf_probe/geometry/cell_key.h"
#include "leaf_probe/geometry/obb.h"

namespace leaf_probe {

class PointGrid {
 public:
  /// Non-finite points are left out.
  explicit PointGrid(const std::vector<Eigen::Vector3d>& points, double bucket_m);
  /// True if any point lies inside (or on) the box.
  bool anyInside(const Obb& box) const { return firstInside(box).has_value(); }
  /// A point inside (or on) the box, the first found; nullopt when none is.
  std::optional<Eigen::Vector3d> firstInside(const Obb& box) const;
  /// True if any point lies within radius_m of p.
  bool anyWithin(const Eigen::Vector3d& p, double radius_m) const;
  size_t size() const { return size_; }

 private:
  int64_t cell(double v) const { return static_cast<int64_t>(std::floor(v / bucket_m_)); }
  /// Calls visit(point) for the points of every bucket overlapping [lo, hi] until it returns true.
  template <typename Visit>
  bool anyInRange(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, Visit visit) const;

  double bucket_m_;
  size_t size_ = 0;
  std::unordered_map<int64_t, std::vector<Eigen::Vector3d>> buckets_;
};

}  // namespace leaf_probe
