#pragma once
// A trained policy as a goal-task Controller, so the evaluation harness
// (controllers/evaluation.hpp: run_trials, summarize) scores it exactly as it scores VMC:
//
//   const auto policy = fizzy::learning::load_policy("runs/ppo/policy.json");
//   auto results = run_trials(model, fizzy::learning::policy_controller_factory(*policy),
//                             analytic_simulator(rollout_integrator()), trials, options);
//
// The command is the deterministic action of the policy on task.observation().
#include <string>

#include "controllers/controller.hpp"
#include "learning/policy.hpp"

namespace fizzy::learning {

class PolicyController final : public Controller {
 public:
  // `policy` must outlive the controller; it must map the 12 task numbers to one action.
  explicit PolicyController(const Policy& policy);
  double command(const GoalTask& task) override { return policy_.act(task.observation()); }
  std::string name() const override { return policy_.algorithm(); }

 private:
  const Policy& policy_;
};

// One controller per worker; all share the (const, thread-safe) policy, which must outlive
// the factory and every controller it makes.
ControllerFactory policy_controller_factory(const Policy& policy);

}  // namespace fizzy::learning
