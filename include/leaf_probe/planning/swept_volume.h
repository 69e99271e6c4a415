// Swept volume of a straight joint-space edge in the workspace grid, and the online edge check against occupancy.
//
// Paper ("Mapping Workspace to Roadmap"): voxelise the two end configurations, then the halfway configuration, and
// keep bisecting while new cells appear. Bisection alone can miss thin slivers between two samples, so a guard
// makes it conservative: the edge is first split into M equal segments such that no point of any box can travel
// more than `max_sample_motion_m` (an arc-length bound, MotionBound) between neighbouring samples, and every box is
// voxelised inflated by half of its own per-segment motion bound. Any intermediate box position then lies inside
// the union of the inflated boxes of the two neighbouring samples.
#pragma once

#include <cstdint>
#include <vector>

#include "leaf_probe/common/types.h"
#include "leaf_probe/planning/arm_model.h"
#include "leaf_probe/planning/grid.h"
#include "leaf_probe/planning/occupancy_grid.h"

namespace leaf_probe {

struct SweptVolumeConfig {
  double max_sample_motion_m = 0.03;  ///< guard: motion bound of any box point between neighbouring samples
  int max_extra_bisections = 0;       ///< paper's bisection depth below the guard's segments (while cells appear)
  /// Self-collision sampling along edges: finer than the voxel guard because links at rest may be a few mm apart
  /// and the test grows boxes by half this motion; a self test costs far less than a voxelisation.
  double self_collision_motion_m = 0.01;
};

/// Per-thread scratch memory for swept-volume computations.
struct SweptScratch {
  std::vector<uint32_t> stamp;
  uint32_t epoch = 0;
  std::vector<Obb> boxes;
};

class SweptVolume {
 public:
  SweptVolume(const ArmModel& arm, const GridGeometry& grid, const SweptVolumeConfig& config);

  /// Number of equal segments the guard requires for the edge a -> b (>= 1).
  int numSegments(const JointVector& a, const JointVector& b) const;
  /// Per-box inflation for segments of joint change `dq_segment`.
  void inflation(const JointVector& dq_segment, std::vector<double>& out) const;

  /// Cells of the edge's conservative swept volume (sorted ascending). With `check_self`, returns false as soon as
  /// a sample is in self-collision (then `cells` is unspecified).
  bool edgeCells(const JointVector& a, const JointVector& b, bool check_self, SweptScratch& scratch,
                 std::vector<uint32_t>& cells) const;
  /// Cells of the boxes of one configuration (no inflation), sorted ascending.
  void configCells(const JointVector& q, SweptScratch& scratch, std::vector<uint32_t>& cells) const;

  const ArmModel& arm() const { return *arm_; }
  const GridGeometry& grid() const { return grid_; }
  const MotionBound& motionBound() const { return bound_; }
  const SweptVolumeConfig& config() const { return config_; }

 private:
  /// Adds the cells of q's boxes grown by `inflation`; false (nothing added) if `check_self` and the grown boxes
  /// are in self-collision.
  bool addConfig(const JointVector& q, const JointVector& dq_segment, const std::vector<double>& inflation,
                 bool check_self, SweptScratch& scratch, std::vector<uint32_t>& cells, size_t* added = nullptr) const;

  const ArmModel* arm_;
  GridGeometry grid_;
  SweptVolumeConfig config_;
  MotionBound bound_;
};

/// An inclusive box of grid cells (i, j, k ranges, clamped to the grid; empty when lo > hi on some axis).
struct CellRange {
  int lo[3] = {0, 0, 0};
  int hi[3] = {-1, -1, -1};
  bool empty() const { return lo[0] > hi[0] || lo[1] > hi[1] || lo[2] > hi[2]; }
};

/// Online collision test of configurations and straight edges against an occupancy grid, with the same
/// conservative sampling as SweptVolume: occupancy and self-collision are tested on boxes grown by half their
/// motion bound between samples, so nothing that happens between two samples is missed.
class EdgeChecker {
 public:
  enum class Verdict { kFree, kOccupied, kSelfCollision };

  EdgeChecker(const ArmModel& arm, const SweptVolumeConfig& config);

  /// True if no box of q touches an occupied cell (self-collision is not tested here).
  bool configFree(const JointVector& q, const OccupancyGrid& grid, std::vector<Obb>& scratch) const;
  /// Checks the edge a -> b at every guard sample, coarse to fine: grown boxes against occupancy (spans of
  /// samples far from every occupied cell are cleared at once per box), then against each other and the fixed
  /// chamber parts.
  /// `max_sample_motion_m` > 0 overrides the configured guard (finer steps grow the boxes less: a refinement
  /// that stays conservative).
  /// The middle sample of every span not cleared is tested at once at its per-sample growth, so an edge through an
  /// obstacle ends at the first such sample found occupied (same verdict as without; setEarlyExit(false) = the
  /// previous order, which reached single samples only at the deepest level: reference for bench_planner).
  Verdict checkEdge(const JointVector& a, const JointVector& b, const OccupancyGrid& grid, std::vector<Obb>& scratch,
                    double max_sample_motion_m = 0.0) const;
  void setEarlyExit(bool on) { early_exit_ = on; }
  /// Each exact box test first looks at the box's world-axis cell range (a superset of its cells) and sets up the
  /// rasteriser only when that range holds an occupied cell; same verdicts. false = the previous test (reference
  /// for bench_planner --compare).
  void setRangeFirst(bool on) { range_first_ = on; }
  /// Replaces the motion bound (reference for bench_planner --compare: the previous chain bound).
  void setMotionBound(const MotionBound& bound) { bound_ = bound; }
  /// The same verdict from testing every guard sample in coarse-to-fine order, without the hierarchy over spans of
  /// samples that checkEdge() uses (reference for tests and the benchmark).
  Verdict checkEdgeEverySample(const JointVector& a, const JointVector& b, const OccupancyGrid& grid,
                               std::vector<Obb>& scratch, double max_sample_motion_m = 0.0) const;
  /// Per box, a world-axis cell range that contains every cell checkEdge(a, b) can look at, for the configured
  /// guard and any finer one (the refinement): the occupancy part of a verdict depends only on these cells, so a
  /// verdict stays valid while none of them changes (the planner's segment cache keys its invalidation on them).
  void regionOfEdge(const JointVector& a, const JointVector& b, std::vector<Obb>& scratch, std::vector<CellRange>& out,
                    const GridGeometry& grid) const;
  const SweptVolumeConfig& config() const { return config_; }
  const MotionBound& motionBound() const { return bound_; }

 private:
  bool boxesFree(const std::vector<Obb>& boxes, const std::vector<double>& inflation, const OccupancyGrid& grid) const;

  const ArmModel* arm_;
  SweptVolumeConfig config_;
  MotionBound bound_;
  bool early_exit_ = true;
  bool range_first_ = true;
};

/// Sample parameters 0..M in coarse-to-fine order (0, M, M/2, M/4, 3M/4, ...), so collisions show up early.
std::vector<int> coarseToFineOrder(int segments);

}  // namespace leaf_probe
