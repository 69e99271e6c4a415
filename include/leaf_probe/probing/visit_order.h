// The order in which a job visits its probe targets, chosen for motion: an open tour from the arm's current
// configuration through every reachable target (optionally ending at a fixed configuration, e.g. home) that
// minimises the summed move cost (the caller's estimate, e.g. the synchronised joint motion time between the
// targets' probing configurations, planning/motion_time.h).
//
// Nearest neighbour from the start, then local search until no move improves: 2-opt (reverse a stretch of the
// tour) and Or-opt (move a stretch of 1..3 targets elsewhere, either way round). Anytime: with a time limit the
// best tour found so far is returned (the nearest-neighbour tour at worst). Targets whose cost from the start is
// not finite are unreachable: skipped and reported. Costs between reachable targets may be asymmetric; a
// non-finite one counts as `unreachable_penalty`.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "leaf_probe/common/result.h"

namespace leaf_probe {

struct VisitOrderConfig {
  double time_limit_ms = 50.0;  ///< local search stops here (anytime); 0 = nearest neighbour only
  double unreachable_penalty = 1e6;
  int max_segment_length = 3;  ///< longest stretch Or-opt moves
};

struct VisitProblem {
  std::vector<double> from_start;  ///< cost of reaching target i from the start; non-finite = unreachable
  Eigen::MatrixXd between;         ///< between(i, j): cost of the move from target i to target j
  std::vector<double> to_end;      ///< cost from target i to the fixed end; empty = the tour ends anywhere
};

struct VisitTour {
  std::vector<size_t> order;    ///< reachable targets, in visiting order
  std::vector<size_t> skipped;  ///< unreachable targets, ascending
  double cost = 0.0;            ///< of `order` from the start (and to the end)
  double nearest_neighbour_cost = 0.0;
  int improvements = 0;    ///< local-search moves applied
  bool converged = false;  ///< local optimum reached before the time limit
  double elapsed_ms = 0.0;
};

/// Cost of visiting `order` (indices into the problem) from the start, and to the end if there is one.
double tourCost(const VisitProblem& problem, const std::vector<size_t>& order, double unreachable_penalty = 1e6);

/// The tour, or an error for malformed input (sizes that do not match, negative time limit).
Result<VisitTour> planVisitOrder(const VisitProblem& problem, const VisitOrderConfig& config = {});

/// Targets with several ways to be visited (a generalised tour): each target has choices (e.g. its probing
/// candidates x IK branches x rotations about the probe axis), one node each; the tour visits every reachable
/// target once, through exactly one of its choices. Nodes are numbered target by target: target i owns nodes
/// first_node[i] .. first_node[i + 1] - 1.
struct ClusteredVisitProblem {
  std::vector<size_t> first_node;  ///< size targets + 1, non-decreasing, first_node[0] = 0; a target may own none
  std::vector<double> from_start;  ///< per node; non-finite = that choice cannot be reached
  Eigen::MatrixXd between;         ///< node x node
  std::vector<double> to_end;      ///< per node; empty = the tour ends anywhere
  size_t targets() const { return first_node.empty() ? 0 : first_node.size() - 1; }
};

struct ClusteredVisitTour {
  std::vector<size_t> order;    ///< reachable targets, in visiting order
  std::vector<size_t> choice;   ///< per entry of `order`: the node chosen (a global node index)
  std::vector<size_t> skipped;  ///< targets without a choice reachable from the start, ascending
  double cost = 0.0;
  double nearest_neighbour_cost = 0.0;  ///< greedy over nodes, choices then re-optimised
  int improvements = 0;
  bool converged = false;
  double elapsed_ms = 0.0;
};

/// The least cost of visiting the targets in `order`, each through its best choice for that order (dynamic
/// programming over the choices, exact for the fixed order); the chosen nodes go to `choice` if given.
double clusteredTourCost(const ClusteredVisitProblem& problem, const std::vector<size_t>& order,
                         std::vector<size_t>* choice = nullptr, double unreachable_penalty = 1e6);

/// Nearest neighbour over nodes, then 2-opt and Or-opt over the target order, every candidate order priced with its
/// best choices (clusteredTourCost). Anytime, like planVisitOrder. Targets none of whose choices has a finite cost
/// from the start are skipped and reported; inside the tour a non-finite cost counts as the penalty.
Result<ClusteredVisitTour> planClusteredVisitOrder(const ClusteredVisitProblem& problem,
                                                   const VisitOrderConfig& config = {});

/// "paper" (plant by plant, segment by segment, as found) or "shortest" (planVisitOrder).
enum class VisitOrderKind { kPaper, kShortest };
Result<VisitOrderKind> visitOrderFromString(const std::string& name);
const char* toString(VisitOrderKind kind);

}  // namespace leaf_probe
