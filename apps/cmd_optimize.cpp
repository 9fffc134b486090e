// fizzy optimize --benchmark sphere|ellipsoid|rosenbrock --dim N --target F [--json]
// fizzy optimize --algorithm cmaes|<NLopt name> --population P --generations G --trials T
//                --seed S --threads T --out DIR [--resume DIR] [--json]
#include <iostream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "apps/commands.hpp"
#include "common/error.hpp"
#include "optimize/benchmarks.hpp"

namespace fizzy::apps {

namespace {

struct OptimizeArgs {
  // Benchmark mode.
  std::string benchmark;
  optimize::BenchmarkOptions bench;
  double lower = 0.0, upper = 0.0;
  // Shared.
  std::string algorithm = "cmaes";
  std::uint64_t seed = 0;
  bool active = true;
  int population = 0;
  double sigma0 = 0.0;
  bool json = false;
};

void run_benchmark_mode(const OptimizeArgs& a, const CLI::App& cmd) {
  optimize::BenchmarkOptions o = a.bench;
  o.function = a.benchmark;
  o.algorithm = a.algorithm;
  o.seed = a.seed;
  o.active = a.active;
  o.population = a.population;
  if (cmd.count("--sigma0") > 0) o.sigma0 = a.sigma0;
  if (cmd.count("--lower") > 0) o.lower = a.lower;
  if (cmd.count("--upper") > 0) o.upper = a.upper;
  std::string why;
  if (!o.IsValid(&why)) throw InputError(why);
  const optimize::BenchmarkResult r = optimize::run_benchmark(o);
  if (a.json) {
    nlohmann::json j = {{"benchmark", o.function}, {"dim", o.dim},         {"target", o.target},
                        {"algorithm", o.algorithm}, {"seed", o.seed},      {"evaluations", r.evaluations},
                        {"best_f", r.best_f},       {"reached", r.reached}, {"generations", r.generations}};
    if (o.algorithm == "cmaes") j["active"] = o.active;
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << o.function << " " << o.dim << "-D, " << o.algorithm << ": " << r.evaluations
              << " evaluations, best f = " << r.best_f
              << (r.reached ? " (target reached)" : " (target NOT reached)") << "\n";
  }
}

}  // namespace

void add_optimize_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "optimize", "Optimize the design (CMA-ES or NLopt over the VMC proxy) or self-test on a benchmark");
  auto a = std::make_shared<OptimizeArgs>();
  cmd->add_option("--benchmark", a->benchmark, "Self-test function: sphere, ellipsoid, rosenbrock");
  cmd->add_option("--dim", a->bench.dim, "Benchmark dimension")->capture_default_str();
  cmd->add_option("--target", a->bench.target, "Benchmark: stop when f < target")->capture_default_str();
  cmd->add_option("--max-evaluations", a->bench.max_evaluations,
                  "Benchmark evaluation budget (0: 1e5 * dim)")
      ->capture_default_str();
  cmd->add_option("--x0", a->bench.x0, "Benchmark start x0 * (1, ..., 1)")->capture_default_str();
  cmd->add_option("--lower", a->lower, "Benchmark box lower bound (every coordinate)");
  cmd->add_option("--upper", a->upper, "Benchmark box upper bound (every coordinate)");
  cmd->add_option("--algorithm", a->algorithm, "cmaes or an NLopt name (GN_ISRES, LN_BOBYQA, ...)")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "Seed of every random draw")->capture_default_str();
  cmd->add_flag("--active,!--no-active", a->active, "CMA-ES negative (active) weights (default on)");
  cmd->add_option("--population", a->population, "Population size lambda (0: default)");
  cmd->add_option("--sigma0", a->sigma0, "Initial step size (benchmark default 0.5)");
  cmd->add_flag("--json", a->json, "Print the result as JSON");
  cmd->callback([a, cmd] {
    if (!a->benchmark.empty()) {
      run_benchmark_mode(*a, *cmd);
      return;
    }
    throw InputError("optimize: give --benchmark NAME");
  });
}

}  // namespace fizzy::apps
