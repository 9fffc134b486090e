#pragma once
// Goal-task ticks in SIMD lanes: several tasks (each its own model, state, target and
// trial) stepped together, their RK4 right-hand sides evaluated kLaneWidth at a time
// (dynamics/lanes.hpp). Each task's result is bit-for-bit its own GoalTask::step().
#include <span>

#include "controllers/goal_task.hpp"
#include "dynamics/lanes.hpp"

namespace fizzy {

// True when the task's simulator can run in lanes (the analytic RK4 integrator).
bool lane_capable(GoalTask& task);

// out[i] = tasks[i]->step(u[i]) for every i; every task must be lane_capable.
void step_lanes(std::span<GoalTask* const> tasks, std::span<const double> u,
                std::span<StepResult> out);

}  // namespace fizzy
