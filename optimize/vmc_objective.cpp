#include "optimize/vmc_objective.hpp"

#include <memory>

#include "common/error.hpp"
#include "common/parallel.hpp"
#include "controllers/goal_task.hpp"
#include "dynamics/hybrid_ball.hpp"
#include "controllers/lanes.hpp"
#include "dynamics/integrator.hpp"
#include "dynamics/simulator.hpp"

namespace fizzy::optimize {

bool ProxyOptions::IsValid(std::string* why) const {
  if (n_trials <= 0) {
    if (why) *why = "n_trials must be > 0";
    return false;
  }
  if (lanes < 1 || lanes > 64) {
    if (why) *why = "lanes must be in [1, 64]";
    return false;
  }
  return vmc.IsValid(why) && task.IsValid(why) && integrator.IsValid(why);
}

ProxyTrialTimes vmc_proxy_trial_times(const std::vector<Model>& models, const std::vector<VmcOptions>& vmc_options,
                                      std::uint64_t trial_seed, const ProxyOptions& options, int threads) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("proxy options: " + why);
  if (vmc_options.size() != 1 && vmc_options.size() != models.size()) {
    throw InputError("proxy options: vmc must hold one entry or one per model");
  }
  for (const VmcOptions& v : vmc_options) {
    if (!v.IsValid(&why)) throw InputError("proxy options: vmc: " + why);
  }
  const long nd = static_cast<long>(models.size());
  const long nt = options.n_trials;
  const std::vector<TrialSpec> trials = random_trials(trial_seed, options.n_trials);
  ProxyTrialTimes out;
  out.time.assign(static_cast<std::size_t>(nd * nt), options.task.time_limit);
  out.success.assign(static_cast<std::size_t>(nd * nt), 0);
  std::vector<double>& times = out.time;
  // Stateless controllers: shared read-only by all workers.
  std::vector<VmcController> controllers(vmc_options.begin(), vmc_options.end());
  auto vmc = [&](long j) -> VmcController& {
    return controllers[controllers.size() == 1 ? 0 : static_cast<std::size_t>(j / nt)];
  };
  auto start = [&](GoalTask& task, long j) {
    const TaskStart st = sample_task_start(task.model(), options.task, trials[j % nt].seed);
    task.reset(st.x0, st.target);
  };
  if (options.lanes > 1 && options.integrator.method == IntegrationMethod::kRk4) {
    // Each worker keeps options.lanes (model, trial) pairs in flight, one model per lane,
    // and refills a lane as soon as its trial ends; pair j's time depends only on j.
    const int workers = resolve_threads(threads);
    std::vector<std::unique_ptr<GoalTask>> lane_tasks(static_cast<std::size_t>(workers * options.lanes));
    LaneJobs jobs;
    jobs.start = [&](long j, int lane) -> GoalTask& {
      const Model& model = models[static_cast<std::size_t>(j / nt)];
      auto& task = lane_tasks[static_cast<std::size_t>(lane)];
      task = std::make_unique<GoalTask>(model, options.task, make_analytic_simulator(model, options.integrator));
      start(*task, j);
      return *task;
    };
    jobs.command = [&](long j, int, GoalTask& task) { return vmc(j).command(task); };
    jobs.after = [&](long j, int, GoalTask&, double, const StepResult& step) {
      if (!step.done) return false;
      times[static_cast<std::size_t>(j)] = step.success ? step.time : options.task.time_limit;
      out.success[static_cast<std::size_t>(j)] = step.success;
      return true;
    };
    jobs.observe = false;  // VMC reads the state; the proxy only the time
    run_in_lanes(nd * nt, workers, options.lanes, jobs);
  } else {
    parallel_for(nd * nt, threads, [&](long j, int) {
      const Model& model = models[static_cast<std::size_t>(j / nt)];
      GoalTask task(model, options.task, make_analytic_simulator(model, options.integrator));
      start(task, j);
      StepResult step;
      do {
        step = task.step(vmc(j).command(task));
      } while (!step.done);
      times[static_cast<std::size_t>(j)] = step.success ? step.time : options.task.time_limit;
      out.success[static_cast<std::size_t>(j)] = step.success;
    });
  }
  return out;
}

// score(d) = (1/n) Σ_i t_i(d), t_i the time to target of trial i (the time limit on
// failure), summed in trial order so that the score does not depend on the thread count.
std::vector<double> vmc_proxy_scores(const std::vector<Model>& models, std::uint64_t trial_seed,
                                     const ProxyOptions& options, int threads) {
  const long nd = static_cast<long>(models.size());
  const long nt = options.n_trials;
  const std::vector<double> times = vmc_proxy_trial_times(models, {options.vmc}, trial_seed, options, threads).time;
  std::vector<double> scores(models.size());
  for (long d = 0; d < nd; ++d) {
    double sum = 0.0;
    for (long i = 0; i < nt; ++i) sum += times[static_cast<std::size_t>(d * nt + i)];
    scores[d] = sum / static_cast<double>(nt);
  }
  return scores;
}

std::vector<double> vmc_proxy_design_scores(const std::vector<Design>& designs,
                                            std::uint64_t trial_seed, const ProxyOptions& options,
                                            int threads) {
  std::vector<Model> models;
  std::vector<std::size_t> where;
  for (std::size_t k = 0; k < designs.size(); ++k) {
    if (!design_error(designs[k]).empty()) continue;
    models.emplace_back(designs[k]);
    where.push_back(k);
  }
  std::vector<double> scores(designs.size(), options.task.time_limit);
  const std::vector<double> physical = vmc_proxy_scores(models, trial_seed, options, threads);
  for (std::size_t k = 0; k < where.size(); ++k) scores[where[k]] = physical[k];
  return scores;
}

BatchObjective vmc_proxy_objective(const ProxyOptions& options, int threads) {
  return [options, threads](const std::vector<Model>& candidates, std::uint64_t generation_seed) {
    return vmc_proxy_scores(candidates, generation_seed, options, threads);
  };
}

nlohmann::json vmc_objective_info(const ProxyOptions& options) {
  nlohmann::json j = json_fields::fields_to_json(options);
  j["name"] = "vmc_proxy";
  // Only when not rolling, so that a rolling run's record (and every checkpoint from before
  // the flag) stays as it was; absent reads as rolling (proxy_options_from_info), and a
  // resume under the other model is a settings difference naming "contact".
  if (options.integrator.contact != ContactModel::kRolling) j["contact"] = to_string(options.integrator.contact);
  return j;
}

ProxyOptions proxy_options_from_info(const nlohmann::json& info) {
  ProxyOptions p;
  try {
    json_fields::require_object(info, "objective");
    nlohmann::json fields = info;
    fields.erase("name");
    fields.erase("contact");
    json_fields::fields_from_json(fields, "objective", p, json_fields::Missing::kRefuse);
  } catch (const InputError& e) {
    throw InputError(std::string("VMC proxy settings: ") + e.what());
  }
  // Absent: rolling (records from before the hybrid model, and rolling runs, write none),
  // whatever the task's default is now.
  p.integrator.contact = recorded_contact(info, "VMC proxy settings 'objective'");
  std::string why;
  if (!p.IsValid(&why)) throw InputError("VMC proxy settings: " + why);
  return p;
}

}  // namespace fizzy::optimize
