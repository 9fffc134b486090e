#pragma once
// The real design-search objective (paper eq. (5), SPEC §6): the mean VMC time to target over
// n_trials random trials, in parallel over (design, trial) and deterministic for any thread
// count. The trials run on controllers/evaluation.hpp's task and integrator choice.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/field_list.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/model.hpp"
#include "optimize/design_search.hpp"

namespace fizzy::optimize {

// Design-search proxy (paper eq. 5, SPEC §6): mean VMC time to target over the trials.
struct ProxyOptions {
  int n_trials = 20;
  VmcOptions vmc;
  TaskOptions task;
  IntegratorOptions integrator = proxy_integrator();
  // (model, trial) pairs in flight per worker, their RK4 right-hand sides in SIMD lanes
  // (controllers/lanes.hpp); 1: one at a time. The scores are the same bits either way.
  int lanes = kLaneWidth;
  bool IsValid(std::string* why = nullptr) const;
  // What changes a score, once (common/field_list.hpp): the fields of the checkpoint record
  // below. lanes and the integrator's method do not change a score and are not recorded.
  static constexpr auto Fields() {
    using F = ProxyOptions;
    using json_fields::field;
    return std::tuple{field("trials", &F::n_trials), field("time_limit_s", &F::task, &TaskOptions::time_limit),
                      field("vmc", &F::vmc), field("rk4_step_s", &F::integrator, &IntegratorOptions::rk4_step)};
  }
};

// Scores every model on the same trial set (common random numbers) drawn from trial_seed.
// The models are the candidates as the design search built and checked them once
// (admissible_model); nothing is rebuilt here. Parallel over (model, trial).
std::vector<double> vmc_proxy_scores(const std::vector<Model>& models, std::uint64_t trial_seed,
                                     const ProxyOptions& options, int threads);

// Every (model, trial) outcome behind those scores: VMC on model m with vmc[m] (or vmc[0]
// for every model when vmc has one entry), trial i of the set drawn from trial_seed, at
// index m * n_trials + i. time is the arrival time, or the time limit on failure. The
// same (model, trial) pairs, lanes and thread rule as vmc_proxy_scores, which is its mean;
// the calibration (experiments/calibration.hpp) reads the whole distribution.
struct ProxyTrialTimes {
  std::vector<double> time;
  std::vector<char> success;
};
ProxyTrialTimes vmc_proxy_trial_times(const std::vector<Model>& models, const std::vector<VmcOptions>& vmc,
                                      std::uint64_t trial_seed, const ProxyOptions& options, int threads);

// The same for designs that may be non-physical (a Python list, a hand-written set): those
// score the time limit without simulating (design_error, no exception), the others as above.
std::vector<double> vmc_proxy_design_scores(const std::vector<Design>& designs,
                                            std::uint64_t trial_seed, const ProxyOptions& options,
                                            int threads);

// The candidates' models scored on the trial set drawn from the generation seed.
// `threads` 0: all cores.
BatchObjective vmc_proxy_objective(const ProxyOptions& options, int threads);

// What a checkpoint records about this objective (a resume must match it): the field list
// plus "name": "vmc_proxy" and, when not rolling, "contact"; and the options read back from
// that record (every field required; InputError "VMC proxy settings: ..." when malformed).
nlohmann::json vmc_objective_info(const ProxyOptions& options);
ProxyOptions proxy_options_from_info(const nlohmann::json& info);

}  // namespace fizzy::optimize
