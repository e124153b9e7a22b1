// Deterministic parallel loops: work items are claimed dynamically, but each
// item writes only its own outputs, so results never depend on the thread count
// or the schedule (docs/reliability.md, "Determinism").
#pragma once

#include <algorithm>
#include <atomic>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace cpsim {

// Number of threads to use for `requested` (0 = all hardware threads).
inline int ResolveThreads(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw == 0 ? 1 : static_cast<int>(hw);
}

// Calls fn(i) for i in [0, n) on `threads` threads. If items throw, the
// exception of the lowest failing index is rethrown on the calling thread after
// all threads stop, whatever the thread count or schedule: items are claimed in
// increasing order, so every lower index was claimed before a failure and runs
// to its end, and a bad input is reported by the same one line every time.
inline void ParallelFor(long long n, int threads, const std::function<void(long long)>& fn) {
  threads =
      std::max(1, std::min<int>(ResolveThreads(threads), static_cast<int>(std::min<long long>(n, 1 << 20))));
  if (n <= 0) return;
  if (threads == 1) {
    for (long long i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<long long> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  long long error_index = n;
  std::mutex error_mutex;
  auto worker = [&] {
    while (!failed.load(std::memory_order_relaxed)) {
      const long long i = next.fetch_add(1, std::memory_order_relaxed);
      if (i >= n) break;
      try {
        fn(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (i < error_index) {
          error_index = i;
          error = std::current_exception();
        }
        failed = true;
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<size_t>(threads - 1));
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace cpsim
