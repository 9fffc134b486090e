// fizzy optimize --benchmark sphere|ellipsoid|rosenbrock --dim N --target F [--json]
// fizzy optimize --algorithm cmaes|<NLopt name> --population P --generations G --trials T
//                --seed S --threads T --out DIR [--resume DIR] [--json]
//                [--objective vmc|ppo --ppo-steps N --ppo-trials N --ppo-envs N]
// Under `mpirun -n K` a generation's candidates are spread over the ranks; rank 0 runs
// ask/tell and writes (experiments/job_pool.hpp).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "apps/commands.hpp"
#include "common/error.hpp"
#include "common/io.hpp"
#include "experiments/figures.hpp"
#include "optimize/benchmarks.hpp"
#include "optimize/design_search.hpp"
#include "optimize/nlopt_adapter.hpp"
#include "optimize/vmc_objective.hpp"
#include "experiments/design_objectives.hpp"
#include "experiments/job_pool.hpp"
#include "experiments/jobs.hpp"
#include "learning/design_training.hpp"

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

// Paper Table II: original vs found (and the paper's optimized body), masses in g, lengths in cm.
nlohmann::json table_ii(const DesignParams& found) {
  const DesignParams orig = design_params(preset_design("original"));
  const DesignParams paper = design_params(preset_design("optimized"));
  nlohmann::json t = nlohmann::json::object();
  for (int i = 0; i < kNumDesignParams; ++i) {
    const bool mass = i < 3;
    const double k = mass ? 1000.0 : 100.0;
    t[kDesignParamNames[i]] = {{"unit", mass ? "g" : "cm"},
                               {"original", orig[i] * k},
                               {"paper_optimized", paper[i] * k},
                               {"found", found[i] * k}};
  }
  return t;
}

void print_table_ii(std::ostream& out, const nlohmann::json& t) {
  char line[160];
  std::snprintf(line, sizeof line, "%-10s %10s %16s %10s\n", "parameter", "original",
                "paper optimized", "found");
  out << "Table II (design parameters)\n" << line;
  for (int i = 0; i < kNumDesignParams; ++i) {
    const auto& r = t.at(kDesignParamNames[i]);
    const std::string name =
        std::string(kDesignParamNames[i]) + " (" + r.at("unit").get<std::string>() + ")";
    std::snprintf(line, sizeof line, "%-10s %10.2f %16.2f %10.2f\n", name.c_str(),
                  r.at("original").get<double>(), r.at("paper_optimized").get<double>(),
                  r.at("found").get<double>());
    out << line;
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
  const bool resume = !a.resume.empty();
  const fs::path dir = resume ? fs::path(a.resume) : fs::path(a.out);

  optimize::DesignSearchOptions o;
  optimize::ProxyOptions proxy;
  std::string objective = a.objective;
  learning::DesignTrainingOptions ppo = a.ppo;
  if (resume) {
    const nlohmann::json ckpt = optimize::read_checkpoint(dir);
    o = optimize::options_from_checkpoint(ckpt);
    const nlohmann::json& info = o.objective_info;
    objective = info.is_object() && info.value("name", std::string()) == "ppo" ? "ppo" : "vmc";
    if (given("--objective") && a.objective != objective) {
      throw InputError("--resume: --objective " + a.objective + " conflicts with the checkpoint's " + objective);
    }
    if (objective == "ppo") {
      ppo = learning::DesignTrainingOptions::FromJson(info.at("training"));
      if (given("--ppo-steps")) ppo.steps = a.ppo.steps;
      if (given("--ppo-trials")) ppo.eval_trials = a.ppo.eval_trials;
      if (given("--ppo-envs")) ppo.envs = a.ppo.envs;
    } else if (!info.is_object() || !info.contains("trials") || !info.at("trials").is_number_integer()) {
      throw InputError("--resume: checkpoint does not describe a VMC-proxy objective");
    } else {
      proxy.n_trials = info.at("trials").get<int>();
    }
    if (objective == "vmc" && given("--trials") && a.trials != proxy.n_trials) {
      throw InputError("--resume: --trials " + std::to_string(a.trials) +
                       " conflicts with the checkpoint's " + std::to_string(proxy.n_trials));
    }
  } else {
    proxy.n_trials = a.trials;
    o.base = load_design_arg(a.design);
    o.start = design_params(o.base);
    o.population = 200;
    o.sigma0 = 0.1;
  }
  // Explicit flags override (for a resume they must agree with the checkpoint; checked by
  // run_design_search, which names the conflicting setting).
  if (given("--algorithm")) o.algorithm = a.algorithm;
  if (given("--seed")) o.seed = a.seed;
  if (given("--population")) o.population = a.population;
  if (given("--generations")) o.generations = a.generations;
  if (given("--sigma0")) o.sigma0 = a.sigma0;
  if (given("--fixed-trials")) o.fixed_trials = a.fixed_trials;
  if (given("--active") || given("--no-active")) o.active = a.active;
  if (given("--clearance")) o.clearance = a.clearance;
  if (resume && given("--design")) {
    const Design d = load_design_arg(a.design);
    if (design_to_json(d) != design_to_json(o.base)) {
      throw InputError("--resume: --design conflicts with the checkpoint's start design");
    }
  }
  o.stop_after = a.stop_after;
  std::string why;
  if (!proxy.IsValid(&why)) throw InputError("--trials: " + why);
  if (objective == "vmc") {
    for (const char* f : {"--ppo-steps", "--ppo-trials", "--ppo-envs"}) {
      if (given(f)) throw InputError(std::string(f) + " applies to --objective ppo only");
    }
    o.objective_info = optimize::vmc_objective_info(proxy);
  } else {
    if (given("--trials")) throw InputError("--trials applies to --objective vmc (use --ppo-trials)");
    if (!ppo.IsValid(&why)) throw InputError(why);
    o.objective_info = experiments::ppo_objective_info(ppo);
  }
  if (resume) {
    const std::string diff =
        experiments::settings_differences(o.objective_info, optimize::read_checkpoint(dir).at("settings").at("objective"));
    if (!diff.empty()) throw InputError("--resume: objective settings differ from the checkpoint's: " + diff);
  }
  if (!o.IsValid(&why)) throw InputError(why);
  if (!resume) {
    if (fs::exists(dir / "checkpoint.json")) {
      throw InputError("--out: '" + dir.string() + "' already holds a run; continue it with --resume " +
                       dir.string());
    }
    if (fs::exists(dir) && !fs::is_directory(dir)) {
      throw InputError("--out: '" + dir.string() + "' exists and is not a folder");
    }
    if (dir.has_parent_path() && !fs::is_directory(dir.parent_path())) {
      throw InputError("--out: parent folder of '" + dir.string() + "' does not exist");
    }
  }

  // Progress: wall time and evaluations of this generation from the previous row.
  double last_wall = 0.0;
  long last_evals = 0;
  o.on_generation = [&](const optimize::GenerationRecord& r, int total) {
    const double dt = r.wall_s - last_wall;
    const long evals_gen = r.evaluations - last_evals;
    last_wall = r.wall_s;
    last_evals = r.evaluations;
    char line[200];
    std::snprintf(line, sizeof line,
                  "gen %3d/%d  best %7.3f  mean %7.3f +- %6.3f  sigma %s  evals %ld  %.0f evals/s\n",
                  r.generation, total, r.best, r.mean, r.std,
                  r.sigma ? std::to_string(*r.sigma).c_str() : "-", r.evaluations,
                  dt > 0.0 ? static_cast<double>(evals_gen) / dt : 0.0);
    std::cerr << line;
  };
  // Only a resumed run knows its past wall time; start the progress clock from it.
  if (resume) {
    const nlohmann::json ckpt = optimize::read_checkpoint(dir);
    last_wall = ckpt.at("state").at("wall_s").get<double>();
    last_evals = ckpt.at("state").at("evaluations").get<long>();
  }

  if (!resume) ensure_output_folder(dir, "--out");
  optimize::BatchObjective batch;
  if (objective == "vmc") {
    batch = pool.size() == 1 ? optimize::vmc_proxy_objective(proxy, a.threads)
                             : experiments::pooled_vmc_objective(o.base, proxy, a.threads, pool);
  } else {
    experiments::PpoObjectiveOptions po;
    po.training = ppo;
    po.seed = o.seed;
    po.threads = a.threads > 0 ? a.threads : static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
    po.cache_dir = dir / "designs";
    po.progress = [](std::size_t done, std::size_t total) {
      std::cerr << "  ppo designs " << done << "/" << total << "\n";
    };
    batch = experiments::ppo_objective(po, pool);
  }
  const optimize::DesignSearchResult r = optimize::run_design_search(o, batch, dir, resume);
  if (!r.finished) {
    std::cerr << "stopped after generation " << r.generations_done << " of " << o.generations
              << "; continue with: fizzy optimize --resume " << dir.string() << "\n";
    if (a.json) {
      std::cout << nlohmann::json{{"finished", false}, {"generations_done", r.generations_done},
                                  {"evaluations", r.evaluations}, {"out", dir.string()}}
                       .dump(2)
                << "\n";
    }
    return;
  }
  if (!a.no_plot) {
    experiments::draw_figure_or_warn("Figure 3", "plot_optimization.py",
                                     {"--history", (dir / "history.csv").string(), "--out", (dir / "figure3.png").string()});
  }
  const nlohmann::json table = table_ii(r.best);
  if (a.json) {
    nlohmann::json j = {{"algorithm", o.algorithm},
                        {"seed", o.seed},
                        {"population", o.population},
                        {"generations", o.generations},
                        {"objective", o.objective_info},
                        {"ranks", pool.size()},
                        {"bytes_per_generation", r.generations_done > 0 ? static_cast<double>(pool.stats().bytes_sent + pool.stats().bytes_received) / r.generations_done : 0.0},
                        {"evaluations", r.evaluations},
                        {"best_score", r.best_score},
                        {"best_generation", r.best_generation},
                        {"best_design", design_to_json(with_design_params(o.base, r.best))},
                        {"table_ii", table},
                        {"wall_s", r.wall_s},
                        {"out", dir.string()},
                        {"finished", true}};
    std::cout << j.dump(2) << "\n";
  } else {
    print_table_ii(std::cout, table);
    std::cout << "best score " << r.best_score << " s (generation " << r.best_generation << "), "
              << r.evaluations << " evaluations; results in " << dir.string() << "\n";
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
  cmd->add_option("--ppo-steps", a->ppo.steps, "--objective ppo: training budget per design, steps")->capture_default_str();
  cmd->add_option("--ppo-trials", a->ppo.eval_trials, "--objective ppo: trials of the fixed evaluation set")
      ->capture_default_str();
  cmd->add_option("--ppo-envs", a->ppo.envs, "--objective ppo: vector-environment lanes")->capture_default_str();
  cmd->callback([a, cmd] {
    if (!a->benchmark.empty()) {
      for (const char* f : {"--out", "--resume", "--generations", "--trials", "--threads", "--design",
                            "--fixed-trials", "--clearance", "--stop-after", "--no-plot", "--objective",
                            "--ppo-steps", "--ppo-trials", "--ppo-envs"}) {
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
