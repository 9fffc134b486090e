#pragma once
// Where a learner's wall time goes, shared by PPO and SAC (and the training driver).

namespace fizzy::learning {

struct TrainerTimes {
  double rollout_seconds = 0.0;  // env stepping and action inference
  double update_seconds = 0.0;   // gradient updates
};

}  // namespace fizzy::learning
