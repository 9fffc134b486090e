#include "controllers/lanes.hpp"

#include "common/parallel.hpp"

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

bool lane_capable(GoalTask& task) { return rk4_of(task) != nullptr; }

void step_lanes(std::span<GoalTask* const> tasks, std::span<const double> u,
                std::span<StepResult> out) {
  if (u.size() != tasks.size() || out.size() != tasks.size()) {
    throw std::invalid_argument("step_lanes: tasks, commands and results differ in number");
  }
  std::vector<Integrator*> lanes(tasks.size());
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    lanes[i] = rk4_of(*tasks[i]);
    if (!lanes[i]) throw std::invalid_argument("step_lanes: a task's simulator is not RK4");
    const GoalTask::Tick tick = tasks[i]->begin_step(u[i]);
    lanes[i]->begin_advance(tick.t_end, tick.stop);
  }
  run_lanes(lanes);
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    out[i] = tasks[i]->finish_step(lanes[i]->advance_result());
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
      step_lanes(tasks, u, steps);
      for (std::size_t j = 0; j < live.size(); ++j) {
        Slot& s = *live[j];
        if (jobs.after(s.job, s.lane, *s.task, u[j], steps[j])) refill(s);
      }
    }
  });
}

}  // namespace fizzy
