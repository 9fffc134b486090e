#pragma once
// NLopt's derivative-free algorithms behind one interface: minimize f over the unit box
// [0, 1]^n within an evaluation budget. The budget is counted as for CMA-ES: every call of f
// is one evaluation, and no call is made once the budget is spent.
//
// NLopt's random numbers come from one process-wide generator; it is seeded with
// nlopt::srand(seed) at the start of every run, so a run is reproducible from its seed, but two
// NLopt runs must not execute concurrently in one process.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace fizzy::optimize {

using ScalarObjective = std::function<double(const Eigen::VectorXd& u)>;

struct NloptOptions {
  std::string algorithm = "LN_BOBYQA";  // NLopt name without the NLOPT_ prefix (GN_ISRES, ...)
  long max_evaluations = 1000;          // budget: calls of f (> 0)
  std::uint64_t seed = 0;               // nlopt::srand and the restart points
  double initial_step = 0.1;            // initial step of the local methods, in box units (0, 1]
  unsigned population = 0;              // ISRES / ESCH / CRS population; 0: NLopt's default
  std::optional<double> stop_value;     // stop as soon as f < stop_value
  // A method that stops on its own before the budget is spent (a converged local method) is
  // restarted from a uniform random point, so that all methods spend the same budget.
  bool restart = true;

  bool IsValid(std::string* why = nullptr) const;
};

struct MinimizeResult {
  Eigen::VectorXd best_x;          // best point evaluated (unit box)
  double best_f = 0.0;             // its value
  long evaluations = 0;            // calls of f
  int restarts = 0;                // restarts after an early stop
  bool reached_stop_value = false; // best_f < stop_value
};

// The derivative-free NLopt algorithms this adapter accepts (all bound-constrained, no
// gradient): GN_ISRES, GN_ESCH, GN_CRS2_LM, GN_DIRECT, GN_DIRECT_L, GN_DIRECT_L_RAND,
// LN_SBPLX, LN_BOBYQA, LN_COBYLA, LN_NELDERMEAD, LN_NEWUOA_BOUND, LN_PRAXIS.
const std::vector<std::string>& nlopt_algorithm_names();
bool is_nlopt_algorithm(const std::string& name);

// Minimizes f over [0, 1]^n starting at x0 (in the box). Throws std::invalid_argument for bad
// options; exceptions thrown by f propagate (NLopt would otherwise swallow them).
// `on_evaluation(u, f, evaluations)` is called after each evaluation when given.
MinimizeResult nlopt_minimize_unit_box(
    const ScalarObjective& f, const Eigen::VectorXd& x0, const NloptOptions& options,
    const std::function<void(const Eigen::VectorXd&, double, long)>& on_evaluation = {});

}  // namespace fizzy::optimize
