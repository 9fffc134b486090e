#pragma once
// Co-design of body and controller (issue 12 §4), two routes compared on the same footing
// (`fizzy codesign --route proxy|learner --budget quick|full --seed S --out DIR`):
//
//   proxy    the paper's route: CMA-ES over the VMC proxy (optimize/design_search.hpp,
//            exactly `fizzy optimize --population P --generations G --seed S`), the found
//            design = the best candidate scored;
//   learner  one PPO policy conditioned on the design (learning/design_env.hpp), every lane
//            drawing its body from a design distribution at each reset, the distribution moved
//            toward designs with higher returns (learning/design_distribution.hpp); the found
//            design = the distribution's mode at the end.
//
// Then, for either route, the comparison that counts: a fresh PPO trained on the found design
// with the same budget and seed (`fizzy train` in-process, the measured recipe of
// docs/learning.md), and 500-trial Table I rows on one trial set shared by both routes: the
// fresh PPO, VMC, and (learner route) the conditioned policy itself.
//
// Stages (experiments/stage_engine.hpp, in-process, under DIR/stages/): search | conditioned,
// fresh_ppo, evaluate. Each is cached by its settings, and the long ones resume from their own
// checkpoint (common/checkpoint.hpp), so a killed run continues with `--resume DIR` and ends
// with the result of an uninterrupted one.
//
// Seeds (sub-streams of S): the search uses S itself (as `fizzy optimize --seed S`); the
// conditioned training derive_seed(S, 31); the fresh PPO derive_seed(S, 32) for both routes
// (common random numbers); the evaluation trials random_trials(derive_seed(S, 33), n).
//
// Files in DIR: checkpoint.json (the settings, common/checkpoint format; a resume must match
// them, and the stage engine of `fizzy reproduce` resumes a folder holding one), result.json (found
// design, rows, wall time of every stage), stages/<stage>/ (each stage's own files).
#include <array>
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <string>

#include <nlohmann/json.hpp>

#include "controllers/goal_task.hpp"
#include "dynamics/design.hpp"
#include "dynamics/simulator.hpp"
#include "learning/design_distribution.hpp"
#include "learning/ppo.hpp"

namespace fizzy::experiments {

// Sizes of one co-design run.
struct CodesignBudget {
  // proxy route: the paper's search (SPEC §6) at this size
  int population = 32;
  int generations = 20;
  int proxy_trials = 20;
  // learner route: design-conditioned PPO steps (all lanes)
  std::int64_t conditioned_steps = 2'000'000;
  // both: the fresh PPO on the found design, and the Table I rows
  std::int64_t ppo_steps = 1'000'000;
  int envs = 16;
  int eval_trials = 500;

  bool IsValid(std::string* why = nullptr) const;
  nlohmann::json ToJson() const;
};

// "quick" (≤ 30 min per route on the shared 2-core machine) or "full"; InputError naming the
// allowed values otherwise.
CodesignBudget codesign_budget(const std::string& name);

// The learner route's training (stage `conditioned`).
struct ConditionedTrainingOptions {
  std::int64_t steps = 2'000'000;   // environment steps, all lanes
  int envs = 16;
  learning::PpoOptions ppo;         // default: learning::measured_ppo_recipe()
  learning::DesignDistributionOptions distribution;
  // No distribution update before this share of the budget (Schaff et al.'s
  // steps_before_robot_update): the returns of an untrained policy say nothing about bodies.
  double warmup_fraction = 0.2;
  int segment_iterations = 8;       // PPO iterations between checkpoints
  Design start;                     // μ⁽⁰⁾ and everything but the six parameters; preset `original`
  double clearance = 0.013;         // the search's penalty rule (SPEC §6)
  TaskOptions task;
  // The lanes' analytic contact model; ToJson records it only when not rolling, so the
  // settings (and stage key) of a run from before the flag stay as they were.
  ContactModel contact = kTaskContactModel;

  ConditionedTrainingOptions();
  bool IsValid(std::string* why = nullptr) const;
  nlohmann::json ToJson() const;  // everything that changes the result
};

struct ConditionedTrainingResult {
  Design found;                     // the distribution's mode as a body
  DesignParams mode_z{}, sigma{};   // normalized
  std::int64_t steps = 0;
  long episodes = 0, penalized = 0, updates = 0;
  bool finished = false;            // false when stopped by stop_after_segments
  double wall_s = 0.0;              // over all sessions
};

// Return of a penalized draw: a 20 s failure that made no progress, −time_penalty · ticks
// (−100 with the paper's task), the floor of an honest attempt.
double penalty_return(const TaskOptions& task);

// Trains (or with resume continues from dir/checkpoint.json) the design-conditioned policy.
// Files in dir: checkpoint.json (written every segment_iterations PPO iterations; the run
// restarts its lanes from it at every segment boundary, so a resumed run is the uninterrupted
// one bit for bit), history.csv (one row per distribution update), and at the end
// policy.json and found_design.json. stop_after_segments > 0 stops as if killed (tests).
ConditionedTrainingResult train_design_conditioned(const ConditionedTrainingOptions& options, std::uint64_t seed,
                                                   int threads, const std::filesystem::path& dir, bool resume,
                                                   std::ostream& log, int stop_after_segments = 0);

inline constexpr const char* kConditionedHistoryHeader =
    "update,steps,episodes,penalized,mean_return,success_rate,"
    "mu_m_s,mu_m_a,mu_m_b,mu_a,mu_r,mu_b,sigma_m_s,sigma_m_a,sigma_m_b,sigma_a,sigma_r,sigma_b,wall_s";

struct CodesignOptions {
  std::string route = "proxy";        // proxy | learner
  std::string budget_name = "quick";  // reported; `budget` holds the sizes used
  CodesignBudget budget = codesign_budget("quick");
  std::uint64_t seed = 0;
  int threads = 1;                    // results do not depend on it
  std::filesystem::path out;
  bool resume = false;                // continue the run in `out` (settings must match)
  learning::DesignDistributionOptions distribution;
  double warmup_fraction = 0.2;
  int segment_iterations = 8;
  int stop_after_segments = 0;        // learner route: stop as if killed (tests)
  // The analytic contact model of every stage (search proxy, conditioned lanes, fresh PPO,
  // the rows): the task's default for a new run. settings() records it as "contact" only
  // when not rolling, so a run without it (every run from before the flag) reads as rolling,
  // and its stages keep their keys.
  ContactModel contact = kTaskContactModel;

  bool IsValid(std::string* why = nullptr) const;
  nlohmann::json settings() const;    // everything that changes a result (not threads)
};

// The options a run in `dir` was started with (its checkpoint.json; contact rolling when it
// names none), for a --resume that gives no flags; InputError when the folder holds no
// co-design run.
CodesignOptions codesign_options_from_run(const std::filesystem::path& dir);

// Runs the route end to end (or continues it); returns result.json's content, or
// {"finished": false, ...} when stop_after_segments stopped it. InputError for invalid
// options, an existing run without resume, or a resume whose settings differ (named; another
// contact model than the run's in one line naming both), before anything is written.
nlohmann::json run_codesign(const CodesignOptions& options, std::ostream& log);

// Expected seconds of the route's stages on the shared 2-core machine with one thread, in
// run order: {search or conditioned, fresh_ppo, evaluate}. The stage engine's weights (its
// time-left estimate uses their ratios), in the unit of `fizzy reproduce`'s
// (experiments/stage_seconds.hpp).
std::array<double, 3> codesign_stage_seconds(const CodesignOptions& options);

// The rows of result.json as a few lines of text (the CLI's summary).
std::string codesign_report(const nlohmann::json& result);

}  // namespace fizzy::experiments
