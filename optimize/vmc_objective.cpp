#include "optimize/vmc_objective.hpp"

namespace fizzy::optimize {

BatchObjective vmc_proxy_objective(const Design& base, const ProxyOptions& options, int threads) {
  return [base, options, threads](const std::vector<DesignParams>& candidates,
                                  std::uint64_t generation_seed) {
    std::vector<Design> designs;
    designs.reserve(candidates.size());
    for (const auto& theta : candidates) designs.push_back(with_design_params(base, theta));
    return vmc_proxy_scores(designs, generation_seed, options, threads);
  };
}

nlohmann::json vmc_objective_info(const ProxyOptions& options) {
  return {{"name", "vmc_proxy"},
          {"trials", options.n_trials},
          {"time_limit_s", options.task.time_limit},
          {"vmc", {{"K", options.vmc.K}, {"epsilon", options.vmc.epsilon},
                   {"carrot", options.vmc.carrot}, {"stiffen", options.vmc.stiffen}}},
          {"rk4_step_s", options.integrator.rk4_step}};
}

}  // namespace fizzy::optimize
