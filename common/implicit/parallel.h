// File: parallel.h
//
// A small blocking parallel-for over an index range for common/implicit (fitting the
// partition-of-unity leaves, batched evaluation, grid sampling). Work is handed out in
// chunks from an atomic counter; the calling thread takes part.
#ifndef LIGHTBONE_COMMON_IMPLICIT_PARALLEL_H_
#define LIGHTBONE_COMMON_IMPLICIT_PARALLEL_H_

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <functional>
#include <thread>
#include <vector>

namespace lightbone::implicit {

// Threads to use for `requested` (0 = hardware concurrency), at least 1.
inline int ResolveThreads(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw == 0 ? 1 : static_cast<int>(hw);
}

// Calls fn(begin, end) on disjoint chunks covering [0, n), on up to `threads` threads.
inline void ParallelFor(size_t n, int threads, size_t chunk,
                        const std::function<void(size_t, size_t)>& fn) {
  if (n == 0) return;
  chunk = std::max<size_t>(chunk, 1);
  const size_t chunks = (n + chunk - 1) / chunk;
  const int t = static_cast<int>(std::min<size_t>(ResolveThreads(threads), chunks));
  if (t <= 1) {
    fn(0, n);
    return;
  }
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (;;) {
      const size_t c = next.fetch_add(1);
      if (c >= chunks) return;
      const size_t b = c * chunk;
      fn(b, std::min(n, b + chunk));
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(t - 1);
  for (int i = 1; i < t; ++i) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
}

}  // namespace lightbone::implicit

#endif  // LIGHTBONE_COMMON_IMPLICIT_PARALLEL_H_
