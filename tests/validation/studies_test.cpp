// The statistics behind docs/validation.md against values computed independently with SciPy
// 1.10.1 (Debian python3-scipy), the script in each comment.
#include "validation/studies.hpp"

#include <vector>

#include <catch2/catch.hpp>

#include "tests/tolerances.hpp"

using namespace fizzy;

TEST_CASE("Wilson interval matches SciPy's binomtest(...).proportion_ci(method='wilson')", "[validation][stats]") {
  // scipy.stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method='wilson'),
  // which uses z = norm.ppf(0.975) = 1.959963984540054.
  struct Case {
    long k, n;
    double lo, hi;
  };
  const Case cases[] = {{46, 100, 0.36560808309024106, 0.5573513967663178},
                        {0, 20, 0.0, 0.16112515805281935},
                        {20, 20, 0.8388748419471808, 1.0},
                        {497, 500, 0.9825097478959467, 0.9979574037280398},
                        {1, 3, 0.06149194472039626, 0.7923403991979523}};
  for (const Case& c : cases) {
    INFO(c.k << " of " << c.n);
    const Interval exact = wilson_interval(c.k, c.n, 1.959963984540054);
    CHECK(exact.lo == Approx(c.lo).margin(test::kStatsClosedFormAbs));
    CHECK(exact.hi == Approx(c.hi).margin(test::kStatsClosedFormAbs));
    // The default z = 1.96 differs from SciPy's by 3.6e-5: bounds move by less than 1e-5.
    const Interval rounded = wilson_interval(c.k, c.n);
    CHECK(rounded.lo == Approx(c.lo).margin(test::kWilsonRoundedZAbs));
    CHECK(rounded.hi == Approx(c.hi).margin(test::kWilsonRoundedZAbs));
  }
}

TEST_CASE("exact McNemar p matches SciPy's two-sided binomial test", "[validation][stats]") {
  // scipy.stats.binomtest(min(n01, n10), n01 + n10, 0.5).pvalue
  struct Case {
    long n01, n10;
    double p;
  };
  const Case cases[] = {{3, 10, 0.09228515625}, {0, 5, 0.0625}, {7, 7, 1.0}, {12, 30, 0.007915897334896727}, {1, 0, 1.0}};
  for (const Case& c : cases) {
    INFO(c.n01 << " vs " << c.n10);
    CHECK(mcnemar_exact_p(c.n01, c.n10) == Approx(c.p).epsilon(test::kStatsClosedFormRel));
    CHECK(mcnemar_exact_p(c.n10, c.n01) == Approx(c.p).epsilon(test::kStatsClosedFormRel));
  }
  CHECK(mcnemar_exact_p(0, 0) == 1.0);
}

TEST_CASE("bootstrap CIs agree with SciPy's percentile bootstrap and are exact where they must be", "[validation][stats]") {
  // x = arange(401) / 400; scipy.stats.bootstrap((x,), np.median, n_resamples=20000,
  // method='percentile', random_state=1) -> [0.45, 0.5475]. Different random streams:
  // the ends agree to the Monte Carlo error of the 2.5 / 97.5 % quantiles.
  std::vector<double> x;
  for (int i = 0; i <= 400; ++i) x.push_back(i / 400.0);
  const Interval ci = bootstrap_median_ci(x, 2000, 7);
  CHECK(ci.lo == Approx(0.45).margin(test::kBootstrapEndAbs));
  CHECK(ci.hi == Approx(0.5475).margin(test::kBootstrapEndAbs));
  CHECK(bootstrap_median_ci(x, 2000, 7).lo == ci.lo);  // seeded: reproducible
  // A constant shift: every paired resample has median(b) - median(a) = 0.1 exactly.
  std::vector<double> b;
  for (double v : x) b.push_back(v + 0.1);
  const Interval d = paired_bootstrap_median_diff(x, b, 2000, 3);
  CHECK(d.lo == Approx(0.1).margin(test::kStatsClosedFormAbs));
  CHECK(d.hi == Approx(0.1).margin(test::kStatsClosedFormAbs));
}
