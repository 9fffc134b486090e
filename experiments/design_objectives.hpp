#pragma once
// The design-search objectives of `fizzy optimize --objective vmc|ppo` (issue 12 §1), both
// evaluated through a JobPool so that a generation's candidates scatter over MPI ranks.
//
//   vmc: the paper's proxy, mean VMC time to target over the generation's trial set
//        (optimize/vmc_objective.hpp), the candidates split into one job per rank;
//   ppo: PPO trained from scratch on each candidate for a fixed budget, scored by the
//        deterministic policy's mean time to target on one fixed trial set
//        (learning/design_training.hpp) — the same meaning and sign as the proxy.
//
// PPO seeds. A candidate θ trains with
//   seed_θ = derive_seed(derive_seed(run_seed, 11), key(θ)),  key = FNV-1a of θ's JSON,
// and is evaluated on random_trials(derive_seed(run_seed, 12), eval_trials) whatever the
// generation: its score is a function of (run seed, θ, settings) only. That is what makes
// each design's training a cached unit: DIR/designs/<key>.json holds the job and its
// result, written atomically by rank 0 as soon as the result arrives; a killed run loses at
// most the designs in flight, and a rerun (or a resume) reuses every finished one. A record
// is used only if its job equals the one asked for (a hash collision or a record of other
// settings is recomputed, never trusted), and an unreadable record is recomputed.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "controllers/evaluation.hpp"
#include "experiments/job_pool.hpp"
#include "learning/design_training.hpp"
#include "optimize/design_search.hpp"
#include "optimize/vmc_objective.hpp"

namespace fizzy::experiments {

// Finished jobs kept as files, keyed by the job (without "threads").
class JobCache {
 public:
  explicit JobCache(std::filesystem::path dir) : dir_(std::move(dir)) {}
  std::optional<nlohmann::json> find(const nlohmann::json& job) const;
  void store(const nlohmann::json& job, const nlohmann::json& result) const;
  std::filesystem::path file(const nlohmann::json& job) const;
  // Jobs in `jobs` not in the cache are run on `pool` (each stored as it arrives); the
  // results of all, in order.
  std::vector<nlohmann::json> run(JobPool& pool, const std::vector<nlohmann::json>& jobs,
                                  const std::function<void(std::size_t done, std::size_t total)>& progress = {}) const;

 private:
  std::filesystem::path dir_;
};

optimize::BatchObjective pooled_vmc_objective(const Design& base, const optimize::ProxyOptions& proxy, int threads,
                                              JobPool& pool);

struct PpoObjectiveOptions {
  learning::DesignTrainingOptions training;  // budget, recipe, eval trials (default 100)
  std::uint64_t seed = 0;                    // the run seed
  int threads = 1;                           // per rank; results do not depend on it
  std::filesystem::path cache_dir;           // DIR/designs
  // Called on rank 0 after each design (done, total of the batch).
  std::function<void(std::size_t, std::size_t)> progress;
};

std::uint64_t ppo_design_seed(std::uint64_t run_seed, const DesignParams& theta);
std::uint64_t ppo_trial_seed(std::uint64_t run_seed);

// What a checkpoint records about the PPO objective; a resume must match it.
nlohmann::json ppo_objective_info(const learning::DesignTrainingOptions& training);

optimize::BatchObjective ppo_objective(const PpoObjectiveOptions& options, JobPool& pool);

// Every field where two settings objects differ, as "training.steps = 2000 (checkpoint:
// 1000); ..." (one line); empty when equal. For resume errors that name the settings.
std::string settings_differences(const nlohmann::json& now, const nlohmann::json& then, const std::string& path = "");

}  // namespace fizzy::experiments
