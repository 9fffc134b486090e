#include "experiments/rank_stats.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "common/random.hpp"
#include "controllers/evaluation.hpp"

namespace fizzy::experiments {

std::vector<double> average_ranks(const std::vector<double>& x) {
  const std::size_t n = x.size();
  std::vector<std::size_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return x[a] < x[b]; });
  std::vector<double> r(n);
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j + 1 < n && x[idx[j + 1]] == x[idx[i]]) ++j;
    // Positions i..j (0-based) share the mean of ranks i+1..j+1.
    const double rank = 0.5 * static_cast<double>(i + j) + 1.0;
    for (std::size_t k = i; k <= j; ++k) r[idx[k]] = rank;
    i = j + 1;
  }
  return r;
}

double spearman(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) throw std::invalid_argument("spearman: sizes differ");
  const std::vector<double> rx = average_ranks(x), ry = average_ranks(y);
  const double n = static_cast<double>(x.size());
  const double mx = std::accumulate(rx.begin(), rx.end(), 0.0) / n;
  const double my = std::accumulate(ry.begin(), ry.end(), 0.0) / n;
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < rx.size(); ++i) {
    sxy += (rx[i] - mx) * (ry[i] - my);
    sxx += (rx[i] - mx) * (rx[i] - mx);
    syy += (ry[i] - my) * (ry[i] - my);
  }
  if (!(sxx > 0 && syy > 0)) return std::nan("");
  return sxy / std::sqrt(sxx * syy);
}

double kendall_tau_b(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) throw std::invalid_argument("kendall: sizes differ");
  const std::size_t n = x.size();
  double nc = 0, nd = 0, tx = 0, ty = 0;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const double dx = x[i] - x[j], dy = y[i] - y[j];
      if (dx == 0 && dy == 0) {
        ++tx;
        ++ty;
      } else if (dx == 0) {
        ++tx;
      } else if (dy == 0) {
        ++ty;
      } else if ((dx > 0) == (dy > 0)) {
        ++nc;
      } else {
        ++nd;
      }
    }
  }
  const double n0 = 0.5 * static_cast<double>(n) * static_cast<double>(n - 1);
  const double den = std::sqrt((n0 - tx) * (n0 - ty));
  if (!(den > 0)) return std::nan("");
  return (nc - nd) / den;
}

Interval bootstrap_interval(const std::vector<double>& x, const std::vector<double>& y,
                            const std::function<double(const std::vector<double>&, const std::vector<double>&)>& stat,
                            int resamples, std::uint64_t seed) {
  Interval out;
  out.estimate = stat(x, y);
  Rng rng(seed);
  const std::size_t n = x.size();
  std::vector<double> values, bx(n), by(n);
  for (int b = 0; b < resamples; ++b) {
    for (std::size_t i = 0; i < n; ++i) {
      const auto k = static_cast<std::size_t>(rng.uniform() * static_cast<double>(n));
      bx[i] = x[std::min(k, n - 1)];
      by[i] = y[std::min(k, n - 1)];
    }
    const double s = stat(bx, by);
    if (std::isfinite(s)) values.push_back(s);
  }
  out.resamples = static_cast<int>(values.size());
  if (values.empty()) {
    out.low = out.high = std::nan("");
  } else {
    out.low = percentile(values, 2.5);
    out.high = percentile(values, 97.5);
  }
  return out;
}

std::vector<int> lowest_k(const std::vector<double>& x, int k) {
  std::vector<int> idx(x.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) { return x[a] < x[b]; });
  idx.resize(static_cast<std::size_t>(std::clamp<int>(k, 0, static_cast<int>(x.size()))));
  return idx;
}

double top_overlap(const std::vector<double>& x, const std::vector<double>& y, int k) {
  if (k < 1) return std::nan("");
  std::vector<int> a = lowest_k(x, k), b = lowest_k(y, k);
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  std::vector<int> both;
  std::set_intersection(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(both));
  return static_cast<double>(both.size()) / static_cast<double>(k);
}

}  // namespace fizzy::experiments
