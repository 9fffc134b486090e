#pragma once
// Training runs behind `fizzy train`: builds the vectorized environments and the learner,
// runs to a step budget, and writes into the output folder
//   policy.json      the deterministic policy (learning/policy.hpp format)
//   checkpoint.json  the learner's full state and the run's configuration (--resume)
//   progress.csv     one row per log interval (the training curve; eval_* columns are
//                    filled on the rows where a deterministic evaluation ran)
//   summary.json     budget, wall time, steps/s for rollout and training, last returns
// Results depend only on the configuration and the seed, not on the thread count.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/field_list.hpp"
#include "dynamics/simulator.hpp"
#include "learning/env.hpp"

namespace fizzy {
class Model;
}

namespace fizzy::learning {

// The learners TrainConfig::algorithm names.
enum class Algorithm { kPpo, kSac };
// "ppo" | "sac"; nullopt for any other name.
std::optional<Algorithm> algorithm_named(const std::string& name);

struct TrainConfig {
  std::string algorithm = "ppo";   // ppo | sac
  std::string env = "pendulum";    // pendulum | fizzy
  std::string design = "original"; // fizzy: preset name or design JSON file
  // fizzy: analytic contact model, rolling | hybrid; empty: the task's (kTaskContactModel,
  // hybrid), or on --resume the checkpoint's (a different one given with --resume is
  // refused; a checkpoint without the field, from before the option, is rolling).
  std::string contact;
  // fizzy: --constants spec|paper-calibrated|FILE (controllers/constants.hpp), the motor of a
  // preset design; empty: spec, or on resume the checkpoint's (another is refused).
  std::string constants;
  std::int64_t steps = 0;          // total environment steps (all envs together)
  int envs = 0;                    // 0: default (fizzy 16; pendulum PPO 4, SAC 1)
  std::uint64_t seed = 0;
  int threads = 1;                 // env-stepping threads; results do not depend on it
  std::filesystem::path out;
  std::filesystem::path resume;    // a previous run's folder: continue from its checkpoint
  nlohmann::json options = nlohmann::json::object();  // algorithm option overrides
  std::int64_t log_every = 0;      // steps between progress rows; 0: automatic
  std::int64_t checkpoint_every = 0;  // steps between checkpoints; 0: only at the end
  // Deterministic evaluation of the current policy on a fixed held-out set of episodes
  // (pendulum: 200-step episodes; fizzy: goal-task trials through the evaluation
  // harness): every eval_every steps (0: never) and at the end, eval_episodes each
  // (0: no evaluation).
  std::int64_t eval_every = 0;
  int eval_episodes = 0;

  bool IsValid(std::string* why = nullptr) const;
};

struct TrainSummary {
  std::string algorithm, env;
  std::int64_t steps = 0;           // total, including a resumed run's earlier steps
  std::int64_t steps_this_run = 0;
  long episodes = 0;
  double wall_seconds = 0.0;     // this invocation
  double rollout_seconds = 0.0;  // env stepping + action inference
  double update_seconds = 0.0;   // gradient updates
  double ep_return_mean = 0.0;   // last 100 training episodes (stochastic policy)
  double success_rate = 0.0;     // last 100 training episodes
  // Final deterministic evaluation (NaN without --eval-episodes).
  double eval_return = std::nan("");
  double eval_success_rate = std::nan("");
  double eval_median_time = std::nan("");
  // "ppo on pendulum: 200000 steps in 41.2 s (4850 steps/s; rollout 20000 steps/s) ..."
  std::string BriefReport() const;
  // The JSON fields, once (common/field_list.hpp); numbers that may be unset are null.
  static constexpr auto Fields() {
    using F = TrainSummary;
    using json_fields::field;
    using json_fields::nullable_number;
    return std::tuple{field("algorithm", &F::algorithm),
                      field("env", &F::env),
                      field("steps", &F::steps),
                      field("steps_this_run", &F::steps_this_run),
                      field("episodes", &F::episodes),
                      field("wall_seconds", &F::wall_seconds),
                      field("rollout_seconds", &F::rollout_seconds),
                      field("update_seconds", &F::update_seconds),
                      nullable_number("ep_return_mean", &F::ep_return_mean),
                      nullable_number("success_rate", &F::success_rate),
                      nullable_number("eval_return", &F::eval_return),
                      nullable_number("eval_success_rate", &F::eval_success_rate),
                      nullable_number("eval_median_time_s", &F::eval_median_time)};
  }
  nlohmann::json ToJson() const;
  // Inverse of ToJson (null numbers read as NaN; every field required, other keys such as
  // summary.json's run settings ignored); InputError naming a missing or wrong field.
  static TrainSummary FromJson(const nlohmann::json& j);
};

// Makes environments of the named kind; fizzy envs share `model`, which must outlive them.
EnvFactory make_env_factory(const std::string& env, const Model* model,
                            ContactModel contact = kTaskContactModel);

// Runs the training; progress lines go to `log`. InputError for a bad configuration.
TrainSummary train(const TrainConfig& config, std::ostream& log);

}  // namespace fizzy::learning
