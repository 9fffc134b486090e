// common/parallel.hpp: every index runs once on one of the workers, results are the same for
// any thread count, and the first exception of a job reaches the caller.
#include <catch2/catch.hpp>

#include <atomic>
#include <stdexcept>
#include <vector>

#include "common/parallel.hpp"
#include "common/random.hpp"

using namespace fizzy;

namespace {
// Job i draws from its own stream (as the trial loops do): a pure function of i.
std::vector<double> draws(long n, int threads) {
  std::vector<double> out(n);
  parallel_for(n, threads, [&](long i, int) {
    Rng r(derive_seed(1, static_cast<std::uint64_t>(i)));
    out[i] = r.normal();
  });
  return out;
}
}  // namespace

TEST_CASE("parallel_for runs each index once and gives the same results for any thread count",
          "[common][parallel]") {
  const long n = 257;
  std::vector<std::atomic<int>> runs(n);
  std::vector<std::atomic<int>> worker_seen(3);
  parallel_for(n, 3, [&](long i, int worker) {
    runs[i].fetch_add(1);
    REQUIRE((worker >= 0 && worker < 3));
    worker_seen[worker].store(1);
  });
  for (long i = 0; i < n; ++i) REQUIRE(runs[i].load() == 1);
  CHECK(draws(n, 1) == draws(n, 2));
  CHECK(draws(n, 1) == draws(n, 7));
  // Nothing to do, and more threads than jobs.
  parallel_for(0, 4, [](long, int) { FAIL("no job expected"); });
  std::atomic<int> count{0};
  parallel_for(2, 16, [&](long, int) { count.fetch_add(1); });
  CHECK(count.load() == 2);
  CHECK(resolve_threads(3) == 3);
  CHECK(resolve_threads(0) >= 1);
}

TEST_CASE("parallel_for rethrows a job's exception after the workers stop", "[common][parallel]") {
  for (int threads : {1, 4}) {
    std::atomic<long> after{0};
    CHECK_THROWS_WITH(parallel_for(1000, threads,
                                   [&](long i, int) {
                                     if (i == 10) throw std::runtime_error("job 10 failed");
                                     if (i > 10) after.fetch_add(1);
                                   }),
                      "job 10 failed");
    // The remaining jobs are abandoned once one failed (at most the ones already started).
    CHECK(after.load() < 1000 - 11);
  }
}
