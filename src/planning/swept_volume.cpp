#include "leaf_probe/planning/swept_volume.h"

#include <algorithm>
#include <cmath>

#include "leaf_probe/planning/obb_voxelizer.h"

namespace leaf_probe {

namespace {
// Refuses absurd sample counts (e.g. a NaN or huge joint jump slipped through) instead of looping for ever.
constexpr int kMaxSegments = 1 << 16;

int guardSegments(const MotionBound& bound, const JointVector& a, const JointVector& b, double max_motion_m) {
  const double motion = bound.maxMotion(b - a);
  if (!std::isfinite(motion)) return kMaxSegments;
  return std::clamp(static_cast<int>(std::ceil(motion / max_motion_m)), 1, kMaxSegments);
}

JointVector lerp(const JointVector& a, const JointVector& b, double t) { return a + t * (b - a); }

void growBoxes(std::vector<Obb>& boxes, const std::vector<double>& inflation) {
  if (inflation.empty()) return;
  for (size_t b = 0; b < boxes.size(); ++b) boxes[b].half_extents_m.array() += inflation[b];
}
}  // namespace

std::vector<int> coarseToFineOrder(int segments) {
  std::vector<int> order;
  order.reserve(static_cast<size_t>(segments) + 1);
  order.push_back(0);
  order.push_back(segments);
  std::vector<char> seen(static_cast<size_t>(segments) + 1, 0);
  seen[0] = seen[static_cast<size_t>(segments)] = 1;
  int step = 1;
  while (step * 2 <= segments) step *= 2;
  for (; step >= 1; step /= 2) {
    for (int i = step; i < segments; i += step) {
      if (!seen[static_cast<size_t>(i)]) {
        seen[static_cast<size_t>(i)] = 1;
        order.push_back(i);
      }
    }
  }
  return order;
}

SweptVolume::SweptVolume(const ArmModel& arm, const GridGeometry& grid, const SweptVolumeConfig& config)
    : arm_(&arm), grid_(grid), config_(config), bound_(arm) {}

int SweptVolume::numSegments(const JointVector& a, const JointVector& b) const {
  return guardSegments(bound_, a, b, config_.max_sample_motion_m);
}

void SweptVolume::inflation(const JointVector& dq_segment, std::vector<double>& out) const {
  out.resize(bound_.numBoxes());
  for (size_t i = 0; i < out.size(); ++i) out[i] = 0.5 * bound_.boxMotion(i, dq_segment);
}

bool SweptVolume::addConfig(const JointVector& q, const JointVector& dq_segment, const std::vector<double>& inflation,
                            bool check_self, SweptScratch& scratch, std::vector<uint32_t>& cells, size_t* added) const {
  if (check_self && arm_->inSelfCollisionNear(q, dq_segment, bound_, scratch.boxes)) return false;
  arm_->boxesInBase(q, scratch.boxes);
  growBoxes(scratch.boxes, inflation);
  const size_t before = cells.size();
  for (const Obb& box : scratch.boxes) {
    ObbRowRasterizer raster(box, grid_);
    raster.forEachRow([&](int j, int k, int i0, int i1) {
      const uint32_t base = grid_.index(0, j, k);
      for (int i = i0; i <= i1; ++i) {
        const uint32_t c = base + static_cast<uint32_t>(i);
        if (scratch.stamp[c] != scratch.epoch) {
          scratch.stamp[c] = scratch.epoch;
          cells.push_back(c);
        }
      }
      return true;
    });
  }
  if (added) *added = cells.size() - before;
  return true;
}

static void beginEpoch(SweptScratch& scratch, uint32_t num_cells) {
  if (scratch.stamp.size() != num_cells) {
    scratch.stamp.assign(num_cells, 0);
    scratch.epoch = 0;
  }
  if (++scratch.epoch == 0) {
    std::fill(scratch.stamp.begin(), scratch.stamp.end(), 0);
    scratch.epoch = 1;
  }
}

void SweptVolume::configCells(const JointVector& q, SweptScratch& scratch, std::vector<uint32_t>& cells) const {
  beginEpoch(scratch, grid_.numCells());
  cells.clear();
  addConfig(q, JointVector::Zero(), {}, false, scratch, cells);
  std::sort(cells.begin(), cells.end());
}

bool SweptVolume::edgeCells(const JointVector& a, const JointVector& b, bool check_self, SweptScratch& scratch,
                            std::vector<uint32_t>& cells) const {
  beginEpoch(scratch, grid_.numCells());
  cells.clear();
  const int m = numSegments(a, b);
  std::vector<double> infl;
  const JointVector dq = (b - a) / m;
  inflation(dq, infl);
  if (check_self && !arm_->edgeSelfCollisionFree(a, b, guardSegments(bound_, a, b, config_.self_collision_motion_m),
                                                 bound_, scratch.boxes)) {
    return false;
  }
  // Guard samples.
  for (int i = 0; i <= m; ++i) addConfig(lerp(a, b, static_cast<double>(i) / m), dq, infl, false, scratch, cells);
  // Paper's bisection inside each guard segment while the halfway sample still adds cells.
  struct Span {
    double t0, t1;
    int depth;
  };
  std::vector<Span> stack;
  for (int i = 0; i < m; ++i) stack.push_back({static_cast<double>(i) / m, static_cast<double>(i + 1) / m, 1});
  while (!stack.empty()) {
    const Span s = stack.back();
    stack.pop_back();
    if (s.depth > config_.max_extra_bisections) continue;
    const double tm = 0.5 * (s.t0 + s.t1);
    size_t added = 0;
    addConfig(lerp(a, b, tm), dq, infl, false, scratch, cells, &added);
    if (added > 0) {
      stack.push_back({s.t0, tm, s.depth + 1});
      stack.push_back({tm, s.t1, s.depth + 1});
    }
  }
  std::sort(cells.begin(), cells.end());
  return true;
}

EdgeChecker::EdgeChecker(const ArmModel& arm, const SweptVolumeConfig& config)
    : arm_(&arm), config_(config), bound_(arm) {}

namespace {
/// The world-axis cell range of `box` grown by `grow_m` (conservative: it contains every cell the grown box
/// touches). False if the box is not finite; `out` is empty when the box lies wholly outside the grid.
bool aabbCells(const Obb& box, double grow_m, const GridGeometry& g, CellRange& out) {
  constexpr double kToleranceCells = 1e-6;  // wider than the rasteriser's: a superset of the cells it visits
  const Eigen::Vector3d extent = box.axes.cwiseAbs() * (box.half_extents_m.array() + grow_m).matrix();
  const Eigen::Vector3d lo = (box.center - extent - g.origin()) / g.cellSize();
  const Eigen::Vector3d hi = (box.center + extent - g.origin()) / g.cellSize();
  if (!lo.allFinite() || !hi.allFinite()) return false;
  const Eigen::Vector3i& d = g.dims();
  for (int axis = 0; axis < 3; ++axis) {  // clamped before the cast (far boxes stay empty, never overflow)
    const double n = d[axis];
    out.lo[axis] = std::max(0, static_cast<int>(std::floor(std::clamp(lo[axis] - kToleranceCells, -1.0, n))));
    out.hi[axis] = std::min(d[axis] - 1, static_cast<int>(std::floor(std::clamp(hi[axis] + kToleranceCells, -1.0, n))));
  }
  return true;
}

/// True if no occupied cell lies in the world-axis cell range of `box` grown by `grow_m`; boxes wholly outside the
/// grid are free (not represented).
bool aabbFree(const Obb& box, double grow_m, const OccupancyGrid& grid) {
  CellRange r;
  if (!aabbCells(box, grow_m, grid.geometry(), r)) return false;
  if (r.empty()) return true;
  return grid.countInRange(r.lo[0], r.lo[1], r.lo[2], r.hi[0], r.hi[1], r.hi[2]) == 0;
}
}  // namespace

namespace {
/// True if no cell the box (grown by `inflation_m`) touches is occupied.
bool boxFree(const Obb& box, const OccupancyGrid& grid, bool range_first, double inflation_m = 0.0) {
  // The world-axis range first: a superset of the rasteriser's cells, so the same verdict when it is empty, without
  // setting up the rasteriser's thirteen axes (most exact tests end here).
  if (range_first && aabbFree(box, std::max(0.0, inflation_m), grid)) return true;
  ObbRowRasterizer raster(box, grid.geometry(), inflation_m);
  if (raster.outsideGrid()) return true;
  int i0, j0, k0, i1, j1, k1;
  raster.cellRange(i0, j0, k0, i1, j1, k1);
  if (grid.countInRange(i0, j0, k0, i1, j1, k1) == 0) return true;  // nothing occupied near this box
  return raster.forEachRow([&](int j, int k, int ri0, int ri1) { return grid.countInRow(ri0, ri1, j, k) == 0; });
}
}  // namespace

bool EdgeChecker::boxesFree(const std::vector<Obb>& boxes, const std::vector<double>& inflation,
                            const OccupancyGrid& grid) const {
  for (size_t b = 0; b < boxes.size(); ++b) {
    if (!boxFree(boxes[b], grid, range_first_, inflation.empty() ? 0.0 : inflation[b])) return false;
  }
  return true;
}

bool EdgeChecker::configFree(const JointVector& q, const OccupancyGrid& grid, std::vector<Obb>& scratch) const {
  if (grid.numOccupied() == 0) return true;
  arm_->boxesInBase(q, scratch);
  return boxesFree(scratch, {}, grid);
}

void EdgeChecker::regionOfEdge(const JointVector& a, const JointVector& b, std::vector<Obb>& scratch,
                               std::vector<CellRange>& out, const GridGeometry& grid) const {
  // checkEdge looks only at cells of boxes at guard samples s/M grown by at most (|s - c| + sqrt(3)/2) segments of
  // motion around the middle sample c = floor(M/2); every such box lies in the box at t = 1/2 grown by half the
  // edge's motion plus (1/2 + 1/2 + sqrt(3)/2) < 2 segments. A finer guard (more segments) only shrinks that.
  const int m = guardSegments(bound_, a, b, config_.max_sample_motion_m);
  const JointVector dq = b - a;
  arm_->boxesInBase(lerp(a, b, 0.5), scratch);
  out.resize(scratch.size());
  for (size_t i = 0; i < scratch.size(); ++i) {
    const double motion = bound_.boxMotion(i, dq);
    if (!aabbCells(scratch[i], 0.5 * motion + 2.0 * motion / m, grid, out[i])) {
      out[i].lo[0] = out[i].lo[1] = out[i].lo[2] = 0;  // not finite: the whole grid
      for (int axis = 0; axis < 3; ++axis) out[i].hi[axis] = grid.dims()[axis] - 1;
    }
  }
}

EdgeChecker::Verdict EdgeChecker::checkEdge(const JointVector& a, const JointVector& b, const OccupancyGrid& grid,
                                            std::vector<Obb>& scratch, double max_sample_motion_m) const {
  const int m =
      guardSegments(bound_, a, b, max_sample_motion_m > 0.0 ? max_sample_motion_m : config_.max_sample_motion_m);
  const JointVector dq = (b - a) / m;
  const size_t nb = bound_.numBoxes();
  if (grid.numOccupied() > 0 && nb > 64) return checkEdgeEverySample(a, b, grid, scratch, max_sample_motion_m);
  if (grid.numOccupied() > 0) {
    // The guard samples, tested hierarchically: a span of samples lo..hi is free for a box when the box at the
    // middle sample c, grown to contain every per-sample grown box of the span (its motion over |s - c| segments
    // plus the per-sample growth, which reaches sqrt(3)/2 segments of motion from the box at a corner), has no
    // occupied cell in its world-axis cell range. Spans not cleared are halved, breadth first (coarse to fine);
    // single samples get the exact per-sample test. Boxes far from every obstacle (most of the arm) are cleared
    // for the whole edge at once; the verdict equals testing every sample (checkEdgeEverySample).
    // The middle sample of a span not cleared gets its exact per-sample test at once (the test the single-sample
    // level would make), so an edge through an obstacle stops at the first sample found occupied instead of
    // descending to single samples everywhere first; the children are the span without it.
    constexpr double kCornerReach = 0.8660254037844387;  // sqrt(3) / 2
    struct Span {
      int lo, hi;
      uint64_t boxes;
    };
    // Per-thread buffers: no allocation per edge.
    thread_local std::vector<double> per_segment;
    thread_local std::vector<Span> queue;
    per_segment.resize(nb);
    for (size_t i = 0; i < nb; ++i) per_segment[i] = bound_.boxMotion(i, dq);
    queue.clear();
    queue.push_back({0, m, nb == 64 ? ~0ull : (1ull << nb) - 1});
    for (size_t head = 0; head < queue.size(); ++head) {
      const Span span = queue[head];
      const int c = span.lo + (span.hi - span.lo) / 2;
      arm_->boxesInBase(lerp(a, b, static_cast<double>(c) / m), scratch);
      uint64_t left = span.boxes;
      if (span.lo < span.hi) {
        const double reach = std::max(c - span.lo, span.hi - c) + kCornerReach;
        left = 0;
        for (size_t i = 0; i < nb; ++i) {
          if ((span.boxes >> i & 1) && !aabbFree(scratch[i], per_segment[i] * reach, grid)) left |= 1ull << i;
        }
        if (left == 0) continue;
        if (!early_exit_) {  // the previous order: halves only, single samples at the deepest level
          queue.push_back({span.lo, c, left});
          queue.push_back({c + 1, span.hi, left});
          continue;
        }
      }
      for (size_t i = 0; i < nb; ++i) {
        if (!(left >> i & 1)) continue;
        scratch[i].half_extents_m.array() += 0.5 * per_segment[i];
        if (!boxFree(scratch[i], grid, range_first_)) return Verdict::kOccupied;
      }
      if (span.lo < c) queue.push_back({span.lo, c - 1, left});
      if (c < span.hi) queue.push_back({c + 1, span.hi, left});
    }
  }
  if (!arm_->edgeSelfCollisionFree(a, b, guardSegments(bound_, a, b, config_.self_collision_motion_m), bound_,
                                   scratch)) {
    return Verdict::kSelfCollision;
  }
  return Verdict::kFree;
}

EdgeChecker::Verdict EdgeChecker::checkEdgeEverySample(const JointVector& a, const JointVector& b,
                                                       const OccupancyGrid& grid, std::vector<Obb>& scratch,
                                                       double max_sample_motion_m) const {
  const int m =
      guardSegments(bound_, a, b, max_sample_motion_m > 0.0 ? max_sample_motion_m : config_.max_sample_motion_m);
  const JointVector dq = (b - a) / m;
  std::vector<double> infl(bound_.numBoxes());
  for (size_t i = 0; i < infl.size(); ++i) infl[i] = 0.5 * bound_.boxMotion(i, dq);
  if (grid.numOccupied() > 0) {
    for (int i : coarseToFineOrder(m)) {
      arm_->boxesInBase(lerp(a, b, static_cast<double>(i) / m), scratch);
      growBoxes(scratch, infl);
      if (!boxesFree(scratch, {}, grid)) return Verdict::kOccupied;
    }
  }
  if (!arm_->edgeSelfCollisionFree(a, b, guardSegments(bound_, a, b, config_.self_collision_motion_m), bound_,
                                   scratch)) {
    return Verdict::kSelfCollision;
  }
  return Verdict::kFree;
}

}  // namespace leaf_probe
