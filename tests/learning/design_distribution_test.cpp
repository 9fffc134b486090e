#include "learning/design_distribution.hpp"

#include <cmath>
#include <numeric>

#include <catch2/catch.hpp>

#include "common/error.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;
using namespace fizzy::learning;

namespace {

double distance(const DesignParams& a, const DesignParams& b) {
  double s = 0.0;
  for (int k = 0; k < kNumDesignParams; ++k) s += (a[k] - b[k]) * (a[k] - b[k]);
  return std::sqrt(s);
}

// n samples of the distribution scored by `f` on the box point.
template <class F>
std::vector<DesignSample> batch(const DesignDistribution& d, Rng& rng, int n, F f) {
  std::vector<DesignSample> out;
  for (int i = 0; i < n; ++i) {
    DesignSample s;
    const DesignParams z = d.sample(rng, &s.eps);
    s.ret = f(z);
    out.push_back(s);
  }
  return out;
}

}  // namespace

TEST_CASE("Rank utilities: ties share their rank, zero mean, unit variance", "[learning][codesign]") {
  const std::vector<double> u = rank_utilities({3.0, -1.0, 3.0, 10.0, 0.5});
  REQUIRE(u.size() == 5);
  CHECK(u[0] == u[2]);                // tie
  CHECK(u[1] < u[4]);
  CHECK(u[4] < u[0]);
  CHECK(u[0] < u[3]);
  const double mean = std::accumulate(u.begin(), u.end(), 0.0) / 5.0;
  double var = 0.0;
  for (double x : u) var += (x - mean) * (x - mean) / 5.0;
  CHECK(std::abs(mean) < test::kAlgebraAbs);
  // Scaled by the spread of the tie-averaged ranks themselves: unit variance exactly.
  CHECK(std::abs(var - 1.0) < test::kAlgebraAbs);
  for (double x : rank_utilities({2.0, 2.0, 2.0})) CHECK(x == 0.0);
  CHECK(rank_utilities({1.0}) == std::vector<double>{0.0});
}

TEST_CASE("Design distribution: the update moves the mode toward a better design", "[learning][codesign]") {
  DesignDistributionOptions o;
  o.sigma0 = 0.1;
  o.batch_episodes = 64;
  const DesignParams start = {0.3, 0.3, 0.3, 0.3, 0.3, 0.3};
  const DesignParams best = {0.7, 0.5, 0.2, 0.6, 0.4, 0.8};
  // A toy return with its maximum at `best`, plus noise as large as its spread: the rank
  // utilities must find the signal anyway.
  Rng noise(5);
  auto toy = [&](const DesignParams& z) { return -distance(z, best) + 0.05 * noise.normal(); };
  DesignDistribution d(o, start);
  Rng rng(1);
  const double d0 = distance(d.mode(), best);
  for (int u = 0; u < 200; ++u) d.update(batch(d, rng, 64, toy));
  CHECK(d.updates() == 200);
  CHECK(distance(d.mode(), best) < 0.25 * d0);
  // With a zero rate nothing moves; equal returns carry no information either.
  DesignDistribution still(o, start);
  still.update(batch(still, rng, 64, toy), 0.0);
  CHECK(still.mean() == DesignDistribution(o, start).mean());
  still.update(batch(still, rng, 64, [](const DesignParams&) { return 1.0; }));
  CHECK(still.mean() == DesignDistribution(o, start).mean());
  CHECK(still.sigma() == DesignDistribution(o, start).sigma());
}

TEST_CASE("Design distribution: the mean step follows the gradient of a linear return", "[learning][codesign]") {
  // Inside the box R = cᵀz, so ∇_μ E[R] = c: the natural-gradient step σ ⊙ mean(A ε) must point
  // along σ ⊙ c (rank utilities preserve the direction's sign pattern and, for a Gaussian
  // linear return, the direction itself up to sampling error).
  DesignDistributionOptions o;
  o.sigma0 = 0.05;
  o.mean_rate = 1.0;
  o.sigma_rate = 0.0;
  const DesignParams start = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
  const DesignParams c = {1.0, -2.0, 0.5, 0.0, 3.0, -1.0};
  DesignDistribution d(o, start);
  Rng rng(3);
  d.update(batch(d, rng, 20000, [&](const DesignParams& z) {
    double r = 0.0;
    for (int k = 0; k < kNumDesignParams; ++k) r += c[k] * z[k];
    return r;
  }));
  double dot = 0.0, nstep = 0.0, nc = 0.0;
  for (int k = 0; k < kNumDesignParams; ++k) {
    const double step = d.mean()[k] - start[k];
    dot += step * c[k];
    nstep += step * step;
    nc += c[k] * c[k];
  }
  CHECK(dot / std::sqrt(nstep * nc) > test::kLinearStepCosineMin);
  CHECK(d.sigma() == DesignDistribution(o, start).sigma());
}

TEST_CASE("Design distribution: sampling is seeded, JSON round trip is exact, bad fields are named",
          "[learning][codesign]") {
  DesignDistributionOptions o;
  DesignDistribution d(o, {0.1, 0.9, 0.5, 0.0, 1.0, 0.4});
  Rng a(9), b(9);
  DesignParams ea{}, eb{};
  for (int i = 0; i < 10; ++i) {
    const DesignParams za = d.sample(a, &ea), zb = d.sample(b, &eb);
    CHECK(za == zb);
    CHECK(ea == eb);
    for (double x : za) CHECK((x >= 0.0 && x <= 1.0));
  }
  Rng rng(2);
  d.update(batch(d, rng, 64, [](const DesignParams& z) { return z[0] - z[1]; }));
  const DesignDistribution e = DesignDistribution::FromJson(d.ToJson());
  CHECK(e.mean() == d.mean());
  CHECK(e.sigma() == d.sigma());
  CHECK(e.updates() == d.updates());
  CHECK(e.ToJson() == d.ToJson());

  nlohmann::json bad = d.ToJson();
  bad["options"]["sigma0"] = -1.0;
  CHECK_THROWS_AS(DesignDistribution::FromJson(bad), InputError);
  bad = d.ToJson();
  bad["mean"][2] = 1.5;
  CHECK_THROWS_WITH(DesignDistribution::FromJson(bad), Catch::Contains("mean"));
  bad = d.ToJson();
  bad["options"]["unknown"] = 1;
  CHECK_THROWS_AS(DesignDistribution::FromJson(bad), InputError);
  DesignDistributionOptions w;
  w.batch_episodes = 1;
  std::string why;
  CHECK_FALSE(w.IsValid(&why));
  CHECK(why.find("batch_episodes") != std::string::npos);
}
