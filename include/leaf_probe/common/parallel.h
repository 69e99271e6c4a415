// One parallel-for for the core's loops over independent items (segmentation blocks, neighbour lists, the leaf
// tracker's coarse turns): workers take the next index from a shared counter, the calling thread works too, and
// the loop returns when every index is done. What each index writes must not overlap, and then the result does not
// depend on the thread count.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

namespace leaf_probe {

/// `configured` threads when > 0; otherwise one per core.
inline int threadCount(int configured) {
  if (configured > 0) return configured;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

/// fn(i) for every i in [0, n), on up to `threads` threads (1 or less: in order on the calling thread).
template <typename Fn>
void parallelFor(size_t n, int threads, Fn fn) {
  const size_t workers = std::min<size_t>(n, static_cast<size_t>(std::max(1, threads)));
  if (workers <= 1) {
    for (size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  pool.reserve(workers - 1);
  auto work = [&]() {
    for (size_t i = next++; i < n; i = next++) fn(i);
  };
  for (size_t w = 0; w + 1 < workers; ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
}

}  // namespace leaf_probe
