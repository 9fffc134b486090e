#include "learning/policy_controller.hpp"

#include "common/error.hpp"

namespace fizzy::learning {

PolicyController::PolicyController(const Policy& policy) : policy_(policy) {
  if (policy.obs_dim() != kObsDim || policy.act_dim() != 1) {
    throw InputError("policy: expects " + std::to_string(policy.obs_dim()) + " observations and " +
                     std::to_string(policy.act_dim()) + " actions, the goal task has " +
                     std::to_string(kObsDim) + " and 1 (was it trained on fizzy?)");
  }
}

ControllerFactory policy_controller_factory(const Policy& policy) {
  PolicyController check(policy);  // fail here, on the caller's thread, not in a worker
  return [&policy] { return std::make_unique<PolicyController>(policy); };
}

}  // namespace fizzy::learning
