// fizzy optimize --benchmark sphere|ellipsoid|rosenbrock --dim N --target F [--json]
// fizzy optimize --algorithm cmaes|<NLopt name> --population P --generations G --trials T
//                --seed S --threads T --out DIR [--resume DIR] [--json]
//                [--objective vmc|ppo --ppo-steps N --ppo-trials N --ppo-envs N]
// Under `mpirun -n K` a generation's candidates are spread over the ranks; rank 0 runs
// ask/tell and writes (experiments/job_pool.hpp). The run itself is
// experiments/design_search_run.hpp; this file parses the flags into its options.
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "apps/commands.hpp"
#include "apps/common_options.hpp"
#include "common/error.hpp"
#include "experiments/design_search_run.hpp"
#include "experiments/job_pool.hpp"
#include "experiments/jobs.hpp"
#include "learning/design_training.hpp"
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
  // Design-search mode.
  int generations = 50;
  int trials = 20;
  int threads = 0;
  std::string out, resume, design = "original";
  bool fixed_trials = false;
  double clearance = 0.013;
  int stop_after = 0;
  bool no_plot = false;
  // Objective: the VMC proxy (paper) or PPO trained per design (issue 12).
  std::string objective = "vmc";
  std::string contact = to_string(kTaskContactModel);  // --contact of the objective's simulator
  std::string constants = "spec";   // --constants preset (motor of the start design, VMC gains)
  learning::DesignTrainingOptions ppo;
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

void run_search_mode(const OptimizeArgs& a, const CLI::App& cmd, experiments::JobPool& pool) {
  namespace fs = std::filesystem;
  auto given = [&](const char* flag) { return cmd.count(flag) > 0; };
  for (const char* f : {"--dim", "--target", "--max-evaluations", "--x0", "--lower", "--upper"}) {
    if (given(f)) throw InputError(std::string(f) + " applies to --benchmark only");
  }
  if (a.out.empty() && a.resume.empty()) throw InputError("optimize: give --out DIR (or --resume DIR)");
  if (!a.out.empty() && !a.resume.empty() && fs::path(a.out) != fs::path(a.resume)) {
    throw InputError("--out and --resume name different folders; a resume writes into its own folder");
  }
  if (given("--trials") && a.trials < 1) throw InputError("--trials must be >= 1");
  if (a.threads < 0) throw InputError("--threads must be >= 0 (0: all cores)");
  if (a.objective != "vmc" && a.objective != "ppo") {
    throw InputError("--objective must be vmc or ppo (got '" + a.objective + "')");
  }
  experiments::DesignSearchRunOptions o;
  o.resume = !a.resume.empty();
  o.dir = o.resume ? fs::path(a.resume) : fs::path(a.out);
  auto set = [&](const char* flag, auto& field, const auto& value) {
    if (given(flag)) field = value;
  };
  set("--algorithm", o.algorithm, a.algorithm);
  set("--seed", o.seed, a.seed);
  set("--population", o.population, a.population);
  set("--generations", o.generations, a.generations);
  set("--sigma0", o.sigma0, a.sigma0);
  set("--fixed-trials", o.fixed_trials, a.fixed_trials);
  if (given("--active") || given("--no-active")) o.active = a.active;
  set("--clearance", o.clearance, a.clearance);
  set("--design", o.design, a.design);
  set("--objective", o.objective, a.objective);
  set("--trials", o.trials, a.trials);
  set("--contact", o.contact, a.contact);
  set("--constants", o.constants, a.constants);
  set("--ppo-steps", o.ppo_steps, a.ppo.steps);
  set("--ppo-trials", o.ppo_trials, a.ppo.eval_trials);
  set("--ppo-envs", o.ppo_envs, a.ppo.envs);
  o.threads = a.threads;
  o.stop_after = a.stop_after;
  o.plot = !a.no_plot;
  const experiments::DesignSearchRunResult r = experiments::run_design_search_folder(o, pool, std::cerr);
  if (!r.result.finished) {
    std::cerr << "stopped after generation " << r.result.generations_done << " of " << r.options.generations
              << "; continue with: fizzy optimize --resume " << o.dir.string() << "\n";
    if (a.json) std::cout << r.summary.dump(2) << "\n";
    return;
  }
  if (a.json) {
    std::cout << r.summary.dump(2) << "\n";
  } else {
    std::cout << experiments::table_ii_text(r.table_ii);
    std::cout << "best score " << r.result.best_score << " s (generation " << r.result.best_generation << "), "
              << r.result.evaluations << " evaluations; results in " << o.dir.string() << "\n";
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
  cmd->add_option("--generations", a->generations, "Design search: CMA-ES generations (NLopt: budget / population)")
      ->capture_default_str();
  cmd->add_option("--trials", a->trials, "Design search: VMC trials per design (paper: 20)")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Design search: worker threads (0: all cores)")->capture_default_str();
  cmd->add_option("--out", a->out, "Design search: output folder (created)");
  cmd->add_option("--resume", a->resume, "Design search: continue the run checkpointed in this folder");
  cmd->add_option("--design", a->design, "Design search: start design (preset or JSON file)")
      ->capture_default_str();
  cmd->add_flag("--fixed-trials", a->fixed_trials,
                "Design search: one trial set for the whole run (default: a fresh set per generation)");
  cmd->add_option("--clearance", a->clearance, "Design search: block-to-shell clearance, m (penalty below)")
      ->capture_default_str();
  cmd->add_option("--stop-after", a->stop_after,
                  "Design search: stop after this many generations, as if killed (testing resume)");
  cmd->add_flag("--no-plot", a->no_plot, "Design search: skip Figure 3 (figure3.png)");
  cmd->add_option("--objective", a->objective, "Design search: vmc (the paper's proxy) or ppo (PPO trained per design)")
      ->capture_default_str();
  add_contact_option(*cmd, a->contact);
  add_constants_option(*cmd, a->constants);
  cmd->add_option("--ppo-steps", a->ppo.steps, "--objective ppo: training budget per design, steps")->capture_default_str();
  cmd->add_option("--ppo-trials", a->ppo.eval_trials, "--objective ppo: trials of the fixed evaluation set")
      ->capture_default_str();
  cmd->add_option("--ppo-envs", a->ppo.envs, "--objective ppo: vector-environment lanes")->capture_default_str();
  cmd->callback([a, cmd] {
    if (!a->benchmark.empty()) {
      for (const char* f : {"--out", "--resume", "--generations", "--trials", "--threads", "--design",
                            "--fixed-trials", "--clearance", "--stop-after", "--no-plot", "--objective",
                            "--ppo-steps", "--ppo-trials", "--ppo-envs", "--contact", "--constants"}) {
        if (cmd->count(f) > 0) throw InputError(std::string(f) + " does not apply to --benchmark");
      }
      run_benchmark_mode(*a, *cmd);
      return;
    }
    experiments::run_with_ranks(experiments::run_job,
                                [&](experiments::JobPool& pool) { run_search_mode(*a, *cmd, pool); });
  });
}

}  // namespace fizzy::apps
