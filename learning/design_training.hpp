#pragma once
// One design's learned-controller score (issue 12 §1): PPO trained from scratch on the
// design for a fixed budget, then its deterministic policy evaluated on a trial set. The
// score has the VMC proxy's meaning and sign (controllers/evaluation.hpp, paper eq. (5)):
//
//   J_PPO(θ) = (1/n) Σ_i t_i,   t_i = arrival time of trial i, or the time limit (20 s) on failure,
//
// lower is better. Training is the `fizzy train --env fizzy --algorithm ppo` run with the
// same seed, envs and options (same streams: environments from derive_seed(seed, 0), the
// learner's from the seed), so a score can be checked by training the design by hand, and
// it is bit-identical for any thread count.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/field_list.hpp"
#include "controllers/evaluation.hpp"
#include "dynamics/design.hpp"
#include "learning/policy.hpp"
#include "learning/ppo.hpp"

namespace fizzy::learning {

// The measured PPO recipe of docs/learning.md ("What the PPO recipe changes"): the paper's
// Fizzy settings plus 512-step rollouts, minibatch 512 and a learning rate annealed linearly
// to 0 at the run's budget (90.6 / 90.8 / 90.8 % success on `original` at 6M steps, 3 seeds).
PpoOptions measured_ppo_recipe();

struct DesignTrainingOptions {
  std::int64_t steps = 1'000'000;  // training budget per design, environment steps (all envs)
  int envs = 16;                   // vector-environment lanes (the paper's 16)
  PpoOptions ppo = measured_ppo_recipe();
  int eval_trials = 100;           // trials of the score (a fixed set, see design_trials)
  TaskOptions task;
  // The analytic contact model of training and scoring (dynamics/simulator.hpp; default the
  // task's, hybrid). Not in Fields(): ToJson writes "contact" only when not rolling, so a
  // rolling record (and every cached score from before the option) keeps its bytes and its
  // cache key, and FromJson reads an absent "contact" as rolling.
  ContactModel contact = kTaskContactModel;

  bool IsValid(std::string* why = nullptr) const;
  // Everything that changes a score, once (common/field_list.hpp); a cached score is reused
  // only when ToJson matches. Of the task only the time limit changes a score.
  static constexpr auto Fields() {
    using F = DesignTrainingOptions;
    using json_fields::field;
    return std::tuple{field("steps", &F::steps), field("envs", &F::envs), field("eval_trials", &F::eval_trials),
                      field("time_limit_s", &F::task, &TaskOptions::time_limit),
                      json_fields::custom("ppo", &F::ppo, &ppo_to_json, &ppo_from_json)};
  }
  nlohmann::json ToJson() const;
  // Inverse of ToJson (every field required but "contact", absent: rolling; "ppo" over
  // PpoOptions' defaults); InputError naming a bad field.
  static DesignTrainingOptions FromJson(const nlohmann::json& j);

 private:
  static nlohmann::json ppo_to_json(const PpoOptions& o) { return o.ToJson(); }
  static PpoOptions ppo_from_json(const nlohmann::json& j, const std::string&) {
    return PpoOptions::FromJson(j, PpoOptions{});
  }
};

struct DesignTrainingResult {
  double score = 0.0;            // J_PPO above, s
  EvaluationSummary summary;     // the same trials as Table I metrics
  std::int64_t steps = 0;        // steps trained (the budget rounded up to whole rollouts)
  double train_seconds = 0.0;    // wall time of training (not part of any result file's identity)
  double eval_seconds = 0.0;
};

// Trains PPO on `design` with `seed` and scores the policy on `trials`; the policy is
// returned through *policy when given. `threads` steps the environments and the evaluation
// (results do not depend on it). InputError for invalid options or a non-physical design.
DesignTrainingResult train_and_score(const Design& design, const DesignTrainingOptions& options,
                                     std::uint64_t seed, const std::vector<TrialSpec>& trials,
                                     int threads, std::unique_ptr<Policy>* policy = nullptr);

// Mean time to target with failures counted as the time limit (the score above) and
// the VMC proxy's rule, over results of run_trials.
double mean_time_to_target(const std::vector<TrialResult>& results, double time_limit);

}  // namespace fizzy::learning
