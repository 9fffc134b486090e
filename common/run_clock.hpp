#pragma once
// Wall-clock helpers shared by every timed loop: seconds since a time point, and the clock
// of a run that continues over several sessions (resumed from a checkpoint).
#include <chrono>

namespace fizzy {

using Clock = std::chrono::steady_clock;

// Seconds elapsed since t0 on the monotonic clock.
inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Wall clock of a run over all its sessions: total() = seconds of earlier sessions (from
// the checkpoint) + seconds of this one.
class RunClock {
 public:
  RunClock() = default;
  explicit RunClock(double seconds_before) : before_(seconds_before) {}
  double session() const { return seconds_since(start_); }
  double before() const { return before_; }
  double total() const { return before_ + session(); }

 private:
  double before_ = 0.0;
  Clock::time_point start_ = Clock::now();
};

}  // namespace fizzy
