#include "leaf_probe/planning/prmce_planner.h"

#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/astar_search.hpp>
#include <boost/graph/filtered_graph.hpp>
#include <flann/flann.hpp>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <limits>
#include <sstream>

#include "leaf_probe/common/stopwatch.h"

namespace leaf_probe {

namespace {
using Clock = std::chrono::steady_clock;
// Guard refinement for connection and retreat edges found occupied at the normal guard.
constexpr double kRefineFactor = 4.0;

using EdgeProps = boost::property<boost::edge_weight_t, double, boost::property<boost::edge_index_t, uint32_t>>;
using BoostGraph = boost::adjacency_list<boost::vecS, boost::vecS, boost::undirectedS, boost::no_property, EdgeProps>;
using Vertex = boost::graph_traits<BoostGraph>::vertex_descriptor;
using EdgeDesc = boost::graph_traits<BoostGraph>::edge_descriptor;

struct FoundGoal {};

// Edges carry their roadmap index; query edges (start/goal connections) have indices >= the roadmap's edge count
// and are never blocked (they were checked online).
struct EdgeUnblocked {
  const uint32_t* counts = nullptr;
  uint32_t num_roadmap_edges = 0;
  boost::property_map<BoostGraph, boost::edge_index_t>::const_type index;
  const std::vector<char>* query_removed = nullptr;  ///< per query edge: found in collision
  bool operator()(const EdgeDesc& e) const {
    const uint32_t i = boost::get(index, e);
    if (i >= num_roadmap_edges) return !(*query_removed)[i - num_roadmap_edges];
    return counts[i] == 0;
  }
};

class GoalVisitor : public boost::default_astar_visitor {
 public:
  explicit GoalVisitor(Vertex goal) : goal_(goal) {}
  template <typename G>
  void examine_vertex(Vertex u, const G&) {
    if (u == goal_) throw FoundGoal();
  }

 private:
  Vertex goal_;
};

class RefHeuristic : public boost::astar_heuristic<BoostGraph, double> {
 public:
  RefHeuristic(const std::vector<std::array<Eigen::Vector3d, kNumFrames>>* refs,
               std::array<Eigen::Vector3d, kNumFrames> goal)
      : refs_(refs), goal_(goal) {}
  double operator()(Vertex v) const { return referenceDistance((*refs_)[v], goal_); }

 private:
  const std::vector<std::array<Eigen::Vector3d, kNumFrames>>* refs_;
  std::array<Eigen::Vector3d, kNumFrames> goal_;
};
}  // namespace

struct PrmcePlanner::Graph {
  BoostGraph g;  ///< for the reference search (PlannerOnlineConfig::csr_search false) only
  std::vector<double> flann_data;
  std::unique_ptr<flann::Index<flann::L2<double>>> index;
  std::vector<Vertex> pred;
  std::vector<double> dist;
  std::vector<double> cost;
  // The roadmap as CSR adjacency (both directions of every edge), for the A* below: neighbour, edge, weight.
  std::vector<uint32_t> adj_offsets;
  std::vector<uint32_t> adj_node, adj_edge;
  std::vector<double> adj_weight;
  // A* state, valid where `seen` holds the run's epoch (no clearing per run); `closed` likewise.
  std::vector<uint32_t> seen, closed;
  std::vector<double> h;
  uint32_t epoch = 0;
  std::vector<std::pair<double, uint32_t>> heap;  ///< (f, vertex), a min-heap with stale entries skipped
  std::vector<int32_t> goal_link;                 ///< per roadmap node: its query edge to the goal, or -1
};

const char* toString(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSuccess:
      return "success";
    case PlanStatus::kInvalidInput:
      return "invalid input";
    case PlanStatus::kStartInCollision:
      return "start in collision";
    case PlanStatus::kGoalInCollision:
      return "goal in collision";
    case PlanStatus::kStartNotConnected:
      return "start not connected";
    case PlanStatus::kGoalNotConnected:
      return "goal not connected";
    case PlanStatus::kNoPath:
      return "no path";
    case PlanStatus::kPlannerUnavailable:
      return "planner unavailable";
  }
  return "unknown";
}

PrmcePlanner::PrmcePlanner(const ArmModel& arm, Roadmap roadmap, const PlannerOnlineConfig& config)
    : arm_(&arm),
      roadmap_(std::move(roadmap)),
      config_(config),
      occupancy_(GridGeometry(roadmap_.config.grid)),
      checker_(arm, roadmap_.config.swept),
      block_count_(roadmap_.edges.size(), 0),
      graph_(std::make_unique<Graph>()) {
  checker_.setEarlyExit(config_.edge_test_early_exit);
  checker_.setRangeFirst(config_.edge_test_range_first);
  if (!config_.edge_test_dh_bound) checker_.setMotionBound(MotionBound(arm, false));
  const size_t n = roadmap_.nodes.size();
  node_refs_.reserve(n + 2);
  for (const JointVector& q : roadmap_.nodes) node_refs_.push_back(arm.referencePoints(q));
  node_refs_.resize(n + 2);
  // Two extra vertices for the query's start and goal.
  graph_->g = BoostGraph(n + 2);
  for (size_t e = 0; e < roadmap_.edges.size(); ++e) {
    boost::add_edge(roadmap_.edges[e][0], roadmap_.edges[e][1],
                    EdgeProps(roadmap_.weights[e], static_cast<uint32_t>(e)), graph_->g);
  }
  graph_->flann_data.resize(std::max<size_t>(n, 1) * kNumJoints, 0.0);
  for (size_t i = 0; i < n; ++i) {
    std::copy(roadmap_.nodes[i].data(), roadmap_.nodes[i].data() + kNumJoints, &graph_->flann_data[i * kNumJoints]);
  }
  if (n > 0) {
    flann::Matrix<double> pts(graph_->flann_data.data(), n, kNumJoints);
    graph_->index = std::make_unique<flann::Index<flann::L2<double>>>(pts, flann::KDTreeSingleIndexParams(10));
    graph_->index->buildIndex();
  }
  graph_->pred.resize(n + 2);
  graph_->dist.resize(n + 2);
  graph_->cost.resize(n + 2);
  Graph& G = *graph_;
  G.adj_offsets.assign(n + 1, 0);
  for (const auto& e : roadmap_.edges) {
    ++G.adj_offsets[e[0] + 1];
    ++G.adj_offsets[e[1] + 1];
  }
  for (size_t i = 0; i < n; ++i) G.adj_offsets[i + 1] += G.adj_offsets[i];
  G.adj_node.resize(2 * roadmap_.edges.size());
  G.adj_edge.resize(2 * roadmap_.edges.size());
  G.adj_weight.resize(2 * roadmap_.edges.size());
  std::vector<uint32_t> fill(G.adj_offsets.begin(), G.adj_offsets.end() - 1);
  for (uint32_t e = 0; e < roadmap_.edges.size(); ++e) {
    for (int side = 0; side < 2; ++side) {
      const uint32_t u = roadmap_.edges[e][side], k = fill[u]++;
      G.adj_node[k] = roadmap_.edges[e][1 - side];
      G.adj_edge[k] = e;
      G.adj_weight[k] = roadmap_.weights[e];
    }
  }
  G.seen.assign(n + 2, 0);
  G.closed.assign(n + 2, 0);
  G.h.assign(n + 2, 0.0);
  G.goal_link.assign(n, -1);
}

PrmcePlanner::~PrmcePlanner() = default;

size_t PrmcePlanner::SegmentKeyHash::operator()(const SegmentKey& k) const {
  uint64_t h = 1469598103934665603ull;
  for (const JointVector* q : {&k.a, &k.b}) {
    for (int j = 0; j < kNumJoints; ++j) {
      uint64_t bits;
      std::memcpy(&bits, &(*q)[j], sizeof(bits));
      h = (h ^ bits) * 1099511628211ull;
      h ^= h >> 29;
    }
  }
  return static_cast<size_t>(h);
}

PrmcePlanner::SegmentKey PrmcePlanner::segmentKey(const JointVector& a, const JointVector& b) const {
  // The edge test is symmetric (it samples the same straight segment), so either direction's verdict holds.
  const bool swap = std::lexicographical_compare(b.data(), b.data() + kNumJoints, a.data(), a.data() + kNumJoints);
  return swap ? SegmentKey{b, a} : SegmentKey{a, b};
}

uint32_t PrmcePlanner::occupiedIn(const CellRange& r) const {
  if (r.empty()) return 0;
  return occupancy_.countInRange(r.lo[0], r.lo[1], r.lo[2], r.hi[0], r.hi[1], r.hi[2]);
}

void PrmcePlanner::fillRegion(const JointVector& a, const JointVector& b, SegmentEntry& e) {
  checker_.regionOfEdge(a, b, scratch_, region_scratch_, occupancy_.geometry());
  e.region.clear();
  e.region.reserve(region_scratch_.size() + 1);
  CellRange all;
  bool any = false;
  for (const CellRange& r : region_scratch_) {
    if (r.empty()) continue;
    for (int axis = 0; axis < 3; ++axis) {
      all.lo[axis] = any ? std::min(all.lo[axis], r.lo[axis]) : r.lo[axis];
      all.hi[axis] = any ? std::max(all.hi[axis], r.hi[axis]) : r.hi[axis];
    }
    any = true;
  }
  e.region.push_back({all, occupiedIn(all)});
  for (const CellRange& r : region_scratch_) {
    if (!r.empty()) e.region.push_back({r, occupiedIn(r)});
  }
}

void PrmcePlanner::invalidateSegments(const std::vector<uint32_t>& cells, bool added) {
  if (cells.empty() || segment_cache_.empty()) return;
  using V = EdgeChecker::Verdict;
  const GridGeometry& g = occupancy_.geometry();
  // Bounding cell box of the changed cells: entries whose region misses it are not affected.
  CellRange changed;
  for (size_t n = 0; n < cells.size(); ++n) {
    const uint32_t c = cells[n];
    const int idx[3] = {static_cast<int>(c % static_cast<uint32_t>(g.dims().x())),
                        static_cast<int>(c / static_cast<uint32_t>(g.dims().x()) % static_cast<uint32_t>(g.dims().y())),
                        static_cast<int>(c / static_cast<uint32_t>(g.dims().x() * g.dims().y()))};
    for (int axis = 0; axis < 3; ++axis) {
      changed.lo[axis] = n ? std::min(changed.lo[axis], idx[axis]) : idx[axis];
      changed.hi[axis] = n ? std::max(changed.hi[axis], idx[axis]) : idx[axis];
    }
  }
  auto overlaps = [&](const CellRange& r) {
    for (int axis = 0; axis < 3; ++axis) {
      if (r.hi[axis] < changed.lo[axis] || r.lo[axis] > changed.hi[axis]) return false;
    }
    return true;
  };
  for (auto it = segment_cache_.begin(); it != segment_cache_.end();) {
    SegmentEntry& e = it->second;
    // A self-collision holds for ever (under more obstacles, or fewer: the self test does not depend on them).
    const bool self = e.plain == V::kSelfCollision || e.refined == static_cast<int8_t>(V::kSelfCollision);
    if (self) {
      ++it;
      continue;
    }
    // An update only adds or only frees cells, so a region whose counts did not change holds no changed cell; a
    // region that misses the changed cells' bounding box is not looked at.
    if (e.region.empty() || !overlaps(e.region[0].cells) || occupiedIn(e.region[0].cells) == e.region[0].occupied) {
      ++it;
      continue;
    }
    bool changed_in_boxes = false;
    for (size_t i = 1; i < e.region.size() && !changed_in_boxes; ++i) {
      changed_in_boxes = occupiedIn(e.region[i].cells) != e.region[i].occupied;
    }
    bool erase = false;
    if (changed_in_boxes) {
      if (added) {
        // Occupied verdicts hold under more obstacles; a free one (plain, or the refined one) may fail.
        if (e.plain == V::kFree) {
          erase = true;
        } else if (e.refined == static_cast<int8_t>(V::kFree)) {
          e.refined = -1;
        }
      } else {
        // Freed cells: free verdicts hold, an occupied one may not.
        erase = e.plain == V::kOccupied;
      }
    }
    if (!erase) {
      for (RegionBox& r : e.region) r.occupied = occupiedIn(r.cells);  // later changes are seen against these
    }
    it = erase ? segment_cache_.erase(it) : std::next(it);
  }
}

void PrmcePlanner::block(const std::vector<uint32_t>& cells) {
  uint32_t* count = block_count_.data();
  size_t newly = 0;
  // Ascending cells read the coded lists front to back (cache and prefetch friendly).
  std::vector<uint32_t> sorted(cells);
  std::sort(sorted.begin(), sorted.end());
  const uint64_t* off = roadmap_.cell_offsets.data();
  const uint32_t* edges = roadmap_.cell_edges.data();
  for (uint32_t c : sorted) {
    for (uint64_t i = off[c]; i < off[c + 1]; ++i) newly += (count[edges[i]]++ == 0);
  }
  blocked_edges_ += newly;
  invalidateSegments(cells, true);
}

void PrmcePlanner::unblock(const std::vector<uint32_t>& cells) {
  uint32_t* count = block_count_.data();
  size_t freed = 0;
  const uint64_t* off = roadmap_.cell_offsets.data();
  const uint32_t* edges = roadmap_.cell_edges.data();
  for (uint32_t c : cells) {
    for (uint64_t i = off[c]; i < off[c + 1]; ++i) freed += (--count[edges[i]] == 0);
  }
  blocked_edges_ -= freed;
  invalidateSegments(cells, false);
}

PointInsertStats PrmcePlanner::addObstaclePoints(const float* xyz, size_t count, size_t stride_floats) {
  changed_.clear();
  const PointInsertStats stats = occupancy_.insertPoints(xyz, count, stride_floats, &changed_);
  block(changed_);
  return stats;
}

PointInsertStats PrmcePlanner::addObstaclePoints(const std::vector<Eigen::Vector3d>& points) {
  changed_.clear();
  const PointInsertStats stats = occupancy_.insertPoints(points, &changed_);
  block(changed_);
  return stats;
}

size_t PrmcePlanner::addOccupiedCells(const std::vector<uint32_t>& cells) {
  changed_.clear();
  occupancy_.setOccupied(cells, &changed_);
  block(changed_);
  return changed_.size();
}

void PrmcePlanner::clearCells(const std::vector<uint32_t>& cells) {
  changed_.clear();
  occupancy_.clearCells(cells, &changed_);
  unblock(changed_);
}

PointInsertStats PrmcePlanner::setObstaclePoints(const std::vector<Eigen::Vector3d>& points) {
  const GridGeometry& g = occupancy_.geometry();
  PointInsertStats stats;
  stats.points = points.size();
  wanted_.assign(g.numCells(), 0);
  std::vector<uint32_t> added;
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) {
      ++stats.non_finite;
      continue;
    }
    uint32_t c = 0;
    if (!g.cellOf(p.x(), p.y(), p.z(), c)) {
      ++stats.outside_grid;
      continue;
    }
    if (wanted_[c]) continue;
    wanted_[c] = 1;
    if (!occupancy_.occupied(c)) added.push_back(c);
  }
  std::vector<uint32_t> freed;
  for (uint32_t c : occupancy_.occupiedCells()) {
    if (!wanted_[c]) freed.push_back(c);
  }
  // Freed first: the cache refreshes its counts there, so that a cell freed and another marked in the same region
  // cannot leave a count unchanged (the added cells are then seen as growth).
  clearCells(freed);
  stats.newly_occupied = addOccupiedCells(added);
  return stats;
}

void PrmcePlanner::clearOccupancy() {
  occupancy_.clearAll();
  std::fill(block_count_.begin(), block_count_.end(), 0);
  blocked_edges_ = 0;
  // Every occupied verdict may be wrong now (self-collisions stay); free ones hold, and nothing is occupied in
  // their regions any more.
  using V = EdgeChecker::Verdict;
  for (auto it = segment_cache_.begin(); it != segment_cache_.end();) {
    SegmentEntry& e = it->second;
    const bool self = e.plain == V::kSelfCollision || e.refined == static_cast<int8_t>(V::kSelfCollision);
    if (e.plain == V::kOccupied && !self) {
      it = segment_cache_.erase(it);
      continue;
    }
    for (RegionBox& r : e.region) r.occupied = 0;
    ++it;
  }
}

int PrmcePlanner::cachedSegmentFree(const JointVector& a, const JointVector& b, bool refine) const {
  using V = EdgeChecker::Verdict;
  const auto it = segment_cache_.find(segmentKey(a, b));
  if (it == segment_cache_.end()) return -1;
  const SegmentEntry& e = it->second;
  if (e.plain != V::kOccupied) return e.plain == V::kFree;
  if (!refine) return 0;
  return e.refined < 0 ? -1 : e.refined == static_cast<int8_t>(V::kFree);
}

bool PrmcePlanner::segmentFree(const JointVector& a, const JointVector& b, PlanResult& result, bool refine) {
  using V = EdgeChecker::Verdict;
  const double refined_guard = checker_.config().max_sample_motion_m / kRefineFactor;
  if (config_.segment_cache_entries <= 0) {
    ++result.edge_checks;
    V v = checker_.checkEdge(a, b, occupancy_, scratch_);
    if (v == V::kOccupied && refine) {
      ++result.edge_checks;
      v = checker_.checkEdge(a, b, occupancy_, scratch_, refined_guard);
    }
    return v == V::kFree;
  }
  // The same answers as without the cache: the plain verdict, and for `refine` the refined one after an occupied
  // plain verdict.
  const SegmentKey key = segmentKey(a, b);
  auto it = segment_cache_.find(key);
  if (it == segment_cache_.end()) {
    if (segment_cache_.size() >= static_cast<size_t>(config_.segment_cache_entries)) segment_cache_.clear();
    ++result.edge_checks;
    SegmentEntry e;
    e.plain = checker_.checkEdge(a, b, occupancy_, scratch_);
    it = segment_cache_.emplace(key, std::move(e)).first;
    // Free and occupied verdicts both depend on the cells of the region only (self-collisions on none).
    if (it->second.plain != V::kSelfCollision) fillRegion(a, b, it->second);
  } else {
    ++result.cached_checks;
  }
  SegmentEntry& e = it->second;
  if (e.plain != V::kOccupied || !refine) return e.plain == V::kFree;
  if (e.refined < 0) {
    ++result.edge_checks;
    const V v = checker_.checkEdge(a, b, occupancy_, scratch_, refined_guard);
    e.refined = static_cast<int8_t>(v);
  }
  return e.refined == static_cast<int8_t>(V::kFree);
}

std::vector<uint32_t> PrmcePlanner::nearestNodes(const JointVector& q, int k) const {
  std::vector<uint32_t> out;
  const size_t n = roadmap_.nodes.size();
  if (n == 0 || !graph_->index) return out;
  const size_t kk = std::min<size_t>(static_cast<size_t>(std::max(k, 1)), n);
  std::vector<double> query(q.data(), q.data() + kNumJoints);
  std::vector<size_t> idx(kk);
  std::vector<double> d(kk);
  flann::Matrix<double> qm(query.data(), 1, kNumJoints);
  flann::Matrix<size_t> im(idx.data(), 1, kk);
  flann::Matrix<double> dm(d.data(), 1, kk);
  flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED);
  sp.cores = 1;
  graph_->index->knnSearch(qm, im, dm, kk, sp);
  for (size_t i : idx) {
    if (i < n) out.push_back(static_cast<uint32_t>(i));
  }
  return out;
}

void PrmcePlanner::smooth(std::vector<JointVector>& path, PlanResult& result) {
  // Paper: test n^i -> n^{i+2}; if free delete n^{i+1} and repeat; stop when n^{i+2} is at or beyond the last node,
  // or when n^i -> n^j collides, then restart the trimming at n^j.
  size_t i = 0;
  while (i + 2 < path.size()) {
    const size_t j = i + 2;
    if (segmentFree(path[i], path[j], result)) {
      path.erase(path.begin() + static_cast<std::ptrdiff_t>(i + 1));
    } else {
      i = j;
    }
  }
}

void PrmcePlanner::cutCorners(std::vector<JointVector>& path, PlanResult& result) {
  // Every replaced piece stays inside segments that were already checked (sub-segments of a checked segment are
  // free), and the new cut between them is checked here. Each accepted cut shortens the path.
  constexpr double kFractions[] = {0.5, 0.25};
  for (int pass = 0; pass < config_.corner_cutting_passes; ++pass) {
    bool changed = false;
    for (size_t k = 1; k + 1 < path.size(); ++k) {
      for (double f : kFractions) {
        const JointVector p = path[k] + f * (path[k - 1] - path[k]);
        const JointVector q = path[k] + f * (path[k + 1] - path[k]);
        // Only cuts that shorten the paper's distance (summed reference-point displacement) are worth a check.
        const auto rp = arm_->referencePoints(p), rq = arm_->referencePoints(q);
        const auto r0 = arm_->referencePoints(path[k - 1]), rk = arm_->referencePoints(path[k]),
                   r1 = arm_->referencePoints(path[k + 1]);
        const double before = referenceDistance(r0, rk) + referenceDistance(rk, r1);
        const double after = referenceDistance(r0, rp) + referenceDistance(rp, rq) + referenceDistance(rq, r1);
        if (after >= before || !segmentFree(p, q, result)) continue;
        path[k] = q;
        path.insert(path.begin() + static_cast<std::ptrdiff_t>(k), p);
        ++k;  // continue after the new pair
        changed = true;
        break;
      }
    }
    if (!changed) break;
  }
}

void PrmcePlanner::shortcutFarthest(std::vector<JointVector>& path, PlanResult& result) {
  // From each waypoint, the farthest later waypoint reachable by a free straight segment (checked like every other
  // segment) replaces everything between them. Neighbours need no check: their segment is already on the path.
  for (size_t i = 0; i + 2 < path.size(); ++i) {
    for (size_t j = path.size() - 1; j >= i + 2; --j) {
      if (segmentFree(path[i], path[j], result)) {
        path.erase(path.begin() + static_cast<std::ptrdiff_t>(i + 1), path.begin() + static_cast<std::ptrdiff_t>(j));
        break;
      }
    }
  }
}

PlanResult PrmcePlanner::plan(const JointVector& start, const JointVector& goal) {
  const Clock::time_point t0 = Clock::now();
  PlanResult r;
  auto finish = [&](PlanStatus status, std::string message) {
    r.status = status;
    r.message = std::move(message);
    if (status != PlanStatus::kSuccess) r.path.clear();
    r.total_ms = msSince(t0);
    return r;
  };
  // Input validation.
  if (!start.allFinite() || !goal.allFinite()) return finish(PlanStatus::kInvalidInput, "start or goal is not finite");
  const JointLimits& lim = arm_->limits();
  if (!lim.contains(start)) return finish(PlanStatus::kInvalidInput, "start is outside the joint limits");
  if (!lim.contains(goal)) return finish(PlanStatus::kInvalidInput, "goal is outside the joint limits");
  if (arm_->inSelfCollision(start)) return finish(PlanStatus::kStartInCollision, "start is in self-collision");
  if (arm_->inSelfCollision(goal)) return finish(PlanStatus::kGoalInCollision, "goal is in self-collision");
  if (!checker_.configFree(start, occupancy_, scratch_)) {
    return finish(PlanStatus::kStartInCollision, "start touches occupied cells");
  }
  if (!checker_.configFree(goal, occupancy_, scratch_)) {
    return finish(PlanStatus::kGoalInCollision, "goal touches occupied cells");
  }

  planValidated(start, goal, r);
  // Extension: retreat waypoints for an end that could not be connected (at most one per end).
  JointVector s = start, g = goal;
  bool start_escape = false, goal_escape = false;
  for (int round = 0; round < 2 && !r.ok(); ++round) {
    const bool start_side = r.status == PlanStatus::kStartNotConnected && !start_escape;
    const bool goal_side = r.status == PlanStatus::kGoalNotConnected && !goal_escape;
    if (!start_side && !goal_side) break;
    bool progressed = false;
    for (const JointVector& e : escapes(start_side ? s : g, r)) {
      PlanResult sub;
      planValidated(start_side ? e : s, start_side ? g : e, sub);
      r.edge_checks += sub.edge_checks;
      r.cached_checks += sub.cached_checks;
      r.connect_ms += sub.connect_ms;
      r.search_ms += sub.search_ms;
      r.smoothing_ms += sub.smoothing_ms;
      if (!sub.ok() && sub.status == r.status) continue;  // this end is still cut off
      (start_side ? s : g) = e;
      (start_side ? start_escape : goal_escape) = true;
      sub.edge_checks = r.edge_checks;
      sub.cached_checks = r.cached_checks;
      sub.connect_ms = r.connect_ms;
      sub.search_ms = r.search_ms;
      sub.smoothing_ms = r.smoothing_ms;
      r = sub;
      progressed = true;
      break;
    }
    if (!progressed) break;
  }
  if (r.ok()) {
    if (start_escape) r.path.insert(r.path.begin(), start);
    if (goal_escape) r.path.push_back(goal);
    if (start_escape || goal_escape) {
      r.direct = false;
      r.retreat_waypoints = size_t{start_escape} + size_t{goal_escape};
      r.message += " via a retreat waypoint";
    }
    if (config_.farthest_shortcut && r.path.size() > 3) {
      const Clock::time_point ts = Clock::now();
      shortcutFarthest(r.path, r);
      r.smoothing_ms += msSince(ts);
    }
  } else {
    r.path.clear();
  }
  r.total_ms = msSince(t0);
  return r;
}

std::vector<JointVector> PrmcePlanner::escapes(const JointVector& q, PlanResult& r) {
  std::vector<JointVector> out;
  if (config_.escape_lifts_m.empty()) return out;
  const Clock::time_point ts = Clock::now();
  constexpr double kStepRad = 1e-6;
  constexpr double kDamping = 1e-6;
  auto tip = [&](const JointVector& x) {
    return arm_->framesInBase(x)[kNumFrames - 1] * config_.tool_point_in_flange_m;
  };
  const Eigen::Vector3d p0 = tip(q);
  Eigen::Matrix<double, 3, kNumJoints> J;
  for (int j = 0; j < kNumJoints; ++j) {
    JointVector x = q;
    x[j] += kStepRad;
    J.col(j) = (tip(x) - p0) / kStepRad;
  }
  const Eigen::Matrix3d JJt = J * J.transpose() + kDamping * Eigen::Matrix3d::Identity();
  for (double h : config_.escape_lifts_m) {
    const JointVector e = q + J.transpose() * JJt.ldlt().solve(Eigen::Vector3d(0.0, 0.0, h));
    if (!e.allFinite() || !arm_->limits().contains(e) || arm_->inSelfCollision(e) ||
        !checker_.configFree(e, occupancy_, scratch_) || !segmentFree(q, e, r, true)) {
      continue;
    }
    out.push_back(e);
  }
  r.connect_ms += msSince(ts);
  return out;
}

namespace {
// Ends a planValidated call with its status and message; a failed one keeps no path.
void finishPlan(PlanResult& r, PlanStatus status, std::string message) {
  r.status = status;
  r.message = std::move(message);
  if (status != PlanStatus::kSuccess) r.path.clear();
}
}  // namespace

// One planValidated query past the direct test. Lazy connections: both ends get an unchecked edge to each of their
// nearest roadmap nodes that still has a free roadmap edge; A* runs on them and only the connection edges on the
// path it finds are checked (a refused one is removed and the search repeated). So a query checks about one
// connection per end, not every candidate. A nested class, so that its steps reach the planner's roadmap, segment
// cache and graph; it lives for one query, and its end takes the query edges out of the graph again.
struct PrmcePlanner::Query {
  struct QueryEdge {
    Vertex end;
    uint32_t node;
    double weight = 0.0;
    enum State : char { kUnchecked, kFree, kRemoved } state = kUnchecked;
  };
  // What a step of the search loop decides: go on with this round, start the next one, stop with r finished as a
  // failure, or stop with a path whose connections are free.
  enum class Step { kGo, kRetry, kFail, kDone };

  // Each refused connection costs one more A* run; after a few, each end keeps only its nearest kEagerEdges free
  // connections, checked at once as an eager connection would (the others are set aside, unchecked, and brought
  // back only if A* then finds no path), so that searches and checks stay bounded where many connections collide.
  static constexpr int kMaxLazyRefusals = 2;
  static constexpr int kEagerEdges = 3;
  // An end cut off from its nearest nodes gets, once, the nodes out to kWiderConnection x connect_neighbours before
  // it is given up: an arm just retreated from a leaf among leaves can have every edge to its 20 nearest nodes
  // (all on the plant's side of it, in joint space) blocked and still a free edge a little farther (the mock-up,
  // day 3 of a study: 13 probing attempts on one leaf refused "start not connected" from one retreat pose). Only a
  // failing end pays for it.
  static constexpr int kWiderConnection = 4;

  Query(PrmcePlanner& owner, const JointVector& q_start, const JointVector& q_goal, PlanResult& result)
      : planner(owner),
        G(*owner.graph_),
        start(q_start),
        goal(q_goal),
        r(result),
        sv(owner.roadmap_.nodes.size()),
        gv(owner.roadmap_.nodes.size() + 1),
        num_edges(static_cast<uint32_t>(owner.roadmap_.edges.size())),
        next_query_edge(num_edges),
        csr(owner.config_.csr_search) {}
  Query(const Query&) = delete;
  Query& operator=(const Query&) = delete;
  ~Query() {
    if (csr) {
      for (const QueryEdge& e : query_edges) G.goal_link[e.node] = -1;
      return;
    }
    boost::clear_vertex(sv, G.g);
    boost::clear_vertex(gv, G.g);
  }

  bool hasFreeEdge(uint32_t node) const {
    for (uint32_t k = G.adj_offsets[node]; k < G.adj_offsets[node + 1]; ++k) {
      if (planner.block_count_[G.adj_edge[k]] == 0) return true;
    }
    return false;
  }

  // Offers end v (at q) its k nearest roadmap nodes not offered yet: an unchecked query edge to each that has a
  // free roadmap edge and is not known to collide. Returns how many were added.
  size_t addCandidates(Vertex v, const JointVector& q, int k) {
    std::vector<uint32_t>& offered = v == sv ? offered_start : offered_goal;
    size_t added = 0;
    for (uint32_t node : planner.nearestNodes(q, k)) {
      if (std::find(offered.begin(), offered.end(), node) != offered.end()) continue;
      offered.push_back(node);
      if (!hasFreeEdge(node)) continue;  // a dead end: all its roadmap edges are blocked
      const int cached = planner.cachedSegmentFree(q, planner.roadmap_.nodes[node], true);
      if (cached == 0) continue;  // known to collide
      QueryEdge e{v, node, referenceDistance(planner.node_refs_[v], planner.node_refs_[node])};
      if (cached == 1) e.state = QueryEdge::kFree;
      if (csr) {
        if (v == gv) G.goal_link[node] = static_cast<int32_t>(query_edges.size());
      } else {
        boost::add_edge(v, node, EdgeProps(e.weight, next_query_edge++), G.g);
      }
      query_edges.push_back(e);
      removed.push_back(0);
      ++added;
    }
    return added;
  }

  // Checks a query edge (through the segment cache: a verdict for (q, node) holds whichever end q was).
  bool check(size_t e) {
    QueryEdge& qe = query_edges[e];
    if (qe.state != QueryEdge::kUnchecked) return qe.state == QueryEdge::kFree;
    const JointVector& q = qe.end == sv ? start : goal;
    const bool free = planner.segmentFree(q, planner.roadmap_.nodes[qe.node], r, true);
    qe.state = free ? QueryEdge::kFree : QueryEdge::kRemoved;
    removed[e] = !free;
    return free;
  }

  // True if some edge of `end` is free, checking its unchecked ones nearest first until one is.
  bool connectable(Vertex end) {
    for (size_t e = 0; e < query_edges.size(); ++e) {
      if (query_edges[e].end == end && check(e)) return true;
    }
    return false;
  }

  // A* over the CSR roadmap and the live query edges (the same search as boost::astar_search on the filtered
  // graph: the same heuristic, relaxation and goal test at expansion), without per-run initialisation or
  // allocation: the state arrays are valid where they hold the run's epoch. Fills G.pred.
  bool searchCsr() {
    if (++G.epoch == 0) {
      std::fill(G.seen.begin(), G.seen.end(), 0u);
      std::fill(G.closed.begin(), G.closed.end(), 0u);
      G.epoch = 1;
    }
    const uint32_t ep = G.epoch;
    const auto later = [](const std::pair<double, uint32_t>& x, const std::pair<double, uint32_t>& y) {
      return x.first > y.first;
    };
    G.heap.clear();
    auto relax = [&](uint32_t v, double d, uint32_t from) {
      if (G.seen[v] != ep) {
        G.seen[v] = ep;
        G.h[v] = referenceDistance(planner.node_refs_[v], planner.node_refs_[gv]);
      } else if (d >= G.dist[v]) {
        return;
      }
      G.dist[v] = d;
      G.pred[v] = from;
      G.heap.emplace_back(d + G.h[v], v);
      std::push_heap(G.heap.begin(), G.heap.end(), later);
    };
    relax(static_cast<uint32_t>(sv), 0.0, static_cast<uint32_t>(sv));
    while (!G.heap.empty()) {
      std::pop_heap(G.heap.begin(), G.heap.end(), later);
      const uint32_t u = G.heap.back().second;
      G.heap.pop_back();
      if (G.closed[u] == ep) continue;  // a stale entry
      G.closed[u] = ep;
      if (u == gv) return true;
      const double du = G.dist[u];
      if (u == sv) {
        for (size_t e = 0; e < query_edges.size(); ++e) {
          if (query_edges[e].end == sv && !removed[e]) relax(query_edges[e].node, du + query_edges[e].weight, u);
        }
        continue;
      }
      for (uint32_t k = G.adj_offsets[u]; k < G.adj_offsets[u + 1]; ++k) {
        const uint32_t v = G.adj_node[k];
        if (planner.block_count_[G.adj_edge[k]] != 0 || G.closed[v] == ep) continue;
        relax(v, du + G.adj_weight[k], u);
      }
      const int32_t link = G.goal_link[u];
      if (link >= 0 && !removed[static_cast<size_t>(link)]) {
        relax(static_cast<uint32_t>(gv), du + query_edges[static_cast<size_t>(link)].weight, u);
      }
    }
    return false;
  }

  // The reference search (PlannerOnlineConfig::csr_search false): boost::astar_search on the graph filtered to the
  // unblocked roadmap edges and the live query edges. Fills G.pred.
  bool searchBoost() {
    EdgeUnblocked unblocked{planner.block_count_.data(), num_edges, boost::get(boost::edge_index, std::as_const(G.g)),
                            &removed};
    boost::filtered_graph<BoostGraph, EdgeUnblocked> fg(G.g, unblocked);
    try {
      boost::astar_search(
          fg, sv, RefHeuristic(&planner.node_refs_, planner.node_refs_[gv]),
          boost::predecessor_map(
              boost::make_iterator_property_map(G.pred.begin(), boost::get(boost::vertex_index, G.g)))
              .distance_map(boost::make_iterator_property_map(G.dist.begin(), boost::get(boost::vertex_index, G.g)))
              .rank_map(boost::make_iterator_property_map(G.cost.begin(), boost::get(boost::vertex_index, G.g)))
              .visitor(GoalVisitor(gv)));
    } catch (const FoundGoal&) {
      return true;
    }
    return false;
  }

  // The connections of `end` from query edge `first` on, nearest first: checked until kEagerEdges are free, the
  // rest set aside (unchecked, brought back only if A* then finds no path). Returns how many are free.
  int keepNearestFree(Vertex end, size_t first) {
    int free = 0;
    for (size_t e = first; e < query_edges.size(); ++e) {
      if (query_edges[e].end != end) continue;
      if (free < kEagerEdges) {
        free += check(e);
      } else if (query_edges[e].state == QueryEdge::kUnchecked) {
        removed[e] = 1;
        set_aside = true;
      }
    }
    return free;
  }

  // Brings the set-aside (unchecked) connections back into the search.
  void bringBackSetAside() {
    set_aside = false;
    for (size_t e = 0; e < query_edges.size(); ++e) {
      if (query_edges[e].state == QueryEdge::kUnchecked) removed[e] = 0;
    }
  }

  // An end none of whose connections is free or unchecked is cut off: say so at once (an A* towards it would
  // explore the whole reachable roadmap before giving up, once per remaining round).
  bool hasLiveEdge(Vertex end, bool counting_set_aside) const {
    for (size_t e = 0; e < query_edges.size(); ++e) {
      if (query_edges[e].end != end) continue;
      if (counting_set_aside ? query_edges[e].state != QueryEdge::kRemoved : !removed[e]) return true;
    }
    return false;
  }

  // Offers a failing end, once, its nodes out to kWiderConnection x connect_neighbours; true if one of the new
  // connections is free.
  bool widen(Vertex end) {
    bool& done = end == sv ? start_widened : goal_widened;
    if (done) return false;
    done = true;
    const size_t first_new = query_edges.size();
    const size_t more =
        addCandidates(end, end == sv ? start : goal, kWiderConnection * planner.config_.connect_neighbours);
    (end == sv ? start_candidates : goal_candidates) += more;
    // Checked at once (refusing them lazily, one A* run over most of the roadmap each, cost seconds per query where
    // many collide).
    return keepNearestFree(end, first_new) > 0;
  }

  // Finishes r: `end` has no collision-free connection.
  void cutOff(Vertex end) {
    if (end == sv) {
      finishPlan(r, PlanStatus::kStartNotConnected,
                 "no collision-free edge from the start to its " + std::to_string(start_candidates) +
                     " nearest roadmap nodes");
    } else {
      finishPlan(
          r, PlanStatus::kGoalNotConnected,
          "no collision-free edge from the goal to its " + std::to_string(goal_candidates) + " nearest roadmap nodes");
    }
  }

  // Before a search: an end with no live connection is widened or cut off; an end left with set-aside connections
  // only gets them back rather than search without that end.
  Step checkEnds() {
    for (Vertex end : {sv, gv}) {
      if (hasLiveEdge(end, true)) continue;
      if (widen(end)) return Step::kRetry;
      cutOff(end);
      return Step::kFail;
    }
    if (set_aside && (!hasLiveEdge(sv, false) || !hasLiveEdge(gv, false))) bringBackSetAside();
    return Step::kGo;
  }

  // After a search that found no path (`ts`: when it ended): the set-aside connections come back, or a cut-off end
  // is widened, or the query fails saying which end is cut off, as the eager connection did (an end none of whose
  // candidates is free), or that the unblocked roadmap does not connect them.
  Step afterNoPath(Clock::time_point ts) {
    if (set_aside) {
      bringBackSetAside();
      r.connect_ms += msSince(ts);
      return Step::kRetry;
    }
    const bool start_ok = connectable(sv);
    const bool goal_ok = start_ok && connectable(gv);
    r.connect_ms += msSince(ts);
    if (!start_ok && widen(sv)) return Step::kRetry;
    if (start_ok && !goal_ok && widen(gv)) return Step::kRetry;
    if (!start_ok || !goal_ok) {
      cutOff(start_ok ? gv : sv);
      return Step::kFail;
    }
    finishPlan(r, PlanStatus::kNoPath,
               "the unblocked roadmap does not connect start and goal (" + std::to_string(planner.blocked_edges_) +
                   " of " + std::to_string(num_edges) + " edges blocked)");
    return Step::kFail;
  }

  // The live query edge from `end` to `node`, or query_edges.size().
  size_t edgeOf(Vertex end, Vertex node) const {
    for (size_t e = 0; e < query_edges.size(); ++e) {
      if (query_edges[e].end == end && query_edges[e].node == node && !removed[e]) return e;
    }
    return query_edges.size();
  }

  // After a search that found a path (`ts`: when it ended): its first and last edges are query edges; checks them
  // (each at most once per query). Done if both are free; else the next round, the ends kept to their nearest free
  // connections after kMaxLazyRefusals refusals.
  Step checkPathEnds(Clock::time_point ts) {
    Vertex first = gv;
    while (G.pred[first] != sv) first = G.pred[first];
    const Vertex last = G.pred[gv];
    const size_t e_start = edgeOf(sv, first), e_goal = edgeOf(gv, last);
    const bool ok = e_start < query_edges.size() && e_goal < query_edges.size() && check(e_start) && check(e_goal);
    if (ok) {
      r.connect_ms += msSince(ts);
      return Step::kDone;
    }
    if (e_start >= query_edges.size() || e_goal >= query_edges.size()) {
      finishPlan(r, PlanStatus::kNoPath, "internal error: the path does not start and end on query edges");
      return Step::kFail;
    }
    if (++refusals == kMaxLazyRefusals) {
      for (Vertex end : {sv, gv}) keepNearestFree(end, 0);
    }
    r.connect_ms += msSince(ts);
    return Step::kRetry;
  }

  // Searches until a path's connections are free: true, the path in G.pred; false with r finished as a failure.
  bool findPath() {
    for (;;) {
      const Step ends = checkEnds();
      if (ends == Step::kRetry) continue;
      if (ends == Step::kFail) return false;
      Clock::time_point ts = Clock::now();
      const bool found = csr ? searchCsr() : searchBoost();
      r.search_ms += msSince(ts);
      ts = Clock::now();
      const Step step = found ? checkPathEnds(ts) : afterNoPath(ts);
      if (step == Step::kDone) return true;
      if (step == Step::kFail) return false;
    }
  }

  PrmcePlanner& planner;
  Graph& G;
  const JointVector& start;
  const JointVector& goal;
  PlanResult& r;
  const Vertex sv, gv;  ///< the two ends' vertices, after the roadmap's nodes
  const uint32_t num_edges;
  uint32_t next_query_edge;  ///< the edge index of the next query edge in the Boost graph
  const bool csr;
  std::vector<QueryEdge> query_edges;
  std::vector<char> removed;                          ///< per query edge: found in collision, or set aside
  std::vector<uint32_t> offered_start, offered_goal;  ///< nodes each end has been offered (connected or not)
  size_t start_candidates = 0, goal_candidates = 0;
  int refusals = 0;
  bool set_aside = false;
  bool start_widened = false, goal_widened = false;
};

void PrmcePlanner::planValidated(const JointVector& start, const JointVector& goal, PlanResult& r) {
  // Stage 1: direct path, else connect both ends to the roadmap.
  Clock::time_point ts = Clock::now();
  if (segmentFree(start, goal, r)) {
    r.direct = true;
    r.path = {start, goal};
    r.roadmap_waypoints = 2;
    r.connect_ms = msSince(ts);
    return finishPlan(r, PlanStatus::kSuccess, "direct path");
  }
  const size_t n = roadmap_.nodes.size();
  const Vertex sv = n, gv = n + 1;
  node_refs_[sv] = arm_->referencePoints(start);
  node_refs_[gv] = arm_->referencePoints(goal);
  Query query(*this, start, goal, r);
  query.start_candidates = query.addCandidates(sv, start, config_.connect_neighbours);
  query.goal_candidates = query.addCandidates(gv, goal, config_.connect_neighbours);
  r.connect_ms = msSince(ts);
  if (!query.findPath()) return;

  std::vector<Vertex> vertices;
  for (Vertex v = gv; v != sv; v = graph_->pred[v]) {
    vertices.push_back(v);
    if (vertices.size() > n + 2) return finishPlan(r, PlanStatus::kNoPath, "internal error: broken predecessor chain");
  }
  vertices.push_back(sv);
  r.path.clear();
  for (auto it = vertices.rbegin(); it != vertices.rend(); ++it) {
    r.path.push_back(*it == sv ? start : (*it == gv ? goal : roadmap_.nodes[*it]));
  }
  r.roadmap_waypoints = r.path.size();

  ts = Clock::now();
  const bool farthest_first = config_.farthest_shortcut && config_.shortcut_before_cutting;
  if (config_.paper_shortcut_rule || !farthest_first) smooth(r.path, r);
  if (farthest_first && r.path.size() > 3) shortcutFarthest(r.path, r);
  cutCorners(r.path, r);
  r.smoothing_ms = msSince(ts);
  return finishPlan(r, PlanStatus::kSuccess, "roadmap path");
}

}  // namespace leaf_probe
