#include "controllers/lanes.hpp"

#include <stdexcept>
#include <vector>

namespace fizzy {

namespace {
Integrator* rk4_of(GoalTask& task) {
  auto* in = dynamic_cast<Integrator*>(&task.simulator());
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

}  // namespace fizzy
