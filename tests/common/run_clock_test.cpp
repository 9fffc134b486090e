#include "common/run_clock.hpp"

#include <thread>

#include <catch2/catch.hpp>

using namespace fizzy;

TEST_CASE("run clock: carries earlier sessions' wall time", "[common][clock]") {
  const RunClock clock(100.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const double session = clock.session();
  CHECK(session >= 0.019);
  CHECK(clock.before() == 100.0);
  CHECK(clock.total() >= 100.0 + session);
  const auto t0 = Clock::now();
  CHECK(seconds_since(t0) >= 0.0);
}
