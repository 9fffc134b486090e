#include "learning/fizzy_env.hpp"

#include "controllers/evaluation.hpp"

namespace fizzy::learning {

namespace {
IntegratorOptions env_integrator(ContactModel contact) {
  IntegratorOptions o = rollout_integrator();
  o.contact = contact;
  return o;
}
}  // namespace

FizzyEnv::FizzyEnv(const Model& model, const TaskOptions& task, ContactModel contact)
    : task_(model, task, analytic_simulator(env_integrator(contact))(model)) {}

void FizzyEnv::reset(std::uint64_t seed, Eigen::Ref<Eigen::VectorXd> obs) {
  obs = task_.reset(seed);
}

EnvStepInfo FizzyEnv::step(const Eigen::Ref<const Eigen::VectorXd>& action,
                           Eigen::Ref<Eigen::VectorXd> obs) {
  const StepResult r = task_.step(action[0]);
  obs = r.obs;
  return info(r);
}

EnvStepInfo FizzyEnv::info(const StepResult& r) {
  EnvStepInfo info;
  info.reward = r.reward;
  info.terminated = r.success;
  info.truncated = r.done && !r.success;
  info.success = r.success;
  return info;
}

}  // namespace fizzy::learning
