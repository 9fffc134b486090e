#include "learning/pendulum_eval.hpp"

#include <cmath>
#include <ostream>

#include <nlohmann/json.hpp>

#include "common/error.hpp"
#include "common/random.hpp"
#include "learning/pendulum.hpp"

namespace fizzy::learning {

PendulumEvaluation evaluate_pendulum(const Policy& policy, int episodes, std::uint64_t seed) {
  if (episodes < 1) throw InputError("--episodes must be >= 1");
  PendulumEnv env;
  if (policy.obs_dim() != env.obs_dim() || policy.act_dim() != env.act_dim()) {
    throw InputError("--controller: the policy's obs/action sizes are not Pendulum's (3, 1)");
  }
  PendulumEvaluation r;
  r.episodes = episodes;
  Eigen::VectorXd obs(env.obs_dim());
  for (int e = 0; e < episodes; ++e) {
    env.reset(derive_seed(seed, static_cast<std::uint64_t>(e)), obs);
    double ret = 0.0;
    for (;;) {
      const Eigen::VectorXd a = policy.action(obs);
      const EnvStepInfo info = env.step(a, obs);
      ret += info.reward;
      if (info.terminated || info.truncated) break;
    }
    r.returns.push_back(ret);
  }
  double sum = 0.0, sq = 0.0;
  r.min_return = r.returns[0];
  r.max_return = r.returns[0];
  for (double x : r.returns) {
    sum += x;
    r.min_return = std::min(r.min_return, x);
    r.max_return = std::max(r.max_return, x);
  }
  r.mean_return = sum / episodes;
  for (double x : r.returns) sq += (x - r.mean_return) * (x - r.mean_return);
  r.std_return = std::sqrt(sq / episodes);
  return r;
}

void evaluate_pendulum_command(const std::string& controller, int episodes, std::uint64_t seed,
                               bool json, std::ostream& out) {
  const auto policy = load_policy(controller);
  if (policy->env() != "pendulum") {
    throw InputError("--controller: '" + controller + "' was trained on '" + policy->env() +
                     "', not pendulum");
  }
  const PendulumEvaluation r = evaluate_pendulum(*policy, episodes, seed);
  if (json) {
    nlohmann::json j = {{"env", "pendulum"},          {"controller", controller},
                        {"algorithm", policy->algorithm()}, {"episodes", r.episodes},
                        {"seed", seed},               {"mean_return", r.mean_return},
                        {"std_return", r.std_return}, {"min_return", r.min_return},
                        {"max_return", r.max_return}};
    out << j.dump(2) << "\n";
  } else {
    out << policy->algorithm() << " on pendulum: mean return " << r.mean_return << " +- "
        << r.std_return << " over " << r.episodes << " episodes\n";
  }
}

}  // namespace fizzy::learning
