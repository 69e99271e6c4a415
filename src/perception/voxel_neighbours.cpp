#include "leaf_probe/perception/voxel_neighbours.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <utility>

#include "leaf_probe/common/format.h"
#include "leaf_probe/common/parallel.h"
#include "leaf_probe/geometry/column_grid.h"

namespace leaf_probe {

namespace {

constexpr int kReachSteps[] = {1, 2, 3, 4, 6, 8, 12, 16};
constexpr size_t kBlock = 2048;
constexpr int kMaxAdjacencyReach = 2;

}  // namespace

pcl::PointCloud<pcl::PointXYZ>::Ptr voxelGridFast(const pcl::PointCloud<pcl::PointXYZ>& cloud, double voxel_size_m) {
  auto out = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  // Same float arithmetic as pcl::VoxelGrid, so points fall into the same voxels.
  const float inverse = 1.0f / static_cast<float>(voxel_size_m);
  std::vector<int> finite;
  finite.reserve(cloud.size());
  Eigen::Array3i lo = Eigen::Array3i::Constant(std::numeric_limits<int>::max());
  Eigen::Array3i hi = Eigen::Array3i::Constant(std::numeric_limits<int>::min());
  std::vector<Eigen::Array3i> cells(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    cells[i] = Eigen::Array3i(static_cast<int>(std::floor(p.x * inverse)), static_cast<int>(std::floor(p.y * inverse)),
                              static_cast<int>(std::floor(p.z * inverse)));
    lo = lo.min(cells[i]);
    hi = hi.max(cells[i]);
    finite.push_back(static_cast<int>(i));
  }
  if (finite.empty()) return out;
  // Bucket sort by (z, y) rows, then sort each short row by x: PCL's order (z slowest, x fastest).
  const long long ny = hi.y() - lo.y() + 1;
  const long long rows = (static_cast<long long>(hi.z()) - lo.z() + 1) * ny;
  std::vector<int> order(finite.size());
  if (rows <= static_cast<long long>(8 * finite.size() + 1024)) {
    std::vector<int> start(static_cast<size_t>(rows) + 1, 0);
    auto row = [&](int i) { return static_cast<size_t>((cells[i].z() - lo.z()) * ny + (cells[i].y() - lo.y())); };
    for (int i : finite) ++start[row(i) + 1];
    for (size_t r = 0; r < static_cast<size_t>(rows); ++r) start[r + 1] += start[r];
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int i : finite) order[fill[row(i)]++] = i;
    for (size_t r = 0; r < static_cast<size_t>(rows); ++r) {
      std::sort(order.begin() + start[r], order.begin() + start[r + 1],
                [&](int a, int b) { return cells[a].x() < cells[b].x(); });
    }
  } else {
    // Sparse over a huge box: fall back to a comparison sort.
    order = finite;
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      const auto& ca = cells[a];
      const auto& cb = cells[b];
      return ca.z() != cb.z() ? ca.z() < cb.z() : (ca.y() != cb.y() ? ca.y() < cb.y() : ca.x() < cb.x());
    });
  }
  out->reserve(order.size() / 2 + 1);
  for (size_t k = 0; k < order.size();) {
    const Eigen::Array3i& cell = cells[order[k]];
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    size_t count = 0;
    for (; k < order.size() && (cells[order[k]] == cell).all(); ++k, ++count) sum += cloud[order[k]].getVector3fMap();
    sum /= static_cast<float>(count);
    out->push_back(pcl::PointXYZ(sum.x(), sum.y(), sum.z()));
  }
  out->width = static_cast<uint32_t>(out->size());
  out->height = 1;
  out->is_dense = true;
  return out;
}

Result<pcl::PointCloud<pcl::PointXYZ>::Ptr> voxelGridSafe(const pcl::PointCloud<pcl::PointXYZ>& cloud,
                                                          double voxel_size_m) {
  if (!(voxel_size_m > 0.0) || !std::isfinite(voxel_size_m)) return Error{"voxel size must be positive"};
  // floor(p / size) is cast to int: keep it well inside the range (2^30 voxels from the origin).
  const double max_coordinate = static_cast<double>(1 << 30) * voxel_size_m;
  for (const auto& p : cloud) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;  // skipped by the grid
    const double far = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)});
    if (far > max_coordinate) {
      return Error{"a point lies " + formatShort(far) + " m from the origin, too far for a " +
                   formatShort(voxel_size_m) + " m voxel grid (crop first)"};
    }
  }
  return voxelGridFast(cloud, voxel_size_m);
}

NeighbourLists computeNeighbourLists(const pcl::PointCloud<pcl::PointXYZ>& cloud, double cell_size_m, int k,
                                     int threads, bool exact) {
  NeighbourLists lists;
  lists.k = std::max(1, k);
  const size_t n = cloud.size();
  lists.indices.assign(n * lists.k, -1);
  lists.sqr_distances_m2.assign(n * lists.k, 0.0f);
  lists.counts.assign(n, 0);
  if (n == 0) return lists;
  std::vector<Eigen::Vector3f> points(n);
  for (size_t i = 0; i < n; ++i) points[i] = cloud[i].getVector3fMap();
  const ColumnGrid grid(points, {}, static_cast<float>(cell_size_m));

  // k points of a surface sampled on the voxel lattice lie within about sqrt(k / pi) cells.
  const int first_reach = exact ? std::max(2, static_cast<int>(std::ceil(std::sqrt(lists.k / M_PI)))) : 1;
  const size_t width = static_cast<size_t>(lists.k);
  // Query j of the grid's order: its neighbours sit nearby in the grid's arrays, so consecutive queries touch
  // nearby memory.
  auto query = [&](size_t j) {
    const size_t i = static_cast<size_t>(grid.id(j));
    const Eigen::Vector3f qp = grid.position(j);
    int* row = lists.indices.data() + i * width;
    float* sqr = lists.sqr_distances_m2.data() + i * width;
    for (const int reach : kReachSteps) {
      if (reach < first_reach && reach != kReachSteps[std::size(kReachSteps) - 1]) continue;
      // The width best so far, sorted by (distance, index), kept by insertion: cheaper than sorting all candidates.
      size_t count = 0;
      auto offer = [&](int index, float d) {
        if (count == width && !(d < sqr[width - 1] || (d == sqr[width - 1] && index < row[width - 1]))) return;
        size_t at = count < width ? count++ : width - 1;
        while (at > 0 && (d < sqr[at - 1] || (d == sqr[at - 1] && index < row[at - 1]))) {
          sqr[at] = sqr[at - 1];
          row[at] = row[at - 1];
          --at;
        }
        sqr[at] = d;
        row[at] = index;
      };
      grid.forEachNear(qp, reach, offer);
      // A point outside the visited cube is farther than reach cells along some axis, so the list is exact
      // when the width-th distance does not exceed that.
      const float bound = static_cast<float>(reach) * grid.cell();
      const bool complete = count == width && (!exact || sqr[width - 1] <= bound * bound);
      // Adjacency mode widens once (5 x 5 x 5 voxels) for sparse spots and then keeps what it found.
      const bool last = reach == kReachSteps[std::size(kReachSteps) - 1] || (!exact && reach >= kMaxAdjacencyReach);
      if (complete || last) {
        lists.counts[i] = static_cast<int>(count);
        return;
      }
    }
  };

  const size_t blocks = (n + kBlock - 1) / kBlock;
  parallelFor(blocks, threads, [&](size_t b) {
    // Queries in column order keep the visited columns in cache.
    for (size_t j = b * kBlock; j < std::min(n, (b + 1) * kBlock); ++j) query(j);
  });
  return lists;
}

}  // namespace leaf_probe
