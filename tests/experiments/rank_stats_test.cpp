#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "experiments/rank_stats.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy::experiments;

namespace {
// Ties in both samples (2.0 twice and 20.0 twice in x, 4.0 twice in y).
const std::vector<double> kX = {3.1, 2.0, 5.5, 2.0, 7.25, 1.0, 4.4, 20.0, 20.0, 6.0};
const std::vector<double> kY = {2.5, 1.5, 9.0, 3.0, 4.0, 0.5, 4.0, 18.0, 11.0, 7.5};
}  // namespace

TEST_CASE("Rank statistics agree with SciPy", "[experiments][stats]") {
  // Independent values: SciPy 1.10.1 (python3-scipy), scipy.stats.rankdata / spearmanr /
  // kendalltau (variant 'b') on kX, kY.
  const std::vector<double> scipy_ranks = {4.0, 2.5, 6.0, 2.5, 8.0, 1.0, 5.0, 9.5, 9.5, 7.0};
  CHECK(average_ranks(kX) == scipy_ranks);
  CHECK(spearman(kX, kY) == Approx(0.9113192460482037).epsilon(fizzy::test::kRoundoffRel));
  CHECK(kendall_tau_b(kX, kY) == Approx(0.7816608327818949).epsilon(fizzy::test::kRoundoffRel));
}

TEST_CASE("Rank statistics: invariants and degenerate samples", "[experiments][stats]") {
  std::vector<double> rev(kX.rbegin(), kX.rend());
  // Perfect agreement with itself, perfect disagreement with its negation.
  CHECK(spearman(kX, kX) == Approx(1.0));
  std::vector<double> neg;
  for (double v : kX) neg.push_back(-v);
  CHECK(spearman(kX, neg) == Approx(-1.0));
  CHECK(kendall_tau_b(kX, neg) == Approx(-1.0));
  // Monotone transforms change nothing.
  std::vector<double> cube;
  for (double v : kY) cube.push_back(v * v * v + 1.0);
  CHECK(spearman(kX, cube) == spearman(kX, kY));
  CHECK(kendall_tau_b(kX, cube) == kendall_tau_b(kX, kY));
  // Constant sample: undefined.
  CHECK(std::isnan(spearman(kX, std::vector<double>(kX.size(), 20.0))));
  CHECK(std::isnan(kendall_tau_b(kX, std::vector<double>(kX.size(), 20.0))));
}

TEST_CASE("Bootstrap interval brackets the estimate and is seeded", "[experiments][stats]") {
  const Interval a = bootstrap_interval(kX, kY, spearman, 500, 3);
  const Interval b = bootstrap_interval(kX, kY, spearman, 500, 3);
  CHECK(a.estimate == spearman(kX, kY));
  CHECK(a.low <= a.estimate);
  CHECK(a.high >= a.estimate);
  CHECK(a.high <= 1.0);
  CHECK(a.low == b.low);
  CHECK(a.high == b.high);
  CHECK(a.resamples > 450);  // a few resamples may draw one design only (undefined)
}

TEST_CASE("Top-k overlap and lowest_k", "[experiments][stats]") {
  CHECK(lowest_k(kX, 3) == std::vector<int>{5, 1, 3});
  CHECK(top_overlap(kX, kX, 4) == 1.0);
  // Lowest 2 of x: {5, 1}; of y: {5, 1}.
  CHECK(top_overlap(kX, kY, 2) == 1.0);
  // Lowest 3 of y: {5, 1, 0}; of x: {5, 1, 3} → 2 of 3.
  CHECK(top_overlap(kX, kY, 3) == Approx(2.0 / 3.0));
}
