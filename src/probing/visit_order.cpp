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
  if (!(config.time_limit_ms >= 0.0)) return Error{"visit order: the time limit must be >= 0 ms"};
  if (config.max_segment_length < 1) return Error{"visit order: max_segment_length must be >= 1"};
  const auto deadline = started + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double, std::milli>(std::min(config.time_limit_ms, 1e9)));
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

  // Local search, first improvement, until a full round finds nothing or the time is up. Every candidate is
  // priced in full (tours are tens of targets; costs may be asymmetric).
  std::vector<size_t>& t = tour.order;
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
        const double c = cost.tour(candidate);
        if (c < tour.cost - kMinGain) {
          t.swap(candidate);
          tour.cost = c;
          ++tour.improvements;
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
            const double c = cost.tour(candidate);
            if (c < tour.cost - kMinGain) {
              t.swap(candidate);
              tour.cost = c;
              ++tour.improvements;
              improved = true;
            }
            if (out_of_time()) break;
          }
        }
      }
    }
  }
  tour.converged = !timed_out || m <= 1;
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
