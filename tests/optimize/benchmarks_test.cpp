// Benchmark evaluation counts against the reference numbers of issue 5 (10-D, f < 1e-8,
// x0 = 0.5·1, σ0 = 0.5, λ = 10): positive-weights CMA-ES needs a median of about 1,400
// (sphere), 5,800 (ellipsoid, condition 1e6) and 5,800 (Rosenbrock); active CMA-ES less on
// the ellipsoid. Medians over kSeeds seeds.
#include "optimize/benchmarks.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

namespace fizzy::optimize {
namespace {

constexpr int kSeeds = 9;
// Allowed band around a reference median. Our medians over 11 seeds came out 13% (sphere),
// 5% (ellipsoid) and 10% (Rosenbrock) below the references, which were measured with other
// implementations (slightly different c_μ and counting); the median of 9 runs scatters by
// about ±5%. A wrong update is far outside: no rank-μ update costs ~3x on the ellipsoid, a
// broken σ control does not converge at all, mis-scaled negative weights diverge.
constexpr double kFasterFactor = 1.5;  // median may be up to 1.5x below the reference
constexpr double kSlowerFactor = 1.2;  // and at most 20% above it
// Active CMA must beat positive-only on the ellipsoid clearly (measured ratio 0.71).
constexpr double kActiveGain = 0.85;

struct Stats {
  double median_evaluations;
  int reached;
};

Stats run(const std::string& function, bool active) {
  std::vector<double> evals;
  int reached = 0;
  for (int s = 1; s <= kSeeds; ++s) {
    BenchmarkOptions o;
    o.function = function;
    o.dim = 10;
    o.target = 1e-8;
    o.seed = static_cast<std::uint64_t>(s);
    o.active = active;
    const BenchmarkResult r = run_benchmark(o);
    evals.push_back(static_cast<double>(r.evaluations));
    reached += r.reached ? 1 : 0;
  }
  std::sort(evals.begin(), evals.end());
  return {evals[kSeeds / 2], reached};
}

void check_band(double median, double reference) {
  INFO("median " << median << " vs reference " << reference);
  CHECK(median >= reference / kFasterFactor);
  CHECK(median <= reference * kSlowerFactor);
}

TEST_CASE("benchmark functions have their textbook values", "[benchmarks]") {
  CHECK(sphere(Eigen::Vector3d(1, 2, 3)) == Approx(14.0));
  CHECK(ellipsoid(Eigen::Vector3d(1, 1, 1)) == Approx(1.0 + 1e3 + 1e6));
  CHECK(rosenbrock(Eigen::VectorXd::Ones(5)) == 0.0);
  CHECK(rosenbrock(Eigen::Vector2d(0, 0)) == Approx(1.0));
  CHECK(ellipsoid(Eigen::VectorXd::Constant(1, 2.0)) == Approx(4.0));
}

TEST_CASE("benchmark options reject bad input", "[benchmarks]") {
  BenchmarkOptions o;
  std::string why;
  o.dim = 0;
  CHECK_FALSE(o.IsValid(&why));
  o = {};
  o.function = "rastrigin";
  CHECK_FALSE(o.IsValid(&why));
  o = {};
  o.algorithm = "GN_NOPE";
  CHECK_FALSE(o.IsValid(&why));
  o = {};
  o.function = "rosenbrock";
  o.dim = 1;
  CHECK_FALSE(o.IsValid(&why));
}

TEST_CASE("10-D positive-weights CMA-ES matches the reference evaluation counts", "[benchmarks]") {
  const Stats sphere_pos = run("sphere", false);
  CHECK(sphere_pos.reached == kSeeds);
  check_band(sphere_pos.median_evaluations, 1400);
  const Stats ell_pos = run("ellipsoid", false);
  CHECK(ell_pos.reached == kSeeds);
  check_band(ell_pos.median_evaluations, 5800);
  const Stats ros_pos = run("rosenbrock", false);
  // Rosenbrock in 10-D has a local minimum near x_1 = −1 that CMA-ES sometimes finds.
  CHECK(ros_pos.reached >= kSeeds - 2);
  check_band(ros_pos.median_evaluations, 5800);
}

TEST_CASE("10-D active CMA-ES beats positive weights on the ellipsoid", "[benchmarks]") {
  const Stats pos = run("ellipsoid", false);
  const Stats act = run("ellipsoid", true);
  CHECK(act.reached == kSeeds);
  CHECK(act.median_evaluations < kActiveGain * pos.median_evaluations);
  // Active weights must not hurt on the sphere.
  check_band(run("sphere", true).median_evaluations, 1400);
}

TEST_CASE("NLopt benchmark runs respect the budget and the box", "[benchmarks]") {
  BenchmarkOptions o;
  o.function = "sphere";
  o.dim = 4;
  o.target = 1e-6;
  o.algorithm = "LN_BOBYQA";
  const BenchmarkResult r = run_benchmark(o);
  CHECK(r.reached);
  CHECK(r.evaluations < 500);  // BOBYQA's quadratic model solves a sphere in a few hundred
  o.algorithm = "GN_ESCH";
  o.max_evaluations = 300;
  const BenchmarkResult e = run_benchmark(o);
  CHECK(e.evaluations == 300);
  CHECK((e.best_x.array().abs() <= 5.0).all());
}

}  // namespace
}  // namespace fizzy::optimize
