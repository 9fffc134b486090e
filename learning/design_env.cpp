#include "learning/design_env.hpp"

#include "common/error.hpp"
#include "controllers/evaluation.hpp"
#include "dynamics/model.hpp"

namespace fizzy::learning {

IntegratorOptions codesign_integrator(ContactModel contact) {
  IntegratorOptions o = rollout_integrator();
  o.contact = contact;
  return o;
}

void design_observation(const Eigen::Ref<const Eigen::VectorXd>& task_obs, const DesignParams& z,
                        Eigen::Ref<Eigen::VectorXd> out) {
  out.head(kDesignObsOffset) = task_obs.head(kDesignObsOffset);
  for (int k = 0; k < kNumDesignParams; ++k) out[kDesignObsOffset + k] = z[k];
  out.tail(2) = task_obs.tail(2);
}

DesignConditionedEnv::DesignConditionedEnv(const DesignDistribution& distribution, DesignBody body,
                                           const DesignParams& fallback_z, const TaskOptions& task,
                                           double penalty_return, ContactModel contact)
    : dist_(distribution), body_(std::move(body)), fallback_z_(fallback_z), task_options_(task),
      penalty_return_(penalty_return), contact_(contact) {
  if (!body_ || !body_(fallback_z_)) {
    throw InputError("design-conditioned env: the fallback design must have a body");
  }
}

void DesignConditionedEnv::reset(std::uint64_t seed, Eigen::Ref<Eigen::VectorXd> obs) {
  Rng rng(derive_seed(seed, kDesignStream));
  std::optional<Design> design;
  for (int draw = 0; draw < kMaxDraws && !design; ++draw) {
    z_ = dist_.sample(rng, &eps_);
    design = body_(z_);
    if (!design) episodes_.push_back({z_, eps_, penalty_return_, false, true});
  }
  if (!design) {
    // Practically unreachable (the distribution would have to sit in the penalized region
    // with σ ≥ σ_min for 100 draws); the fallback's ε is not a draw, so it is never scored.
    z_ = fallback_z_;
    eps_.fill(0.0);
    design = body_(z_);
  }
  // The task keeps a reference to its model: the new task is built before the old model goes.
  auto model = std::make_unique<Model>(*design);
  task_ = std::make_unique<GoalTask>(*model, task_options_, analytic_simulator(codesign_integrator(contact_))(*model));
  model_ = std::move(model);
  ret_ = 0.0;
  design_observation(task_->reset(seed), z_, obs);
}

EnvStepInfo DesignConditionedEnv::step(const Eigen::Ref<const Eigen::VectorXd>& action,
                                       Eigen::Ref<Eigen::VectorXd> obs) {
  const StepResult r = task_->step(action[0]);
  design_observation(r.obs, z_, obs);
  ret_ += r.reward;
  EnvStepInfo info;
  info.reward = r.reward;
  info.terminated = r.success;
  info.truncated = r.done && !r.success;
  info.success = r.success;
  if (r.done) episodes_.push_back({z_, eps_, ret_, r.success, false});
  return info;
}

std::vector<DesignEpisode> DesignConditionedEnv::take_episodes() {
  std::vector<DesignEpisode> out;
  out.swap(episodes_);
  return out;
}

DesignConditionedController::DesignConditionedController(const Policy& policy, const DesignParams& z)
    : policy_(policy), z_(z), obs_(kDesignObsDim) {
  if (policy.obs_dim() != kDesignObsDim || policy.act_dim() != 1) {
    throw InputError("policy: expects " + std::to_string(policy.obs_dim()) + " observations and " +
                     std::to_string(policy.act_dim()) + " actions, the design-conditioned task has " +
                     std::to_string(kDesignObsDim) + " and 1");
  }
}

double DesignConditionedController::command(const GoalTask& task) {
  design_observation(task.observation(), z_, obs_);
  return policy_.act(obs_);
}

ControllerFactory design_conditioned_controller_factory(const Policy& policy, const DesignParams& z) {
  DesignConditionedController check(policy, z);  // fail here, on the caller's thread
  return [&policy, z] { return std::make_unique<DesignConditionedController>(policy, z); };
}

}  // namespace fizzy::learning
