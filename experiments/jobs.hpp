#pragma once
// The units of work a JobPool scatters (experiments/job_pool.hpp), as JSON so that a job
// travels between MPI ranks as text and carries everything its result depends on (a rank
// needs no flags, checkpoint or shared state). Results depend only on the job: the same
// job gives the same bytes on any rank and with any "threads" (the one field that does not
// change a result).
//
//   {"kind": "vmc_proxy", "base": Design, "thetas": [[6]...], "seed": u64, "proxy": info, "threads": T}
//       → {"scores": [...]}   VMC proxy scores of the candidates on the trial set of `seed`
//   {"kind": "ppo_design", "design": Design, "seed": u64, "trial_seed": u64,
//    "training": DesignTrainingOptions, "threads": T}
//       → {"score", "summary", "steps", "train_seconds", "eval_seconds"}; under a contact
//         model other than rolling, a training whose simulation diverged gives
//         {"score": time limit, "summary": null, "steps": null, "diverged": message, ...}
//   {"kind": "vmc_row", "design": Design, "proxy": info, "proxy_seed": u64, "trial_seed": u64,
//    "trials": n, "threads": T}
//       → {"proxy_score", "summary"}   the proxy as the search sees it and a Table I VMC row
// Both VMC jobs run under the contact model of "proxy" (its "contact", absent: rolling), the
// PPO job trains and scores under the one of "training" (DesignTrainingOptions::contact).
#include <cstdint>
#include <functional>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/evaluation.hpp"
#include "dynamics/design.hpp"
#include "learning/design_training.hpp"
#include "optimize/vmc_objective.hpp"

namespace fizzy::experiments {

// Runs any job above; std::invalid_argument for an unknown kind.
nlohmann::json run_job(const nlohmann::json& job);

// The "ppo_design" job as run_job runs it, with `train` in place of learning::train_and_score:
// the seam through which a test makes a training diverge. Under the task's hybrid RK4 no
// known training diverges any more (docs/dynamics.md §12.2: the ideal torque source follows
// its spin under rk4_rotation_limit, the chatter is fixed), so the branch that scores a
// diverged training (an EnvDiverged) as the time limit has no other trigger.
using DesignTrainer = std::function<learning::DesignTrainingResult(
    const Design& design, const learning::DesignTrainingOptions& training, std::uint64_t seed,
    const std::vector<TrialSpec>& trials, int threads)>;
nlohmann::json run_ppo_design_job(const nlohmann::json& job, const DesignTrainer& train);

nlohmann::json vmc_proxy_job(const Design& base, const std::vector<DesignParams>& thetas,
                             std::uint64_t seed, const optimize::ProxyOptions& proxy, int threads);
nlohmann::json ppo_design_job(const Design& design, std::uint64_t seed, std::uint64_t trial_seed,
                              const learning::DesignTrainingOptions& training, int threads);
nlohmann::json vmc_row_job(const Design& design, const optimize::ProxyOptions& proxy, std::uint64_t proxy_seed,
                           std::uint64_t trial_seed, int trials, int threads);

// A stable 64-bit key of a JSON value (FNV-1a over its compact dump): names cache files and
// derives per-design seeds. JSON prints doubles round-trip exact, so equal designs give
// equal keys and designs one ulp apart give different ones.
std::uint64_t json_key(const nlohmann::json& j);
std::string hex_key(std::uint64_t key);

}  // namespace fizzy::experiments
