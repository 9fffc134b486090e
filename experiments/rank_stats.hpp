#pragma once
// Rank agreement between two scorings of the same designs (issue 12 §3), with bootstrap
// intervals. Hand-written (about 80 lines) because Debian has no C++ library with Kendall's
// τ-b; the values are checked in tests/experiments/rank_stats_test.cpp against SciPy's
// spearmanr / kendalltau (scipy 1.10, python3-scipy), with the numbers and their source.
//
//   ranks: average ranks of tied values (1-based), as scipy.stats.rankdata
//   Spearman ρ = Pearson correlation of the two rank vectors (ties: average ranks)
//   Kendall τ_b = (n_c − n_d) / √((n_0 − n_1)(n_0 − n_2)), n_0 = n(n−1)/2, n_1, n_2 the
//                 pairs tied in x, in y (scipy's default variant)
//   bootstrap: B resamples of the designs with replacement (seeded), the statistic on each,
//              the 2.5 and 97.5 percentiles (numpy's linear interpolation); resamples where
//              it is undefined (a constant sample) are skipped and counted.
#include <cstdint>
#include <functional>
#include <vector>

namespace fizzy::experiments {

std::vector<double> average_ranks(const std::vector<double>& x);
double spearman(const std::vector<double>& x, const std::vector<double>& y);  // NaN if undefined
double kendall_tau_b(const std::vector<double>& x, const std::vector<double>& y);

struct Interval {
  double estimate = 0.0, low = 0.0, high = 0.0;
  int resamples = 0;  // resamples where the statistic was defined
};
Interval bootstrap_interval(const std::vector<double>& x, const std::vector<double>& y,
                            const std::function<double(const std::vector<double>&, const std::vector<double>&)>& stat,
                            int resamples, std::uint64_t seed);

// Indices of the k lowest values (ties broken by index), ascending by value.
std::vector<int> lowest_k(const std::vector<double>& x, int k);
// |lowest_k(x, k) ∩ lowest_k(y, k)| / k.
double top_overlap(const std::vector<double>& x, const std::vector<double>& y, int k);

}  // namespace fizzy::experiments
