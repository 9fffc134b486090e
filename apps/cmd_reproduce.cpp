// fizzy reproduce --budget quick|paper --seed S --out DIR [size overrides] [--with-study]
//                 [--with-learner] [--json]
//
// The paper's pipeline end to end (issue 7): VMC on `original` -> CMA-ES body search with
// the VMC proxy -> PPO and SAC trained on `original` and on the found design -> 500-trial
// evaluation of every controller on both bodies -> Tables I and II, Figures 2-5 -> a
// MuJoCo validation summary -> the time each stage took, in DIR/REPORT.md and
// DIR/report.json.
//
// The pipeline itself is experiments/reproduce.hpp; this file parses the flags into its
// options.
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "apps/commands.hpp"
#include "common/error.hpp"
#include "experiments/reproduce.hpp"

namespace fizzy::apps {

void add_reproduce_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("reproduce", "Run the paper's pipeline end to end and write DIR/REPORT.md");
  struct Args {
    std::string budget = "quick", out, constants = "spec", contact = experiments::ReproduceOptions{}.contact;
    std::uint64_t seed = 0;
    int threads = 0;
    bool json = false, skip_validation = false, with_study = false, with_learner = false;
    std::optional<int> eval_trials, population, generations, design_trials, validation_trials;
    std::optional<long> ppo_steps, sac_steps;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--budget", a->budget, "quick (<= 15 min on 2 cores) or paper (the paper's sizes)")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "Seed of every stage")->capture_default_str();
  cmd->add_option("--out", a->out, "Output folder (REPORT.md, report.json, figures, stages/)")->required();
  cmd->add_option("--threads", a->threads, "Worker threads for every stage (0: all cores)")
      ->capture_default_str()->check(CLI::Range(0, 1024));
  cmd->add_option("--eval-trials", a->eval_trials, "Table I trials per controller and body")->check(CLI::Range(10, 1000000));
  cmd->add_option("--population", a->population, "CMA-ES population")->check(CLI::Range(4, 100000));
  cmd->add_option("--generations", a->generations, "CMA-ES generations")->check(CLI::Range(1, 100000));
  cmd->add_option("--design-trials", a->design_trials, "VMC proxy trials per design")->check(CLI::Range(1, 100000));
  cmd->add_option("--ppo-steps", a->ppo_steps, "PPO environment steps per agent")->check(CLI::Range(1000L, 1000000000L));
  cmd->add_option("--sac-steps", a->sac_steps, "SAC environment steps per agent")->check(CLI::Range(300L, 1000000000L));
  cmd->add_option("--validation-trials", a->validation_trials, "MuJoCo-vs-analytic VMC trials per design")
      ->check(CLI::Range(10, 1000000));
  cmd->add_flag("--skip-validation", a->skip_validation, "Leave out the MuJoCo validation summary");
  cmd->add_flag("--with-study", a->with_study,
                "Also run the proxy-fidelity study (fizzy study proxy-fidelity; ~30 min at the quick sizes)");
  cmd->add_flag("--with-learner", a->with_learner,
                "Also run co-design with the learner in the loop (fizzy codesign --route learner; ~30 min quick)");
  cmd->add_option("--constants", a->constants,
                  "Unpublished constants of the evaluate, optimize and train stages: spec, paper-calibrated "
                  "(docs/calibration.md) or a JSON file")
      ->capture_default_str();
  cmd->add_option("--contact", a->contact,
                  "Analytic contact model of every stage: hybrid (rolls, slides and flies; the task's "
                  "default, docs/dynamics.md §12.4) or rolling (the reduced model; the pipeline published "
                  "before the default changed)")
      ->capture_default_str();
  cmd->add_flag("--json", a->json, "Print report.json");
  cmd->callback([a] {
    // Every option is checked before any work starts.
    experiments::ReproduceOptions o;
    o.budget_name = a->budget;
    experiments::ReproduceBudget& b = o.budget;
    b = experiments::reproduce_budget(a->budget);
    if (a->eval_trials) b.eval_trials = *a->eval_trials;
    if (a->population) b.population = *a->population;
    if (a->generations) b.generations = *a->generations;
    if (a->design_trials) b.design_trials = *a->design_trials;
    if (a->ppo_steps) b.ppo_steps = *a->ppo_steps;
    if (a->sac_steps) b.sac_steps = *a->sac_steps;
    if (a->validation_trials) b.validation_trials = *a->validation_trials;
    if (a->skip_validation && a->validation_trials) {
      throw InputError("--skip-validation conflicts with --validation-trials");
    }
    if (a->skip_validation) b.validation_trials = 0;
    o.study = a->with_study;
    o.learner = a->with_learner;
    o.seed = a->seed;
    o.constants = a->constants;
    o.contact = a->contact;
    o.threads = a->threads;
    o.out = a->out;
    o.exe = std::filesystem::read_symlink("/proc/self/exe").string();
    o.version = FIZZY_VERSION;
    const experiments::ReproduceSummary s = experiments::run_reproduce(o, std::cerr);
    if (a->json) std::cout << s.report.dump(2) << "\n";
  });
}

}  // namespace fizzy::apps
