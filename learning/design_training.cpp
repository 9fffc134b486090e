#include "learning/design_training.hpp"

#include <chrono>
#include <memory>

#include "common/error.hpp"
#include "common/random.hpp"
#include "common/run_clock.hpp"
#include "dynamics/model.hpp"
#include "dynamics/simulator.hpp"
#include "learning/fizzy_env.hpp"
#include "learning/policy_controller.hpp"
#include "learning/thread_pool.hpp"
#include "learning/vec_env.hpp"

namespace fizzy::learning {

namespace {
// The environment stream of learning/train.cpp (kEnvStream): the same seed trains the same
// policy here and under `fizzy train`.
constexpr std::uint64_t kEnvStream = 0;
}  // namespace

PpoOptions measured_ppo_recipe() {
  PpoOptions o;
  o.n_steps = 512;
  o.batch_size = 512;
  o.lr_schedule = "linear";
  return o;
}

bool DesignTrainingOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (steps < 1) return fail("--ppo-steps must be >= 1");
  if (envs < 1 || envs > 4096) return fail("--ppo-envs must be in [1, 4096]");
  if (eval_trials < 1) return fail("--ppo-trials must be >= 1");
  std::string sub;
  if (!ppo.IsValid(&sub)) return fail("PPO options: " + sub);
  if (!task.IsValid(&sub)) return fail("task options: " + sub);
  return true;
}

nlohmann::json DesignTrainingOptions::ToJson() const {
  nlohmann::json j = json_fields::fields_to_json(*this);
  if (contact != ContactModel::kRolling) j["contact"] = to_string(contact);
  return j;
}

DesignTrainingOptions DesignTrainingOptions::FromJson(const nlohmann::json& j) {
  DesignTrainingOptions o;
  json_fields::require_object(j, "training");
  nlohmann::json fields = j;
  fields.erase("contact");
  json_fields::fields_from_json(fields, "training", o, json_fields::Missing::kRefuse);
  o.contact = recorded_contact(j, "training");  // absent: written before the option, or rolling
  std::string why;
  if (!o.IsValid(&why)) throw InputError(why);
  return o;
}

double mean_time_to_target(const std::vector<TrialResult>& results, double time_limit) {
  // Summed in trial order, as optimize::vmc_proxy_scores does.
  double sum = 0.0;
  for (const TrialResult& r : results) sum += r.success ? r.time : time_limit;
  return results.empty() ? time_limit : sum / static_cast<double>(results.size());
}

DesignTrainingResult train_and_score(const Design& design, const DesignTrainingOptions& options,
                                     std::uint64_t seed, const std::vector<TrialSpec>& trials,
                                     int threads, std::unique_ptr<Policy>* policy_out) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  if (trials.empty()) throw InputError("train_and_score: no evaluation trials");
  const Model model(design);  // InputError for a non-physical design
  DesignTrainingResult r;

  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::unique_ptr<Env>> envs;
  for (int i = 0; i < options.envs; ++i) {
    envs.push_back(std::make_unique<FizzyEnv>(model, options.task, options.contact));
  }
  ThreadPool pool(threads < 1 ? 1 : threads);
  VecEnv venv(std::move(envs), derive_seed(seed, kEnvStream), pool);
  PpoTrainer trainer(options.ppo, venv, seed);
  trainer.set_schedule_horizon(options.steps);
  while (trainer.steps() < options.steps) trainer.iterate();
  r.steps = trainer.steps();
  r.train_seconds = seconds_since(t0);

  const auto t1 = std::chrono::steady_clock::now();
  auto policy = std::make_unique<Policy>(trainer.policy("fizzy"));
  EvaluationOptions eo;
  eo.task = options.task;
  eo.threads = threads < 1 ? 1 : threads;
  // The proxy's integrator (no contact monitor): the score is time to target only, like VMC's;
  // under the contact model the policy was trained on.
  IntegratorOptions io = proxy_integrator();
  io.contact = options.contact;
  const std::vector<TrialResult> results =
      run_trials(model, policy_controller_factory(*policy), analytic_simulator(io), trials, eo);
  r.score = mean_time_to_target(results, options.task.time_limit);
  r.summary = summarize(results);
  r.eval_seconds = seconds_since(t1);
  if (policy_out) *policy_out = std::move(policy);
  return r;
}

}  // namespace fizzy::learning
