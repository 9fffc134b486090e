#include "experiments/jobs.hpp"

#include <cstdio>
#include <memory>
#include <stdexcept>

#include "common/error.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/model.hpp"
#include "learning/vec_env.hpp"
#include "optimize/vmc_objective.hpp"

namespace fizzy::experiments {

namespace {

int threads_of(const nlohmann::json& job) { return job.value("threads", 1); }

nlohmann::json run_vmc_proxy(const nlohmann::json& job) {
  // The thetas are admissible candidates of the sender's search: a non-physical one is a
  // malformed job (Model throws InputError), not a design to skip.
  const Design base = design_from_json(job.at("base"), "job.base");
  std::vector<Model> models;
  for (const auto& t : job.at("thetas")) models.emplace_back(with_design_params(base, t.get<DesignParams>()));
  const optimize::ProxyOptions proxy = optimize::proxy_options_from_info(job.at("proxy"));
  return {{"scores", optimize::vmc_proxy_scores(models, job.at("seed").get<std::uint64_t>(), proxy, threads_of(job))}};
}

}  // namespace

nlohmann::json run_ppo_design_job(const nlohmann::json& job, const DesignTrainer& train) {
  const Design design = design_from_json(job.at("design"), "job.design");
  const auto training = learning::DesignTrainingOptions::FromJson(job.at("training"));
  const auto trials = random_trials(job.at("trial_seed").get<std::uint64_t>(), training.eval_trials);
  learning::DesignTrainingResult r;
  try {
    r = train(design, training, job.at("seed").get<std::uint64_t>(), trials, threads_of(job));
  } catch (const learning::EnvDiverged& e) {
    // The hybrid contact model's RK4 can still blow up in a rare sliding or flight state
    // (docs/dynamics.md §12.2: its finest-level energy test makes such a step non-finite, which
    // VecEnv reports as EnvDiverged); a run on it scores the design as a failure on every trial
    // (the time limit, as a non-finite evaluation trial counts), saying so, instead of
    // ending the study. Under the rolling model a divergence stays an error (issue 13: an
    // ideal torque source), so no rolling record changes.
    if (training.contact == ContactModel::kRolling) throw;
    return {{"score", training.task.time_limit},
            {"summary", nullptr},
            {"diverged", e.what()},
            {"steps", nullptr},
            {"train_seconds", 0.0},
            {"eval_seconds", 0.0}};
  }
  return {{"score", r.score},
          {"summary", to_json(r.summary)},
          {"steps", r.steps},
          {"train_seconds", r.train_seconds},
          {"eval_seconds", r.eval_seconds}};
}

namespace {

nlohmann::json run_vmc_row(const nlohmann::json& job) {
  const Model model(design_from_json(job.at("design"), "job.design"));
  const optimize::ProxyOptions proxy = optimize::proxy_options_from_info(job.at("proxy"));
  const double proxy_score =
      optimize::vmc_proxy_scores({model}, job.at("proxy_seed").get<std::uint64_t>(), proxy, threads_of(job)).at(0);
  EvaluationOptions eo;
  eo.task = proxy.task;
  eo.threads = threads_of(job);
  const VmcOptions vmc = proxy.vmc;
  // The row under the proxy's contact model (the record names it when not rolling).
  IntegratorOptions io = rollout_integrator();
  io.contact = proxy.integrator.contact;
  const auto results = run_trials(model, [vmc] { return std::make_unique<VmcController>(vmc); }, analytic_simulator(io),
                                  random_trials(job.at("trial_seed").get<std::uint64_t>(), job.at("trials").get<int>()), eo);
  return {{"proxy_score", proxy_score}, {"summary", to_json(summarize(results))}};
}

}  // namespace

std::uint64_t json_key(const nlohmann::json& j) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : j.dump()) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

std::string hex_key(std::uint64_t key) {
  char buf[20];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(key));
  return buf;
}

nlohmann::json vmc_proxy_job(const Design& base, const std::vector<DesignParams>& thetas, std::uint64_t seed,
                             const optimize::ProxyOptions& proxy, int threads) {
  return {{"kind", "vmc_proxy"}, {"base", design_to_json(base)}, {"thetas", thetas},
          {"seed", seed},        {"proxy", optimize::vmc_objective_info(proxy)}, {"threads", threads}};
}

nlohmann::json ppo_design_job(const Design& design, std::uint64_t seed, std::uint64_t trial_seed,
                              const learning::DesignTrainingOptions& training, int threads) {
  return {{"kind", "ppo_design"}, {"design", design_to_json(design)}, {"seed", seed},
          {"trial_seed", trial_seed}, {"training", training.ToJson()}, {"threads", threads}};
}

nlohmann::json vmc_row_job(const Design& design, const optimize::ProxyOptions& proxy, std::uint64_t proxy_seed,
                           std::uint64_t trial_seed, int trials, int threads) {
  return {{"kind", "vmc_row"},   {"design", design_to_json(design)}, {"proxy", optimize::vmc_objective_info(proxy)},
          {"proxy_seed", proxy_seed}, {"trial_seed", trial_seed}, {"trials", trials}, {"threads", threads}};
}

nlohmann::json run_job(const nlohmann::json& job) {
  const std::string kind = job.at("kind").get<std::string>();
  if (kind == "vmc_proxy") return run_vmc_proxy(job);
  if (kind == "ppo_design") {
    return run_ppo_design_job(job, [](const Design& d, const learning::DesignTrainingOptions& t, std::uint64_t seed,
                                      const std::vector<TrialSpec>& trials, int threads) {
      return learning::train_and_score(d, t, seed, trials, threads);
    });
  }
  if (kind == "vmc_row") return run_vmc_row(job);
  throw std::invalid_argument("unknown job kind '" + kind + "'");
}

}  // namespace fizzy::experiments
