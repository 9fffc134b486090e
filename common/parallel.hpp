#pragma once
// Deterministic parallel loop: job i writes only its own result slot, so the outcome is
// independent of the thread count and of scheduling. Each worker gets its index so it can
// keep per-thread scratch (a controller, a simulator).
#include <algorithm>
#include <atomic>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace fizzy {

// 0 means "all hardware threads".
inline int resolve_threads(int threads) {
  if (threads > 0) return threads;
  return std::max(1u, std::thread::hardware_concurrency());
}

// Runs fn(i, worker) for i in [0, n) on `threads` workers. The first exception thrown by
// any job is rethrown on the calling thread after all workers stop.
inline void parallel_for(long n, int threads, const std::function<void(long, int)>& fn) {
  const int nt = static_cast<int>(std::min<long>(resolve_threads(threads), std::max(1L, n)));
  std::atomic<long> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&](int worker) {
    for (;;) {
      const long i = next.fetch_add(1);
      if (i >= n) return;
      try {
        fn(i, worker);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next.store(n);
        return;
      }
    }
  };
  if (nt == 1) {
    work(0);
  } else {
    std::vector<std::thread> pool;
    for (int w = 0; w < nt; ++w) pool.emplace_back(work, w);
    for (auto& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace fizzy
