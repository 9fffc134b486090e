#include "optimize/benchmarks.hpp"

#include <cmath>
#include <functional>
#include <stdexcept>

#include "optimize/cmaes.hpp"
#include "optimize/nlopt_adapter.hpp"

namespace fizzy::optimize {

namespace {
// Default box for NLopt benchmark runs: the BBOB search domain.
constexpr double kDefaultNloptLower = -5.0;
constexpr double kDefaultNloptUpper = 5.0;
// Default budget per dimension: far above what CMA-ES needs (≈ 600 n on the ellipsoid).
constexpr long kDefaultBudgetPerDim = 100'000;
}  // namespace

double sphere(const Eigen::VectorXd& x) { return x.squaredNorm(); }

double ellipsoid(const Eigen::VectorXd& x) {
  const long n = x.size();
  double f = 0.0;
  for (long i = 0; i < n; ++i) {
    const double e = n > 1 ? 6.0 * static_cast<double>(i) / static_cast<double>(n - 1) : 0.0;
    f += std::pow(10.0, e) * x[i] * x[i];
  }
  return f;
}

double rosenbrock(const Eigen::VectorXd& x) {
  double f = 0.0;
  for (long i = 0; i + 1 < x.size(); ++i) {
    const double a = x[i + 1] - x[i] * x[i];
    const double b = 1.0 - x[i];
    f += 100.0 * a * a + b * b;
  }
  return f;
}

bool BenchmarkOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (function != "sphere" && function != "ellipsoid" && function != "rosenbrock") {
    return fail("--benchmark must be sphere, ellipsoid or rosenbrock (got '" + function + "')");
  }
  if (dim < 1) return fail("--dim must be >= 1 (got " + std::to_string(dim) + ")");
  if (function == "rosenbrock" && dim < 2) return fail("--dim must be >= 2 for rosenbrock");
  if (!std::isfinite(target)) return fail("--target must be finite");
  if (max_evaluations < 0) return fail("--max-evaluations must be >= 1 (or 0 for the default)");
  if (algorithm != "cmaes" && !is_nlopt_algorithm(algorithm)) {
    return fail("--algorithm: unknown algorithm '" + algorithm + "'");
  }
  if (population != 0 && population < 2) return fail("--population must be >= 2");
  if (algorithm == "cmaes") {
    if (const std::string m = cmaes_memory_shortfall(dim, population); !m.empty()) return fail("--dim/--population: " + m);
  }
  if (!(sigma0 > 0.0) || !std::isfinite(sigma0)) return fail("--sigma0 must be > 0");
  if (!std::isfinite(x0)) return fail("--x0 must be finite");
  if (lower.has_value() != upper.has_value()) return fail("give both --lower and --upper or neither");
  if (lower && !(*lower < *upper)) return fail("--lower must be below --upper");
  if (lower && (x0 < *lower || x0 > *upper)) return fail("--x0 must lie within [--lower, --upper]");
  if (algorithm != "cmaes" && !lower && (x0 < kDefaultNloptLower || x0 > kDefaultNloptUpper)) {
    return fail("--x0 must lie within the NLopt default box [-5, 5]");
  }
  return true;
}

long BenchmarkOptions::budget() const {
  return max_evaluations > 0 ? max_evaluations : kDefaultBudgetPerDim * dim;
}

BenchmarkResult run_benchmark(const BenchmarkOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  const std::function<double(const Eigen::VectorXd&)> f =
      options.function == "sphere"      ? sphere
      : options.function == "ellipsoid" ? ellipsoid
                                        : rosenbrock;
  const int n = options.dim;
  const long budget = options.budget();
  BenchmarkResult result;

  if (options.algorithm == "cmaes") {
    CmaesOptions co;
    co.population = options.population;
    co.sigma0 = options.sigma0;
    co.active = options.active;
    co.seed = options.seed;
    if (options.lower) {
      co.lower.assign(n, *options.lower);
      co.upper.assign(n, *options.upper);
    }
    Cmaes es(Eigen::VectorXd::Constant(n, options.x0), co);
    while (result.evaluations < budget) {
      const std::vector<Eigen::VectorXd> xs = es.ask();
      std::vector<double> fs;
      fs.reserve(xs.size());
      for (const auto& x : xs) fs.push_back(f(x));
      es.tell(xs, fs);
      result.evaluations += static_cast<long>(xs.size());
      ++result.generations;
      if (es.state().best_f < options.target) break;
    }
    result.best_f = es.state().best_f;
    result.best_x = es.state().best_x;
  } else {
    const double lo = options.lower.value_or(kDefaultNloptLower);
    const double hi = options.upper.value_or(kDefaultNloptUpper);
    auto to_x = [&](const Eigen::VectorXd& u) {
      return Eigen::VectorXd((lo + (hi - lo) * u.array()).matrix());
    };
    NloptOptions no;
    no.algorithm = options.algorithm;
    no.max_evaluations = budget;
    no.seed = options.seed;
    no.initial_step = std::min(1.0, options.sigma0 / (hi - lo));
    no.stop_value = options.target;
    const MinimizeResult r = nlopt_minimize_unit_box(
        [&](const Eigen::VectorXd& u) { return f(to_x(u)); },
        Eigen::VectorXd::Constant(n, (options.x0 - lo) / (hi - lo)), no);
    result.evaluations = r.evaluations;
    result.best_f = r.best_f;
    result.best_x = to_x(r.best_x);
  }
  result.reached = result.best_f < options.target;
  return result;
}

}  // namespace fizzy::optimize
