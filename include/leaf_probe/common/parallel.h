// One parallel-for for the core's loops over independent items (segmentation blocks, neighbour lists, the leaf
// tracker's coarse turns, the roadmap's edge sweeps, the simulated Kinect's rows): workers take the next items from a
// shared counter, the calling thread works too (or reports progress), and the loop returns when every index is done.
// What each index writes must not overlap, and then the result does not depend on the thread count.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <thread>
#include <vector>

namespace leaf_probe {

/// `configured` threads when > 0; otherwise one per core.
inline int threadCount(int configured) {
  if (configured > 0) return configured;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

/// How many workers a loop over n items on up to `threads` threads uses: size per-worker scratch with it.
inline size_t workerCount(size_t n, int threads) {
  return std::max<size_t>(1, std::min<size_t>(n, static_cast<size_t>(std::max(1, threads))));
}

/// Called with (items done, items in all) while a loop runs.
using ParallelProgress = std::function<void(size_t done, size_t total)>;

/// fn(worker, i) for every i in [0, n), where `worker` in [0, workerCount(n, threads)) names the thread running it, for
/// per-thread scratch. Workers take `chunk` items at a time. With `progress`, the calling thread takes no items: it
/// calls progress(done, n) every `period` while the workers run, and once more with (n, n) at the end.
template <typename Fn>
void parallelForWorkers(size_t n, int threads, Fn fn, size_t chunk = 1, const ParallelProgress& progress = {},
                        std::chrono::milliseconds period = std::chrono::milliseconds(200)) {
  const size_t workers = workerCount(n, threads);
  chunk = std::max<size_t>(1, chunk);
  if (workers <= 1 && !progress) {
    for (size_t i = 0; i < n; ++i) fn(size_t{0}, i);
    return;
  }
  std::atomic<size_t> next{0}, done{0};
  auto work = [&](size_t worker) {
    for (;;) {
      const size_t begin = next.fetch_add(chunk);
      if (begin >= n) break;
      const size_t end = std::min(n, begin + chunk);
      for (size_t i = begin; i < end; ++i) fn(worker, i);
      done.fetch_add(end - begin);
    }
  };
  std::vector<std::thread> pool;
  const size_t spawned = progress ? workers : workers - 1;
  pool.reserve(spawned);
  for (size_t w = 0; w < spawned; ++w) pool.emplace_back(work, w);
  if (progress) {
    while (done.load() < n) {
      progress(done.load(), n);
      std::this_thread::sleep_for(period);
    }
  } else {
    work(workers - 1);
  }
  for (auto& t : pool) t.join();
  if (progress) progress(n, n);
}

/// fn(i) for every i in [0, n), on up to `threads` threads (1 or less: in order on the calling thread).
template <typename Fn>
void parallelFor(size_t n, int threads, Fn fn) {
  parallelForWorkers(n, threads, [&fn](size_t, size_t i) { fn(i); });
}

}  // namespace leaf_probe
