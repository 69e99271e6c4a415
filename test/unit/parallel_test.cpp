// common/parallel.h: every index exactly once, on the workers it names, chunked or not, with progress that only rises
// and ends at (n, n); a per-worker scratch gives the same result as one thread.
#include <gtest/gtest.h>

#include <mutex>
#include <numeric>
#include <set>
#include <thread>
#include <vector>

#include "leaf_probe/common/parallel.h"

namespace leaf_probe {
namespace {

TEST(Parallel, WorkerCountIsBoundedByItemsAndThreads) {
  EXPECT_EQ(workerCount(0, 4), 1u);
  EXPECT_EQ(workerCount(3, 8), 3u);
  EXPECT_EQ(workerCount(100, 4), 4u);
  EXPECT_EQ(workerCount(100, 0), 1u);
  EXPECT_EQ(workerCount(100, -2), 1u);
}

TEST(Parallel, EveryIndexOnceOnANamedWorker) {
  for (const int threads : {1, 2, 5}) {
    for (const size_t chunk : {size_t{1}, size_t{7}, size_t{1000}}) {
      const size_t n = 997;
      std::vector<std::atomic<int>> seen(n);
      const size_t workers = workerCount(n, threads);
      std::vector<std::atomic<int>> per_worker(workers);
      parallelForWorkers(
          n, threads,
          [&](size_t worker, size_t i) {
            ASSERT_LT(worker, workers);
            ++seen[i];
            ++per_worker[worker];
          },
          chunk);
      for (size_t i = 0; i < n; ++i) EXPECT_EQ(seen[i].load(), 1) << "index " << i << ", " << threads << " threads";
      int total = 0;
      for (auto& c : per_worker) total += c.load();
      EXPECT_EQ(total, static_cast<int>(n));
    }
  }
}

TEST(Parallel, PerWorkerScratchGivesTheOneThreadResult) {
  // Each item writes its own slot through its worker's scratch buffer, as the roadmap's edge sweeps do.
  const size_t n = 5000;
  auto run = [&](int threads) {
    std::vector<std::vector<int>> scratch(workerCount(n, threads));
    std::vector<long> out(n);
    parallelForWorkers(
        n, threads,
        [&](size_t worker, size_t i) {
          std::vector<int>& s = scratch[worker];
          s.assign(i % 13 + 1, static_cast<int>(i));
          out[i] = std::accumulate(s.begin(), s.end(), 0L);
        },
        16);
    return out;
  };
  EXPECT_EQ(run(1), run(4));
}

TEST(Parallel, ProgressRisesAndEndsAtTheTotal) {
  for (const int threads : {1, 3}) {
    const size_t n = 200;
    std::mutex m;
    std::vector<std::pair<size_t, size_t>> calls;
    std::vector<std::atomic<int>> seen(n);
    // The items wait for a report made while they run, so the test does not depend on the scheduler's timing.
    std::atomic<bool> reported_running{false};
    parallelForWorkers(
        n, threads,
        [&](size_t, size_t i) {
          while (!reported_running.load()) std::this_thread::sleep_for(std::chrono::microseconds(100));
          ++seen[i];
        },
        4,
        [&](size_t done, size_t total) {
          std::lock_guard<std::mutex> lock(m);
          calls.emplace_back(done, total);
          if (done < total) reported_running = true;
        },
        std::chrono::milliseconds(2));
    for (size_t i = 0; i < n; ++i) EXPECT_EQ(seen[i].load(), 1);
    ASSERT_GE(calls.size(), 2u) << "a report while running and the last one";
    EXPECT_EQ(calls.back(), std::make_pair(n, n));
    for (size_t k = 0; k < calls.size(); ++k) {
      EXPECT_EQ(calls[k].second, n);
      EXPECT_LE(calls[k].first, n);
      if (k > 0) {
        EXPECT_GE(calls[k].first, calls[k - 1].first);
      }
    }
  }
}

TEST(Parallel, ParallelForVisitsEveryIndex) {
  const size_t n = 321;
  std::vector<std::atomic<int>> seen(n);
  parallelFor(n, 3, [&](size_t i) { ++seen[i]; });
  for (size_t i = 0; i < n; ++i) EXPECT_EQ(seen[i].load(), 1);
  parallelFor(0, 3, [&](size_t) { FAIL() << "no items"; });
}

}  // namespace
}  // namespace leaf_probe
