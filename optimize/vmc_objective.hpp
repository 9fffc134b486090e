#pragma once
// The real design-search objective (paper eq. (5), SPEC §6): the mean VMC time to target over
// n_trials random trials, scored by controllers/evaluation.hpp's vmc_proxy_scores, in
// parallel over (design, trial) and deterministic for any thread count.
#include <nlohmann/json.hpp>

#include "controllers/evaluation.hpp"
#include "optimize/design_search.hpp"

namespace fizzy::optimize {

// Candidates θ are completed with `base` (R, motor, ...) and scored on the trial set drawn
// from the generation seed. `threads` 0: all cores.
BatchObjective vmc_proxy_objective(const Design& base, const ProxyOptions& options, int threads);

// What a checkpoint records about this objective (a resume must match it).
nlohmann::json vmc_objective_info(const ProxyOptions& options);

}  // namespace fizzy::optimize
