#include "leaf_probe/probing/visit_order.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace leaf_probe {

namespace {

using Clock = std::chrono::steady_clock;

class CostModel {
 public:
  CostModel(const VisitProblem& problem, double penalty) : p_(problem), penalty_(penalty) {}
  double start(size_t i) const { return finite(p_.from_start[i]); }
  double between(size_t i, size_t j) const { return finite(p_.between(i, j)); }
  double end(size_t i) const { return p_.to_end.empty() ? 0.0 : finite(p_.to_end[i]); }
  double tour(const std::vector<size_t>& order) const {
    if (order.empty()) return 0.0;
    double c = start(order.front());
    for (size_t k = 1; k < order.size(); ++k) c += between(order[k - 1], order[k]);
    return c + end(order.back());
  }

 private:
  double finite(double c) const { return std::isfinite(c) ? c : penalty_; }
  const VisitProblem& p_;
  double penalty_;
};

/// Local search, first improvement, until a full round finds nothing or the deadline passes; `t` and `best` are
/// the tour and its cost (updated in place). Every candidate is priced in full by `price` (tours are tens of
/// targets; costs may be asymmetric). Returns true if it converged (a local optimum) before the deadline.
template <typename Price>
bool localSearch(std::vector<size_t>& t, double& best, const Price& price, const VisitOrderConfig& config,
                 Clock::time_point deadline, int& improvements) {
  const size_t m = t.size();
  constexpr double kMinGain = 1e-12;
  bool timed_out = config.time_limit_ms <= 0.0;
  auto out_of_time = [&] {
    if (!timed_out && Clock::now() >= deadline) timed_out = true;
    return timed_out;
  };
  std::vector<size_t> candidate;
  bool improved = !timed_out && m > 1;
  while (improved && !out_of_time()) {
    improved = false;
    // 2-opt: reverse t[i..j].
    for (size_t i = 0; i + 1 < m && !timed_out; ++i) {
      for (size_t j = i + 1; j < m; ++j) {
        candidate = t;
        std::reverse(candidate.begin() + i, candidate.begin() + j + 1);
        const double c = price(candidate);
        if (c < best - kMinGain) {
          t.swap(candidate);
          best = c;
          ++improvements;
          improved = true;
        }
        if (out_of_time()) break;
      }
    }
    // Or-opt: move t[i..i+len) to another place, as it is or reversed.
    for (size_t len = 1; len <= static_cast<size_t>(config.max_segment_length) && len < m && !timed_out; ++len) {
      for (size_t i = 0; i + len <= m && !timed_out; ++i) {
        for (size_t k = 0; k + len <= m && !timed_out; ++k) {
          if (k == i) continue;
          for (bool reversed : {false, true}) {
            std::vector<size_t> stretch(t.begin() + i, t.begin() + i + len);
            if (reversed) std::reverse(stretch.begin(), stretch.end());
            candidate.assign(t.begin(), t.begin() + i);
            candidate.insert(candidate.end(), t.begin() + i + len, t.end());
            candidate.insert(candidate.begin() + k, stretch.begin(), stretch.end());
            const double c = price(candidate);
            if (c < best - kMinGain) {
              t.swap(candidate);
              best = c;
              ++improvements;
              improved = true;
            }
            if (out_of_time()) break;
          }
        }
      }
    }
  }
  return !timed_out;
}

Status checkConfig(const VisitOrderConfig& config) {
  if (!(config.time_limit_ms >= 0.0)) return Error{"visit order: the time limit must be >= 0 ms"};
  if (config.max_segment_length < 1) return Error{"visit order: max_segment_length must be >= 1"};
  return Status::Ok();
}

Clock::time_point deadlineFrom(Clock::time_point started, const VisitOrderConfig& config) {
  return started + std::chrono::duration_cast<Clock::duration>(
                       std::chrono::duration<double, std::milli>(std::min(config.time_limit_ms, 1e9)));
}

}  // namespace

double tourCost(const VisitProblem& problem, const std::vector<size_t>& order, double unreachable_penalty) {
  return CostModel(problem, unreachable_penalty).tour(order);
}

Result<VisitTour> planVisitOrder(const VisitProblem& problem, const VisitOrderConfig& config) {
  const auto started = Clock::now();
  const size_t n = problem.from_start.size();
  if (static_cast<size_t>(problem.between.rows()) != n || static_cast<size_t>(problem.between.cols()) != n) {
    return Error{"visit order: the cost matrix is " + std::to_string(problem.between.rows()) + "x" +
                 std::to_string(problem.between.cols()) + " for " + std::to_string(n) + " targets"};
  }
  if (!problem.to_end.empty() && problem.to_end.size() != n) {
    return Error{"visit order: " + std::to_string(problem.to_end.size()) + " end costs for " + std::to_string(n) +
                 " targets"};
  }
  if (auto status = checkConfig(config); !status) return Error{status.error()};
  const CostModel cost(problem, config.unreachable_penalty);

  VisitTour tour;
  std::vector<size_t> open;
  for (size_t i = 0; i < n; ++i) {
    if (std::isfinite(problem.from_start[i])) {
      open.push_back(i);
    } else {
      tour.skipped.push_back(i);
    }
  }
  // Nearest neighbour from the start (ties: the lower index).
  bool at_start = true;
  size_t last = 0;
  while (!open.empty()) {
    size_t best = 0;
    double best_cost = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < open.size(); ++k) {
      const double c = at_start ? cost.start(open[k]) : cost.between(last, open[k]);
      if (c < best_cost) {
        best_cost = c;
        best = k;
      }
    }
    last = open[best];
    at_start = false;
    tour.order.push_back(last);
    open.erase(open.begin() + best);
  }
  tour.cost = tour.nearest_neighbour_cost = cost.tour(tour.order);

  const bool timed_out = !localSearch(
      tour.order, tour.cost, [&](const std::vector<size_t>& o) { return cost.tour(o); }, config,
      deadlineFrom(started, config), tour.improvements);
  tour.converged = !timed_out || tour.order.size() <= 1;
  tour.elapsed_ms = std::chrono::duration<double, std::milli>(Clock::now() - started).count();
  return tour;
}

namespace {

/// Dynamic programming over the choices of a fixed target order: best[b] = the least cost of reaching node b of
/// the k-th target through the earlier targets' choices.
class ChoiceDp {
 public:
  ChoiceDp(const ClusteredVisitProblem& problem, double penalty) : p_(problem), penalty_(penalty) {}
  double cost(const std::vector<size_t>& order, std::vector<size_t>* choice) {
    if (order.empty()) {
      if (choice) choice->clear();
      return 0.0;
    }
    const size_t k_count = order.size();
    if (choice) back_.assign(k_count, {});
    best_.clear();
    for (size_t b = p_.first_node[order[0]]; b < p_.first_node[order[0] + 1]; ++b)
      best_.push_back(finite(p_.from_start[b]));
    for (size_t k = 1; k < k_count; ++k) {
      const size_t prev0 = p_.first_node[order[k - 1]], prev1 = p_.first_node[order[k - 1] + 1];
      const size_t cur0 = p_.first_node[order[k]], cur1 = p_.first_node[order[k] + 1];
      next_.assign(cur1 - cur0, std::numeric_limits<double>::infinity());
      if (choice) back_[k].assign(cur1 - cur0, 0);
      for (size_t b = cur0; b < cur1; ++b) {
        double& v = next_[b - cur0];
        for (size_t a = prev0; a < prev1; ++a) {
          const double c = best_[a - prev0] + finite(p_.between(a, b));
          if (c < v) {
            v = c;
            if (choice) back_[k][b - cur0] = a - prev0;
          }
        }
      }
      best_.swap(next_);
    }
    const size_t last0 = p_.first_node[order.back()];
    double total = std::numeric_limits<double>::infinity();
    size_t arg = 0;
    for (size_t b = 0; b < best_.size(); ++b) {
      const double c = best_[b] + (p_.to_end.empty() ? 0.0 : finite(p_.to_end[last0 + b]));
      if (c < total) {
        total = c;
        arg = b;
      }
    }
    if (choice) {
      choice->assign(k_count, 0);
      for (size_t k = k_count; k-- > 0;) {
        (*choice)[k] = p_.first_node[order[k]] + arg;
        if (k > 0) arg = back_[k][arg];
      }
    }
    return total;
  }

 private:
  double finite(double c) const { return std::isfinite(c) ? c : penalty_; }
  const ClusteredVisitProblem& p_;
  double penalty_;
  std::vector<double> best_, next_;
  std::vector<std::vector<size_t>> back_;
};

Status checkClustered(const ClusteredVisitProblem& p) {
  if (p.first_node.empty()) {
    if (!p.from_start.empty() || p.between.size() != 0 || !p.to_end.empty()) {
      return Error{"visit order: nodes without targets (first_node is empty)"};
    }
    return Status::Ok();
  }
  if (p.first_node.front() != 0) return Error{"visit order: first_node must start at 0"};
  for (size_t i = 1; i < p.first_node.size(); ++i) {
    if (p.first_node[i] < p.first_node[i - 1]) return Error{"visit order: first_node must not decrease"};
  }
  const size_t nodes = p.first_node.back();
  if (p.from_start.size() != nodes) {
    return Error{"visit order: " + std::to_string(p.from_start.size()) + " start costs for " + std::to_string(nodes) +
                 " nodes"};
  }
  if (static_cast<size_t>(p.between.rows()) != nodes || static_cast<size_t>(p.between.cols()) != nodes) {
    return Error{"visit order: the cost matrix is " + std::to_string(p.between.rows()) + "x" +
                 std::to_string(p.between.cols()) + " for " + std::to_string(nodes) + " nodes"};
  }
  if (!p.to_end.empty() && p.to_end.size() != nodes) {
    return Error{"visit order: " + std::to_string(p.to_end.size()) + " end costs for " + std::to_string(nodes) +
                 " nodes"};
  }
  return Status::Ok();
}

}  // namespace

double clusteredTourCost(const ClusteredVisitProblem& problem, const std::vector<size_t>& order,
                         std::vector<size_t>* choice, double unreachable_penalty) {
  return ChoiceDp(problem, unreachable_penalty).cost(order, choice);
}

Result<ClusteredVisitTour> planClusteredVisitOrder(const ClusteredVisitProblem& problem,
                                                   const VisitOrderConfig& config) {
  const auto started = Clock::now();
  if (auto status = checkClustered(problem); !status) return Error{status.error()};
  if (auto status = checkConfig(config); !status) return Error{status.error()};
  const size_t n = problem.targets();
  const auto finite = [&](double c) { return std::isfinite(c) ? c : config.unreachable_penalty; };
  ClusteredVisitTour tour;
  std::vector<size_t> open;
  for (size_t i = 0; i < n; ++i) {
    bool reachable = false;
    for (size_t b = problem.first_node[i]; b < problem.first_node[i + 1]; ++b) {
      reachable = reachable || std::isfinite(problem.from_start[b]);
    }
    (reachable ? open : tour.skipped).push_back(i);
  }
  // Nearest neighbour over nodes: from the current node to the cheapest node of a target not yet visited.
  bool at_start = true;
  size_t last_node = 0;
  while (!open.empty()) {
    size_t best_k = 0, best_node = 0;
    double best_cost = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < open.size(); ++k) {
      for (size_t b = problem.first_node[open[k]]; b < problem.first_node[open[k] + 1]; ++b) {
        const double c = at_start ? finite(problem.from_start[b]) : finite(problem.between(last_node, b));
        if (c < best_cost) {
          best_cost = c;
          best_k = k;
          best_node = b;
        }
      }
    }
    tour.order.push_back(open[best_k]);
    last_node = best_node;
    at_start = false;
    open.erase(open.begin() + best_k);
  }
  ChoiceDp dp(problem, config.unreachable_penalty);
  tour.cost = tour.nearest_neighbour_cost = dp.cost(tour.order, nullptr);
  const bool converged = localSearch(
      tour.order, tour.cost, [&](const std::vector<size_t>& o) { return dp.cost(o, nullptr); }, config,
      deadlineFrom(started, config), tour.improvements);
  tour.cost = dp.cost(tour.order, &tour.choice);
  tour.converged = converged || tour.order.size() <= 1;
  tour.elapsed_ms = std::chrono::duration<double, std::milli>(Clock::now() - started).count();
  return tour;
}

Result<VisitOrderKind> visitOrderFromString(const std::string& name) {
  if (name == "paper") return VisitOrderKind::kPaper;
  if (name == "shortest") return VisitOrderKind::kShortest;
  return Error{"unknown visit order '" + name + "' (expected paper or shortest)"};
}

const char* toString(VisitOrderKind kind) { return kind == VisitOrderKind::kPaper ? "paper" : "shortest"; }

}  // namespace leaf_probe
