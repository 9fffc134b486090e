#pragma once
// The paper's pipeline end to end (`fizzy reproduce`): VMC on `original` -> CMA-ES body
// search with the VMC proxy -> PPO and SAC trained on `original` and on the found design ->
// 500-trial evaluation of every controller on both bodies -> Tables I and II, Figures 2-5
// -> a MuJoCo validation summary -> the time each stage took, in OUT/REPORT.md and
// OUT/report.json.
//
// Optional (ReproduceOptions::study, ::learner): the proxy-fidelity study and the learner route
// of co-design, each one more stage whose summary joins the report.
//
// Every stage is one run of the `fizzy` executable's own subcommand (evaluate, optimize,
// train, validate, study, codesign) in OUT/stages/<name>/, run by the stage engine (stage_engine.hpp): cached
// by key, resumed after a kill, a changed setting reruns only the stages that depend on it.
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <string>

#include <nlohmann/json.hpp>

#include "dynamics/simulator.hpp"


namespace fizzy::experiments {

// Sizes of one pipeline run.
struct ReproduceBudget {
  int eval_trials = 500;        // Table I trials per controller and body
  int population = 200;         // CMA-ES
  int generations = 50;
  int design_trials = 20;       // VMC proxy trials per design
  long ppo_steps = 5'000'000;   // per agent
  long sac_steps = 5'000'000;
  int fig2_per_goal = 20;       // Fig. 2: 4 goals x 20 starts
  int fig5_per_goal = 50;       // Fig. 5: 8 goals x 50 starts
  int validation_trials = 500;  // MuJoCo vs analytic VMC statistics (0: skip)
  // Optional stages (issue 12), off unless ReproduceOptions asks for them:
  int study_designs = 24;       // proxy-fidelity study: Latin-hypercube designs
  long study_ppo_steps = 1'000'000;  // and PPO steps per design

  bool IsValid(std::string* why = nullptr) const;
};

// "paper" (the paper's sizes) or "quick" (about 10 minutes on an idle 2-core machine);
// InputError naming the allowed values otherwise.
ReproduceBudget reproduce_budget(const std::string& name);

struct ReproduceOptions {
  std::string budget_name = "quick";  // reported; `budget` holds the sizes actually used
  ReproduceBudget budget;
  std::uint64_t seed = 0;             // seed of every stage
  // --constants of the evaluate, optimize and train stages (controllers/constants.hpp); the
  // stages run without the flag for spec, so that their keys (and cached results) stay.
  std::string constants = "spec";
  // --contact of every stage that simulates (evaluate, optimize, train, validate stats,
  // study, codesign): passed explicitly, so that it enters every stage key and a folder
  // cached under one model (a run from before the default changed was rolling) is never
  // reused under the other. Default: the task's (kTaskContactModel, hybrid), as every other
  // command; `--contact rolling` runs the pipeline the main job published before the default
  // changed (docs/dynamics.md §12.4).
  std::string contact = to_string(kTaskContactModel);
  int threads = 0;                    // worker threads for every stage (0: all cores)
  std::filesystem::path out;          // REPORT.md, report.json, figures/, stages/
  std::string exe;                    // the fizzy executable that runs the stages
  std::string version;                // enters every stage key (a new build reruns)
  // Optional stages, off by default (each is ~30 min at the quick sizes on 2 cores):
  bool study = false;    // `fizzy study proxy-fidelity` (docs/proxy_fidelity.md) -> stages/study/
  bool learner = false;  // `fizzy codesign --route learner` (docs/codesign.md) -> stages/codesign_learner/;
                         // budget quick for --budget quick, full for paper

  bool IsValid(std::string* why = nullptr) const;
};

struct ReproduceSummary {
  nlohmann::json report;              // = OUT/report.json
  std::filesystem::path markdown;     // OUT/REPORT.md
};

// Runs (or resumes, or reuses) the pipeline; progress lines go to `log`. InputError for
// invalid options or an output folder in use; std::runtime_error when a stage fails.
ReproduceSummary run_reproduce(const ReproduceOptions& options, std::ostream& log);

}  // namespace fizzy::experiments
