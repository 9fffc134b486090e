#include "controllers/evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <numbers>

#include "common/error.hpp"
#include "common/parallel.hpp"
#include "common/random.hpp"
#include "controllers/lanes.hpp"
#include "dynamics/hybrid_ball.hpp"

namespace fizzy {

SimulatorFactory analytic_simulator(const IntegratorOptions& options) {
  return [options](const Model& model) { return make_analytic_simulator(model, options); };
}

IntegratorOptions rollout_integrator() {
  IntegratorOptions o;
  o.method = IntegrationMethod::kRk4;
  o.rk4_step = 0.01;
  o.contact = kTaskContactModel;  // the task's contact model (hybrid), not IntegratorOptions'
  return o;
}

IntegratorOptions proxy_integrator() {
  IntegratorOptions o = rollout_integrator();
  o.monitor_contact = false;
  return o;
}

std::vector<TrialSpec> random_trials(std::uint64_t seed, int n) {
  std::vector<TrialSpec> t(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) t[i].seed = derive_seed(seed, static_cast<std::uint64_t>(i));
  return t;
}

std::vector<TrialSpec> fixed_goal_trials(std::uint64_t seed, int n_goals, int per_goal,
                                         double radius) {
  std::vector<TrialSpec> t;
  for (int g = 0; g < n_goals; ++g) {
    // Goals start at 45 degrees so none lies on a world axis.
    const double ang = 2.0 * std::numbers::pi * (g + 0.5) / n_goals;
    for (int i = 0; i < per_goal; ++i) {
      TrialSpec s;
      s.seed = derive_seed(seed, static_cast<std::uint64_t>(g * per_goal + i));
      s.target = Vec2(radius * std::cos(ang), radius * std::sin(ang));
      s.group = g;
      t.push_back(s);
    }
  }
  return t;
}

bool EvaluationOptions::IsValid(std::string* why) const {
  if (lanes < 1 || lanes > 64) {
    if (why) *why = "lanes must be in [1, 64]";
    return false;
  }
  return task.IsValid(why);
}

namespace {
// One trial's bookkeeping, shared by the one-lane loop and the lanes.
void start_trial(GoalTask& task, Controller& ctrl, const Model& model, const TrialSpec& spec,
                 const EvaluationOptions& options, TrialResult& r) {
  TaskStart start = sample_task_start(model, options.task, spec.seed);
  if (spec.target) start.target = *spec.target;
  task.reset(start.x0, start.target);
  ctrl.reset();
  r.target = start.target;
  r.group = spec.group;
  if (options.record_paths) r.path.push_back(task.state().head<2>());
}

// After each tick; true once the trial is over (then r is complete).
bool after_tick(long i, GoalTask& task, double u, const StepResult& step,
                const EvaluationOptions& options, TrialResult& r) {
  r.episode_return += step.reward;
  if (options.record_paths) r.path.push_back(task.state().head<2>());
  if (options.on_tick) options.on_tick(i, task, u);
  if (!step.done) return false;
  r.success = step.success;
  r.time = step.success ? step.time : options.task.time_limit;
  r.final_distance = step.distance;
  r.final_position = task.state().head<2>();
  record_contact(task.contact_events(), r);
  return true;
}
}  // namespace

std::vector<TrialResult> run_trials(const Model& model, const ControllerFactory& controllers,
                                    const SimulatorFactory& simulators,
                                    const std::vector<TrialSpec>& trials,
                                    const EvaluationOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("evaluation options: " + why);
  const long n = static_cast<long>(trials.size());
  std::vector<TrialResult> results(trials.size());
  const int nt = resolve_threads(options.threads);
  std::mutex progress_mutex;
  long done = 0;
  auto report = [&] {
    if (!options.progress) return;
    std::lock_guard<std::mutex> lock(progress_mutex);
    options.progress(++done, n);
  };
  // Lanes: each worker keeps `lanes` trials in flight and refills a lane with the next
  // trial as soon as its trial ends. Only for the RK4 analytic simulators (rolling, and
  // hybrid contact in its rolling phases); any other backend (CVODE, MuJoCo) runs one
  // trial at a time. Either way trial i's result depends only on trial i.
  if (options.lanes > 1) {
    auto probe = std::make_unique<GoalTask>(model, options.task, simulators(model));
    if (lane_capable(*probe)) {
      struct Lane {
        std::unique_ptr<GoalTask> task;
        std::unique_ptr<Controller> ctrl;
      };
      std::vector<Lane> lanes(static_cast<std::size_t>(nt * options.lanes));
      LaneJobs jobs;
      jobs.start = [&](long i, int lane) -> GoalTask& {
        Lane& l = lanes[static_cast<std::size_t>(lane)];
        if (!l.task) {
          l.task = std::make_unique<GoalTask>(model, options.task, simulators(model));
          l.ctrl = controllers();
        }
        start_trial(*l.task, *l.ctrl, model, trials[static_cast<std::size_t>(i)], options,
                    results[static_cast<std::size_t>(i)]);
        return *l.task;
      };
      jobs.command = [&](long, int lane, GoalTask& task) {
        return lanes[static_cast<std::size_t>(lane)].ctrl->command(task);
      };
      jobs.after = [&](long i, int, GoalTask& task, double u, const StepResult& step) {
        if (!after_tick(i, task, u, step, options, results[static_cast<std::size_t>(i)])) return false;
        report();
        return true;
      };
      jobs.observe = false;  // after_tick reads the state and the contact record, not obs
      run_in_lanes(n, nt, options.lanes, jobs);
      return results;
    }
  }
  // Per-worker task and controller, built lazily on the worker.
  std::vector<std::unique_ptr<GoalTask>> tasks(static_cast<std::size_t>(nt));
  std::vector<std::unique_ptr<Controller>> ctrls(static_cast<std::size_t>(nt));
  parallel_for(n, nt, [&](long i, int w) {
    if (!tasks[w]) {
      tasks[w] = std::make_unique<GoalTask>(model, options.task, simulators(model));
      ctrls[w] = controllers();
    }
    GoalTask& task = *tasks[w];
    Controller& ctrl = *ctrls[w];
    TrialResult& r = results[static_cast<std::size_t>(i)];
    start_trial(task, ctrl, model, trials[static_cast<std::size_t>(i)], options, r);
    for (;;) {
      const double u = ctrl.command(task);
      if (after_tick(i, task, u, task.step(u), options, r)) break;
    }
    report();
  });
  return results;
}

void record_contact(const ContactEvents& e, TrialResult& r) {
  r.lift_off = e.lift_off;
  r.friction_exceeded = e.friction_exceeded;
  r.time_rolling = e.time_rolling;
  r.time_sliding = e.time_sliding;
  r.time_flight = e.time_flight;
  r.impacts = e.impacts;
  r.painleve = e.painleve;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = p / 100.0 * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

EvaluationSummary summarize(const std::vector<TrialResult>& results) {
  EvaluationSummary s;
  s.trials = static_cast<long>(results.size());
  if (results.empty()) return s;
  std::vector<double> times;
  long succ = 0, flag = 0, lift = 0, fric = 0, impacts = 0, painleve = 0;
  double sum_t = 0.0, sum_r = 0.0, t_roll = 0.0, t_slide = 0.0, t_fly = 0.0;
  for (const auto& r : results) {
    t_roll += r.time_rolling;
    t_slide += r.time_sliding;
    t_fly += r.time_flight;
    impacts += r.impacts;
    painleve += r.painleve;
    times.push_back(r.time);
    sum_t += r.time;
    sum_r += r.episode_return;
    succ += r.success;
    lift += r.lift_off;
    fric += r.friction_exceeded;
    flag += r.lift_off || r.friction_exceeded;
  }
  const double n = static_cast<double>(results.size());
  s.success_rate = succ / n;
  s.median_time = percentile(times, 50.0);
  s.p05_time = percentile(times, 5.0);
  s.p95_time = percentile(times, 95.0);
  s.mean_time = sum_t / n;
  s.mean_return = sum_r / n;
  s.contact_flag_rate = flag / n;
  s.lift_off_rate = lift / n;
  s.friction_rate = fric / n;
  const double t_modes = t_roll + t_slide + t_fly;
  if (t_modes > 0.0) {
    s.has_modes = true;
    s.rolling_share = t_roll / t_modes;
    s.sliding_share = t_slide / t_modes;
    s.flight_share = t_fly / t_modes;
    s.impacts_per_trial = static_cast<double>(impacts) / n;
    s.painleve_rate = painleve / n;
  }
  return s;
}

nlohmann::json to_json(const EvaluationSummary& s) {
  nlohmann::json j = {{"trials", s.trials},
          {"success_rate", s.success_rate},
          {"median_time_s", s.median_time},
          {"p05_time_s", s.p05_time},
          {"p95_time_s", s.p95_time},
          {"mean_time_s", s.mean_time},
          {"mean_return", s.mean_return},
          {"contact_flag_rate", s.contact_flag_rate},
          {"lift_off_rate", s.lift_off_rate},
          {"friction_rate", s.friction_rate}};
  if (s.has_modes) {
    j["modes"] = {{"rolling_time_share", s.rolling_share},
                  {"sliding_time_share", s.sliding_share},
                  {"flight_time_share", s.flight_share},
                  {"impacts_per_trial", s.impacts_per_trial},
                  {"painleve_rate", s.painleve_rate}};
  }
  return j;
}

std::string mode_row(const EvaluationSummary& s) {
  if (!s.has_modes) return "";
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "modes: rolling %.1f%%, sliding %.1f%%, flight %.1f%% of the time; %.2f impacts "
                "per trial; Painleve in %.1f%% of trials",
                100.0 * s.rolling_share, 100.0 * s.sliding_share, 100.0 * s.flight_share,
                s.impacts_per_trial, 100.0 * s.painleve_rate);
  return buf;
}

std::string table_row(const EvaluationSummary& s) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "success %5.1f%%  time to target %5.2f s [%.2f, %.2f]",
                100.0 * s.success_rate, s.median_time, s.p05_time, s.p95_time);
  return buf;
}

}  // namespace fizzy
