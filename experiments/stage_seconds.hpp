#pragma once
// Expected seconds of the pipelines' common stages on the shared 2-core machine, one thread:
// the stage engine's weights (Stage::weight), of which only the ratios enter its time-left
// estimate. `fizzy reproduce` and `fizzy codesign` use the same ones, so their stages are
// weighed in one unit.
#include <cstdint>

#include "dynamics/simulator.hpp"

namespace fizzy::experiments {

// CMA-ES over the VMC proxy: ~4e-4 s per simulated trial.
inline double proxy_search_seconds(int population, int generations, int trials) {
  return 4e-4 * population * generations * trials;
}

// PPO on one body in the SIMD lanes: ~33,000 steps/s rolling, ~13,000 hybrid.
inline double ppo_training_seconds(std::int64_t steps, ContactModel contact) {
  return static_cast<double>(steps) / (contact == ContactModel::kHybrid ? 13000.0 : 33000.0);
}

// SAC (the paper's settings): ~1,700 steps/s, its updates (not the contact model) the cost.
inline double sac_training_seconds(std::int64_t steps) { return static_cast<double>(steps) / 1700.0; }

}  // namespace fizzy::experiments
