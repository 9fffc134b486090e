#pragma once
// Optimizer self-test on standard functions (SPEC §7, issue 5): how many evaluations CMA-ES
// (or an NLopt method) needs to bring f below a target.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace fizzy::optimize {

// f(x) = Σ x_i²
double sphere(const Eigen::VectorXd& x);
// f(x) = Σ 10^{6 (i−1)/(n−1)} x_i²  (condition number 1e6; for n = 1 the sphere)
double ellipsoid(const Eigen::VectorXd& x);
// f(x) = Σ_{i<n} 100 (x_{i+1} − x_i²)² + (1 − x_i)²  (n ≥ 2; minimum 0 at x = 1)
double rosenbrock(const Eigen::VectorXd& x);

struct BenchmarkOptions {
  std::string function = "sphere";   // sphere | ellipsoid | rosenbrock
  int dim = 10;                      // n ≥ 1 (≥ 2 for rosenbrock)
  double target = 1e-8;              // stop when f < target
  long max_evaluations = 0;          // budget; 0: the default 1e5 · n
  std::uint64_t seed = 0;
  std::string algorithm = "cmaes";   // cmaes or an NLopt name
  bool active = true;                // CMA-ES negative weights
  int population = 0;                // CMA-ES λ; 0: 4 + ⌊3 ln n⌋
  double x0 = 0.5;                   // start x0 = x0 · 1
  double sigma0 = 0.5;               // CMA-ES initial step size
  // Box bounds (same for every coordinate). CMA-ES: none unless given. NLopt needs a box and
  // works on its unit box mapped to [lower, upper]; default [−5, 5] when not given.
  std::optional<double> lower, upper;

  bool IsValid(std::string* why = nullptr) const;
  long budget() const;  // max_evaluations, or the default 1e5 · n when 0
};

struct BenchmarkResult {
  long evaluations = 0;   // evaluations spent (CMA-ES: whole generations)
  double best_f = 0.0;
  Eigen::VectorXd best_x;
  bool reached = false;   // best_f < target within the budget
  int generations = 0;    // CMA-ES generations (0 for NLopt)
};

BenchmarkResult run_benchmark(const BenchmarkOptions& options);

}  // namespace fizzy::optimize
