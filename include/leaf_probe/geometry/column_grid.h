// Points in cubic cells, held column by column for neighbour queries: the (x, y) columns over the points' box form
// a dense table, and each column's points follow in z-cell order with their coordinates copied in that order, so a
// query over a block of cells reads each row of columns as one contiguous range and skips the points of other z
// cells (no binary search per cell, no hashing). The grid of the segmenter's radius queries and of the neighbour
// lists (docs/architecture.md, "spatial indexes").
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace leaf_probe {

class ColumnGrid {
 public:
  ColumnGrid() = default;
  /// points[k] is reported to queries as ids[k] (ids empty: as k). The points must be finite. Where the box would
  /// need more than 4 columns per point (plus 2^20), as a sparse cloud over a whole chamber would, the cells grow
  /// (doubling) until it does not: queries stay exact, with more candidates each.
  ColumnGrid(const std::vector<Eigen::Vector3f>& points, const std::vector<int>& ids, float cell_m);

  /// The side of the cells (cell_m, or larger where the box was too sparse).
  float cell() const { return cell_; }
  size_t size() const { return xyz_.size(); }
  bool empty() const { return xyz_.empty(); }
  /// The points in the grid's order (column by column, z cells ascending): slot s's id and position.
  int id(size_t s) const { return ids_[s]; }
  const Eigen::Vector3f& position(size_t s) const { return xyz_[s]; }
  /// The cell coordinate of v along any axis.
  int cellOf(float v) const { return static_cast<int>(std::floor(v / cell_)); }

  /// Calls fn(id, squared distance) for every point within radius_m of q.
  template <typename Fn>
  void forEachWithin(const Eigen::Vector3f& q, double radius_m, Fn fn) const {
    const Eigen::Vector3f r = Eigen::Vector3f::Constant(static_cast<float>(radius_m));
    const float r2 = static_cast<float>(radius_m * radius_m);
    forEachInBlock(cellsOf(q - r), cellsOf(q + r), q, [&](int id, float d2) {
      if (d2 <= r2) fn(id, d2);
    });
  }
  /// Calls fn(id, squared distance) for every point whose cell is within `reach` cells of q's along each axis.
  template <typename Fn>
  void forEachNear(const Eigen::Vector3f& q, int reach, Fn fn) const {
    const Eigen::Array3i c = cellsOf(q);
    forEachInBlock(c - reach, c + reach, q, fn);
  }

 private:
  Eigen::Array3i cellsOf(const Eigen::Vector3f& p) const { return {cellOf(p.x()), cellOf(p.y()), cellOf(p.z())}; }
  /// fn(id, squared distance to q) for the points of the cells lo..hi (inclusive).
  template <typename Fn>
  void forEachInBlock(const Eigen::Array3i& lo, const Eigen::Array3i& hi, const Eigen::Vector3f& q, Fn fn) const {
    if (xyz_.empty()) return;
    const int x0 = std::max(lo.x(), x0_) - x0_, x1 = std::min(hi.x(), x0_ + nx_ - 1) - x0_;
    const int y0 = std::max(lo.y(), y0_) - y0_, y1 = std::min(hi.y(), y0_ + ny_ - 1) - y0_;
    if (x1 < x0 || y1 < y0) return;
    for (int y = y0; y <= y1; ++y) {
      // Columns x0..x1 of row y are adjacent in the sorted arrays.
      const size_t row = static_cast<size_t>(y) * static_cast<size_t>(nx_);
      const int end = column_start_[row + static_cast<size_t>(x1) + 1];
      for (int s = column_start_[row + static_cast<size_t>(x0)]; s < end; ++s) {
        const int z = z_cell_[static_cast<size_t>(s)];
        if (z < lo.z() || z > hi.z()) continue;
        fn(ids_[static_cast<size_t>(s)], (xyz_[static_cast<size_t>(s)] - q).squaredNorm());
      }
    }
  }

  float cell_ = 1.0f;
  int x0_ = 0, y0_ = 0, nx_ = 0, ny_ = 0;
  std::vector<int> column_start_;  ///< per column (y, x order), its first slot; one past the end last
  std::vector<int> ids_;           ///< per slot
  std::vector<Eigen::Vector3f> xyz_;
  std::vector<int> z_cell_;
};

}  // namespace leaf_probe
