#include "controllers/lanes.hpp"

#include "common/parallel.hpp"
#include "dynamics/hybrid_ball.hpp"

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <vector>

namespace fizzy {

namespace {
Integrator* rk4_of(GoalTask& task) {
  Integrator* in = task.simulator().lane_integrator();
  return in && in->options().method == IntegrationMethod::kRk4 ? in : nullptr;
}
}  // namespace

bool lane_capable(GoalTask& task) {
  return rk4_of(task) != nullptr || task.simulator().hybrid_lane_integrator() != nullptr;
}

void step_lanes(std::span<GoalTask* const> tasks, std::span<const double> u,
                std::span<StepResult> out, bool observe) {
  if (u.size() != tasks.size() || out.size() != tasks.size()) {
    throw std::invalid_argument("step_lanes: tasks, commands and results differ in number");
  }
  // The rolling and the hybrid simulators among the tasks run as two groups of lanes (a
  // harness has only one kind; each task's result does not depend on its neighbours).
  thread_local std::vector<Integrator*> rolling;
  thread_local std::vector<HybridIntegrator*> hybrid;
  thread_local std::vector<int> kind;  // 0 rolling, 1 hybrid
  thread_local std::vector<double> hybrid_end;
  thread_local std::vector<const StopFunction*> hybrid_stop;
  rolling.clear();
  hybrid.clear();
  hybrid_end.clear();
  hybrid_stop.clear();
  kind.assign(tasks.size(), 0);
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const GoalTask::Tick tick = tasks[i]->begin_step(u[i]);
    if (Integrator* in = rk4_of(*tasks[i])) {
      in->begin_advance(tick.t_end, tick.stop);
      rolling.push_back(in);
    } else if (HybridIntegrator* hy = tasks[i]->simulator().hybrid_lane_integrator()) {
      hybrid.push_back(hy);  // begun together below
      hybrid_end.push_back(tick.t_end);
      hybrid_stop.push_back(tick.stop);
      kind[i] = 1;
    } else {
      throw std::invalid_argument("step_lanes: a task's simulator is not RK4");
    }
  }
  if (!rolling.empty()) run_lanes(std::span<Integrator* const>(rolling));
  if (!hybrid.empty()) {
    begin_lanes(hybrid, hybrid_end, hybrid_stop);
    run_lanes(std::span<HybridIntegrator* const>(hybrid));
  }
  std::size_t ir = 0, ih = 0;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const bool arrived = kind[i] ? hybrid[ih++]->advance_result() : rolling[ir++]->advance_result();
    out[i] = tasks[i]->finish_step(arrived, false);
  }
  if (!observe) return;
  // The observations (GoalTask::observation: the IMU model at the tick's end) kLaneWidth
  // at a time.
  for (std::size_t b = 0; b < tasks.size(); b += kLaneWidth) {
    const int n = static_cast<int>(std::min<std::size_t>(kLaneWidth, tasks.size() - b));
    const Model* models[kLaneWidth];
    const StateVector* xs[kLaneWidth];
    double us[kLaneWidth];
    ImuReading readings[kLaneWidth];
    ImuReading* rp[kLaneWidth];
    for (int i = 0; i < n; ++i) {
      const GoalTask& t = *tasks[b + i];
      models[i] = &t.model();
      xs[i] = &t.state();
      us[i] = t.last_command();
      rp[i] = &readings[i];
    }
    imu_lanes(n, models, xs, us, rp);
    for (int i = 0; i < n; ++i) out[b + i].obs = tasks[b + i]->observation_from(readings[i]);
  }
}

void run_in_lanes(long n_jobs, int threads, int lanes, const LaneJobs& jobs) {
  if (lanes < 1) throw std::invalid_argument("run_in_lanes: lanes must be >= 1");
  std::atomic<long> next{0};
  const int workers = resolve_threads(threads);
  parallel_for(workers, workers, [&](long worker, int) {
    struct Slot {
      GoalTask* task = nullptr;
      long job = -1;
      int lane = 0;
    };
    std::vector<Slot> slots(static_cast<std::size_t>(lanes));
    auto refill = [&](Slot& s) {
      s.job = next.fetch_add(1);
      if (s.job >= n_jobs) {
        s.job = -1;
        s.task = nullptr;
        return;
      }
      s.task = &jobs.start(s.job, s.lane);
    };
    for (int l = 0; l < lanes; ++l) {
      slots[static_cast<std::size_t>(l)].lane = static_cast<int>(worker) * lanes + l;
      refill(slots[static_cast<std::size_t>(l)]);
    }
    std::vector<GoalTask*> tasks;
    std::vector<Slot*> live;
    std::vector<double> u;
    std::vector<StepResult> steps;
    for (;;) {
      tasks.clear();
      live.clear();
      u.clear();
      for (Slot& s : slots) {
        if (s.job < 0) continue;
        live.push_back(&s);
        tasks.push_back(s.task);
        u.push_back(jobs.command(s.job, s.lane, *s.task));
      }
      if (live.empty()) return;
      steps.resize(live.size());
      step_lanes(tasks, u, steps, jobs.observe);
      for (std::size_t j = 0; j < live.size(); ++j) {
        Slot& s = *live[j];
        if (jobs.after(s.job, s.lane, *s.task, u[j], steps[j])) refill(s);
      }
    }
  });
}

}  // namespace fizzy
