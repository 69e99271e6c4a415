#include "leaf_probe/geometry/column_grid.h"

#include <limits>

namespace leaf_probe {

namespace {
constexpr double kColumnsPerPoint = 4.0;
constexpr double kMinColumnBudget = 1 << 20;
}  // namespace

ColumnGrid::ColumnGrid(const std::vector<Eigen::Vector3f>& points, const std::vector<int>& ids, float cell_m)
    : cell_(cell_m) {
  const size_t n = points.size();
  if (n == 0) return;
  Eigen::Array2f lo(std::numeric_limits<float>::max(), std::numeric_limits<float>::max());
  Eigen::Array2f hi(std::numeric_limits<float>::lowest(), std::numeric_limits<float>::lowest());
  for (const Eigen::Vector3f& p : points) {
    lo = lo.min(p.head<2>().array());
    hi = hi.max(p.head<2>().array());
  }
  const double max_columns = kColumnsPerPoint * static_cast<double>(n) + kMinColumnBudget;
  while ((static_cast<double>(hi.x() - lo.x()) / cell_ + 2.0) * (static_cast<double>(hi.y() - lo.y()) / cell_ + 2.0) >
         max_columns) {
    cell_ *= 2.0f;
  }
  std::vector<int> cx(n), cy(n), cz(n);
  int x_lo = std::numeric_limits<int>::max(), y_lo = x_lo;
  int x_hi = std::numeric_limits<int>::min(), y_hi = x_hi;
  for (size_t i = 0; i < n; ++i) {
    cx[i] = cellOf(points[i].x());
    cy[i] = cellOf(points[i].y());
    cz[i] = cellOf(points[i].z());
    x_lo = std::min(x_lo, cx[i]);
    x_hi = std::max(x_hi, cx[i]);
    y_lo = std::min(y_lo, cy[i]);
    y_hi = std::max(y_hi, cy[i]);
  }
  x0_ = x_lo;
  y0_ = y_lo;
  nx_ = x_hi - x_lo + 1;
  ny_ = y_hi - y_lo + 1;
  // Counting sort by column, then each (short) column by z cell.
  const size_t columns = static_cast<size_t>(nx_) * static_cast<size_t>(ny_);
  column_start_.assign(columns + 1, 0);
  std::vector<int> column(n);
  for (size_t i = 0; i < n; ++i) {
    column[i] = (cy[i] - y0_) * nx_ + (cx[i] - x0_);
    ++column_start_[static_cast<size_t>(column[i]) + 1];
  }
  for (size_t c = 0; c < columns; ++c) column_start_[c + 1] += column_start_[c];
  std::vector<int> order(n);
  std::vector<int> fill(column_start_.begin(), column_start_.end() - 1);
  for (size_t i = 0; i < n; ++i)
    order[static_cast<size_t>(fill[static_cast<size_t>(column[i])]++)] = static_cast<int>(i);
  for (size_t c = 0; c < columns; ++c) {
    std::sort(order.begin() + column_start_[c], order.begin() + column_start_[c + 1],
              [&](int a, int b) { return cz[static_cast<size_t>(a)] < cz[static_cast<size_t>(b)]; });
  }
  ids_.resize(n);
  xyz_.resize(n);
  z_cell_.resize(n);
  for (size_t s = 0; s < n; ++s) {
    const size_t i = static_cast<size_t>(order[s]);
    ids_[s] = ids.empty() ? static_cast<int>(i) : ids[i];
    xyz_[s] = points[i];
    z_cell_[s] = cz[i];
  }
}

}  // namespace leaf_probe
