#include "optimize/nlopt_adapter.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <stdexcept>

#include <nlopt.hpp>

#include "common/random.hpp"

namespace fizzy::optimize {

const std::vector<std::string>& nlopt_algorithm_names() {
  static const std::vector<std::string> names = {
      "GN_ISRES", "GN_ESCH",   "GN_CRS2_LM",  "GN_DIRECT",       "GN_DIRECT_L", "GN_DIRECT_L_RAND",
      "LN_SBPLX", "LN_BOBYQA", "LN_COBYLA",   "LN_NELDERMEAD",   "LN_NEWUOA_BOUND", "LN_PRAXIS"};
  return names;
}

bool is_nlopt_algorithm(const std::string& name) {
  const auto& names = nlopt_algorithm_names();
  return std::find(names.begin(), names.end(), name) != names.end();
}

bool NloptOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (!is_nlopt_algorithm(algorithm)) return fail("unknown NLopt algorithm '" + algorithm + "'");
  if (max_evaluations < 1) return fail("max_evaluations must be >= 1");
  if (!(initial_step > 0.0 && initial_step <= 1.0)) return fail("initial_step must be in (0, 1]");
  if (stop_value && !std::isfinite(*stop_value)) return fail("stop_value must be finite");
  return true;
}

namespace {

// Thrown through NLopt (as its forced_stop) when the budget or the stop value is reached.
struct Context {
  const ScalarObjective* f;
  const std::function<void(const Eigen::VectorXd&, double, long)>* on_eval;
  const NloptOptions* opt;
  MinimizeResult* result;
  std::exception_ptr error;
  bool done = false;  // budget spent, stop value reached or f threw
};

double nlopt_callback(unsigned n, const double* x, double* /*grad: derivative-free only*/, void* data) {
  auto* c = static_cast<Context*>(data);
  if (c->done) throw nlopt::forced_stop();
  const Eigen::VectorXd u = Eigen::Map<const Eigen::VectorXd>(x, n);
  double fx = 0.0;
  try {
    fx = (*c->f)(u);
  } catch (...) {
    c->error = std::current_exception();
    c->done = true;
    throw nlopt::forced_stop();
  }
  MinimizeResult& r = *c->result;
  ++r.evaluations;
  if (r.best_x.size() == 0 || fx < r.best_f) {
    r.best_x = u;
    r.best_f = fx;
  }
  if (*c->on_eval) (*c->on_eval)(u, fx, r.evaluations);
  if (c->opt->stop_value && r.best_f < *c->opt->stop_value) {
    r.reached_stop_value = true;
    c->done = true;
  }
  if (r.evaluations >= c->opt->max_evaluations) c->done = true;
  return fx;
}

}  // namespace

MinimizeResult nlopt_minimize_unit_box(
    const ScalarObjective& f, const Eigen::VectorXd& x0, const NloptOptions& options,
    const std::function<void(const Eigen::VectorXd&, double, long)>& on_evaluation) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("NLopt options: " + why);
  const int n = static_cast<int>(x0.size());
  if (n < 1) throw std::invalid_argument("NLopt: dimension must be >= 1");
  if ((x0.array() < 0.0).any() || (x0.array() > 1.0).any() || !x0.allFinite()) {
    throw std::invalid_argument("NLopt: x0 must lie in [0, 1]^n");
  }
  MinimizeResult result;
  Context ctx{&f, &on_evaluation, &options, &result, nullptr};
  nlopt::srand(static_cast<unsigned long>(options.seed));
  Rng restart_rng(derive_seed(options.seed, 0x5eed));

  std::vector<double> x(x0.data(), x0.data() + n);
  while (!ctx.done) {
    const long before = result.evaluations;
    nlopt::opt opt(options.algorithm.c_str(), static_cast<unsigned>(n));
    opt.set_lower_bounds(std::vector<double>(n, 0.0));
    opt.set_upper_bounds(std::vector<double>(n, 1.0));
    opt.set_min_objective(nlopt_callback, &ctx);
    opt.set_maxeval(static_cast<int>(std::min<long>(options.max_evaluations - before, 2'000'000'000L)));
    opt.set_initial_step(std::vector<double>(n, options.initial_step));
    if (options.population > 0) opt.set_population(options.population);
    double fx = 0.0;
    try {
      opt.optimize(x, fx);
    } catch (const nlopt::forced_stop&) {
    } catch (const nlopt::roundoff_limited&) {
      // Ends this start like convergence does; a restart follows if budget remains.
    }
    if (ctx.error) std::rethrow_exception(ctx.error);
    if (ctx.done || !options.restart || result.evaluations == before) break;
    ++result.restarts;
    for (int i = 0; i < n; ++i) x[i] = restart_rng.uniform();
  }
  return result;
}

}  // namespace fizzy::optimize
