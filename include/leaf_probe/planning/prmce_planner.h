// Online PRMCE planning (paper, "Online Planning"): occupied cells block the roadmap edges whose swept volume
// touches them until the cells are cleared; a query tries the direct path, else connects start and goal to their
// nearest roadmap nodes with online edge checks, runs A* (Boost Graph) on the unblocked roadmap, and trims the
// path with the paper's shortcut rule. Every segment of a returned path has been checked: roadmap edges through
// blocking, all other segments with EdgeChecker against the occupancy grid and for self-collision.
//
// Not thread-safe: queries and occupancy updates must come from one thread (the node's callback queue).
#pragma once

#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/planning/arm_model.h"
#include "leaf_probe/planning/occupancy_grid.h"
#include "leaf_probe/planning/roadmap.h"
#include "leaf_probe/planning/swept_volume.h"

namespace leaf_probe {

struct PlannerOnlineConfig {
  /// k-NN roadmap nodes the start and the goal get unchecked edges to; A* runs on them and only the connection
  /// edges on its path are checked (lazily; a refused one is removed and the search repeated).
  int connect_neighbours = 20;
  /// Extension beyond the paper, after its shortcut rule: passes of corner cutting (each interior waypoint w is
  /// replaced by points a quarter/half way towards its neighbours when the straight cut between them is free).
  /// 0 = exactly the paper's smoothing.
  int corner_cutting_passes = 1;
  /// Extension: a last shortcut pass over the whole path (retreat waypoints included) that joins each waypoint to
  /// the farthest later one with a free straight segment, so the arm stops at fewer waypoints (the driver executes
  /// waypoint to waypoint, from rest to rest). Off = the paper's and the corner cutting's result as is.
  bool farthest_shortcut = true;
  /// Extension: when the start or the goal cannot be connected, retreat waypoints are tried that lift the tool
  /// point straight up by these heights (joint step from the damped pseudo-inverse of the tool-point Jacobian),
  /// each checked like any other segment. Empty = off.
  std::vector<double> escape_lifts_m{0.05, 0.10, 0.20};
  Eigen::Vector3d tool_point_in_flange_m{0.0866, 0.0268, 0.2485};  ///< the point lifted (probe tip), flange frame
  /// Verdicts of online segment checks (direct paths, connections, shortcuts, cuts, retreats) kept for later
  /// queries while the cells they depend on do not change: a free verdict until a cell in its region
  /// (EdgeChecker::regionOfEdge) becomes occupied, an occupied one until cells are cleared, a self-collision for
  /// ever. At most this many (the cache is emptied when full); 0 = off (every segment is checked each time).
  int segment_cache_entries = 20000;
  /// Reference switch for bench_planner --compare, not a planner.yaml key: false = the edge test's previous order
  /// (EdgeChecker::setEarlyExit), same verdicts.
  bool edge_test_early_exit = true;
  /// Reference switch for bench_planner --compare, not a planner.yaml key: false = exact box tests without the
  /// world-axis range first (EdgeChecker::setRangeFirst), same verdicts.
  bool edge_test_range_first = true;
  /// Reference switch for bench_planner --compare, not a planner.yaml key: false = online checks with the previous
  /// chain motion bound (MotionBound's dh_bound), which grows boxes more and samples edges more finely.
  bool edge_test_dh_bound = true;
  /// Reference switch for bench_planner --compare, not a planner.yaml key: false = boost::astar_search on a
  /// filtered adjacency_list (the previous search); true = the same A* over CSR arrays without per-run set-up.
  bool csr_search = true;
  /// With farthest_shortcut: the farthest-shortcut pass also runs after the paper's rule, before corner cutting,
  /// so corners are cut on the fewest waypoints (fewer checks, shorter paths). false = only the last pass (the
  /// previous order; reference for bench_planner --compare, not a planner.yaml key).
  bool shortcut_before_cutting = true;
  /// With farthest_shortcut: false = the farthest-shortcut pass replaces the paper's shortcut rule (n^i -> n^{i+2})
  /// instead of following it. The paper's rule tests ever longer shortcuts from the same waypoint and so checks
  /// the whole free length again for each waypoint it removes; from the far end, one free check removes them all.
  /// Without farthest_shortcut the paper's rule always runs.
  bool paper_shortcut_rule = false;
};

enum class PlanStatus {
  kSuccess,
  kInvalidInput,      ///< NaN, outside the joint limits
  kStartInCollision,  ///< self-collision or occupied cells at the start
  kGoalInCollision,
  kStartNotConnected,  ///< no collision-free edge from the start to the roadmap
  kGoalNotConnected,
  kNoPath,  ///< the unblocked roadmap does not connect start and goal
  /// The planner could not be asked (its node died or timed out, its answer was malformed, or its occupancy could not
  /// be made the job's). Never returned by PrmcePlanner itself; a job stops on it instead of trying the next target.
  kPlannerUnavailable,
};

const char* toString(PlanStatus status);

/// A path a caller composed from several PRMCE queries when one query found none (ArmMotion), so that the job's log
/// and report can say how the arm went without reading `PlanResult::message`.
enum class PlanDetour {
  kNone,
  kOverTheTop,  ///< the tool lifted straight up, across, and down again
  kViaHome,     ///< to the home pose and on from there
};

struct PlanResult {
  PlanStatus status = PlanStatus::kInvalidInput;
  std::string message;
  std::vector<JointVector> path;  ///< start ... goal (empty unless kSuccess)
  bool direct = false;            ///< the straight joint-space path was free
  PlanDetour detour = PlanDetour::kNone;
  size_t retreat_waypoints = 0;  ///< ends (0-2) connected to the roadmap through a retreat waypoint
  size_t roadmap_waypoints = 0;  ///< path length before smoothing
  size_t edge_checks = 0;        ///< online edge checks performed
  size_t cached_checks = 0;      ///< segment verdicts taken from the segment cache instead (not in edge_checks)
  double connect_ms = 0.0;       ///< direct-path test + connecting start and goal (paper stage 1)
  double search_ms = 0.0;        ///< A* (stage 2)
  double smoothing_ms = 0.0;     ///< shortcut smoothing (stage 3)
  double total_ms = 0.0;
  bool ok() const { return status == PlanStatus::kSuccess; }
};

class PrmcePlanner {
 public:
  /// `roadmap` must be built for `arm` (the caller checked its hash when loading it). The planner keeps a
  /// reference to `arm`.
  PrmcePlanner(const ArmModel& arm, Roadmap roadmap, const PlannerOnlineConfig& config = {});
  ~PrmcePlanner();
  PrmcePlanner(const PrmcePlanner&) = delete;
  PrmcePlanner& operator=(const PrmcePlanner&) = delete;

  /// Adds obstacle points (base_link) to the occupancy grid and blocks the edges of newly occupied cells.
  PointInsertStats addObstaclePoints(const float* xyz, size_t count, size_t stride_floats);
  PointInsertStats addObstaclePoints(const std::vector<Eigen::Vector3d>& points);
  /// Marks cells occupied by index; returns how many became occupied.
  size_t addOccupiedCells(const std::vector<uint32_t>& cells);
  /// Frees cells and unblocks edges no other occupied cell blocks.
  void clearCells(const std::vector<uint32_t>& cells);
  /// Frees every cell and unblocks every edge.
  void clearOccupancy();
  /// Sets the occupancy to exactly the cells of `points` (the same grid, blocked edges and verdicts as
  /// clearOccupancy() + addObstaclePoints(points)), changing only the cells that differ: cells no point falls in
  /// any more are freed first, then the new ones are marked, so the segment cache keeps every verdict whose cells
  /// did not change (a clear + refill keeps only those whose regions hold no occupied cell). The stats count the
  /// points as addObstaclePoints does; `newly_occupied` counts the cells that were free before this call.
  PointInsertStats setObstaclePoints(const std::vector<Eigen::Vector3d>& points);

  PlanResult plan(const JointVector& start, const JointVector& goal);

  const Roadmap& roadmap() const { return roadmap_; }
  const OccupancyGrid& occupancy() const { return occupancy_; }
  const ArmModel& arm() const { return *arm_; }
  const EdgeChecker& checker() const { return checker_; }
  bool edgeBlocked(size_t edge) const { return block_count_[edge] != 0; }
  size_t numBlockedEdges() const { return blocked_edges_; }
  /// Segment verdicts held by the segment cache.
  size_t numCachedSegments() const { return segment_cache_.size(); }

 private:
  void block(const std::vector<uint32_t>& cells);
  void unblock(const std::vector<uint32_t>& cells);
  /// With `refine`, an edge found occupied is checked again with a 4x finer guard (less growth) before it is
  /// given up: used for connections and retreats, whose ends often sit within a cell of an obstacle.
  bool segmentFree(const JointVector& a, const JointVector& b, PlanResult& result, bool refine = false);
  /// What segmentFree(a, b, refine) would answer from the cache alone: 1 free, 0 not free, -1 not known.
  int cachedSegmentFree(const JointVector& a, const JointVector& b, bool refine) const;
  /// Cache upkeep after cells became occupied (`added`) or were freed.
  void invalidateSegments(const std::vector<uint32_t>& cells, bool added);
  std::vector<uint32_t> nearestNodes(const JointVector& q, int k) const;
  void planValidated(const JointVector& start, const JointVector& goal, PlanResult& r);
  /// Retreat configurations from q (tool point lifted), each valid, free and reachable by a free segment.
  std::vector<JointVector> escapes(const JointVector& q, PlanResult& r);
  void smooth(std::vector<JointVector>& path, PlanResult& result);
  void cutCorners(std::vector<JointVector>& path, PlanResult& result);
  void shortcutFarthest(std::vector<JointVector>& path, PlanResult& result);

  struct Graph;
  /// One planValidated query: its connections to the roadmap, their checks and the A* runs (prmce_planner.cpp).
  struct Query;
  const ArmModel* arm_;
  Roadmap roadmap_;
  PlannerOnlineConfig config_;
  OccupancyGrid occupancy_;
  EdgeChecker checker_;
  std::vector<uint32_t> block_count_;
  size_t blocked_edges_ = 0;
  std::vector<std::array<Eigen::Vector3d, kNumFrames>> node_refs_;
  std::unique_ptr<Graph> graph_;
  std::vector<Obb> scratch_;
  std::vector<uint32_t> changed_;
  std::vector<uint8_t> wanted_;  ///< setObstaclePoints: per cell, 1 when some new point falls in it
  // Segment cache (config segment_cache_entries). A segment is keyed by its two ends in a canonical order (the edge
  // test is symmetric); a move's goal is the next move's start, so its connections are asked for again, and the
  // smoothing passes and retreat sub-queries ask for segments already checked.
  struct SegmentKey {
    JointVector a, b;
    bool operator==(const SegmentKey& o) const { return a == o.a && b == o.b; }
  };
  struct SegmentKeyHash {
    size_t operator()(const SegmentKey& k) const;
  };
  struct RegionBox {
    CellRange cells;
    uint32_t occupied;  ///< occupied cells in `cells` when the entry was made or last refreshed
  };
  struct SegmentEntry {
    EdgeChecker::Verdict plain = EdgeChecker::Verdict::kFree;  ///< verdict at the configured guard
    int8_t refined = -1;  ///< verdict at the refined guard (when plain is kOccupied and refinement ran), -1 unknown
    /// Only for entries holding a free verdict: [0] the union of the per-box ranges, then one per box.
    std::vector<RegionBox> region;
  };
  SegmentKey segmentKey(const JointVector& a, const JointVector& b) const;
  void fillRegion(const JointVector& a, const JointVector& b, SegmentEntry& e);
  uint32_t occupiedIn(const CellRange& r) const;
  std::unordered_map<SegmentKey, SegmentEntry, SegmentKeyHash> segment_cache_;
  std::vector<CellRange> region_scratch_;
};

}  // namespace leaf_probe
