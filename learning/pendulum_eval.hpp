#pragma once
// Deterministic evaluation of a trained Pendulum-v1 policy (`fizzy evaluate --env
// pendulum`): episode e starts from derive_seed(seed, e) and runs the full 200 steps.
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "learning/policy.hpp"

namespace fizzy::learning {

struct PendulumEvaluation {
  int episodes = 0;
  double mean_return = 0.0;
  double std_return = 0.0;  // population std over episodes
  double min_return = 0.0, max_return = 0.0;
  std::vector<double> returns;
};

PendulumEvaluation evaluate_pendulum(const Policy& policy, int episodes, std::uint64_t seed);

// The command: loads the policy file (or DIR/policy.json), evaluates, prints
// {"env": "pendulum", "episodes", "mean_return", "std_return", "min_return", "max_return",
// "seed", "controller"} as JSON if `json`, else one line. InputError for a bad file or a
// policy that is not a Pendulum policy.
void evaluate_pendulum_command(const std::string& controller, int episodes, std::uint64_t seed,
                               bool json, std::ostream& out);

}  // namespace fizzy::learning
