#pragma once
// Persistent worker pool for the vectorized environments. A rollout calls parallel_for
// once per environment tick (thousands of times a second for Pendulum), so the workers
// are started once and woken per call instead of spawned per call (common/parallel.hpp
// spawns per call, which is right for long evaluation jobs, not for 50 µs ticks).
// Job i must write only its own slots: results never depend on the thread count.
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace fizzy::learning {

class ThreadPool {
 public:
  // threads <= 1: every job runs on the calling thread.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }
  // Runs fn(i) for i in [0, n); the caller's thread takes part. Rethrows the first
  // exception of any job after all jobs stopped.
  void parallel_for(int n, const std::function<void(int)>& fn);
  // Runs a() and b() concurrently (on one thread, a then b). They must not share writes.
  template <class A, class B>
  void both(A&& a, B&& b) {
    parallel_for(2, [&](int i) {
      if (i == 0) {
        a();
      } else {
        b();
      }
    });
  }

 private:
  void worker_loop();
  void run_jobs();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, finished_;
  const std::function<void(int)>* job_ = nullptr;
  int n_ = 0;
  int next_ = 0;
  int active_ = 0;                 // workers still inside the current generation
  std::uint64_t generation_ = 0;   // bumped per parallel_for call
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace fizzy::learning
