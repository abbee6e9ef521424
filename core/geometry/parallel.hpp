// Splitting a loop over [0, n) into contiguous chunks, one std::thread each (the calling
// thread takes the first). Chunk boundaries depend on the thread count, so callers keep their
// results independent of it.
#pragma once

#include <algorithm>
#include <thread>
#include <vector>

namespace rayonet {

// num_threads 0 means every hardware thread; never more threads than items.
inline int resolve_threads(int num_threads, int n) {
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, std::min(num_threads > 0 ? num_threads : hw, n));
}

// Runs fn(t, begin, end) for chunk t of resolve_threads(num_threads, n) chunks.
template <class Fn>
void parallel_chunks(int n, int num_threads, Fn fn) {
  const int threads = resolve_threads(num_threads, n);
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t)
    pool.emplace_back([&fn, t, n, threads] { fn(t, n * t / threads, n * (t + 1) / threads); });
  fn(0, 0, n / threads);
  for (std::thread& th : pool) th.join();
}

}  // namespace rayonet
