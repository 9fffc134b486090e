#pragma once
// Goal-task ticks in SIMD lanes: several tasks (each its own model, state, target and
// trial) stepped together, their RK4 right-hand sides evaluated kLaneWidth at a time
// (dynamics/lanes.hpp). Each task's result is bit-for-bit its own GoalTask::step().
#include <functional>
#include <span>

#include "controllers/goal_task.hpp"
#include "dynamics/lanes.hpp"

namespace fizzy {

// True when the task's simulator can run in lanes (the analytic RK4 integrator).
bool lane_capable(GoalTask& task);

// out[i] = tasks[i]->step(u[i]) for every i; every task must be lane_capable. With observe
// false the results' obs are left zero (GoalTask::finish_step).
void step_lanes(std::span<GoalTask* const> tasks, std::span<const double> u,
                std::span<StepResult> out, bool observe = true);

// The callbacks of run_in_lanes. `lane` is a lane of one worker, unique over all workers
// (worker * lanes + its own index), so a caller can keep one task and controller per lane.
struct LaneJobs {
  // The task for `job`, reset to the job's start, on `lane` (the callee owns it; it stays
  // valid until the job ends).
  std::function<GoalTask&(long job, int lane)> start;
  // The command of this tick.
  std::function<double(long job, int lane, GoalTask& task)> command;
  // After the tick: true when the job is over (its result then recorded by the callee).
  std::function<bool(long job, int lane, GoalTask& task, double u, const StepResult& step)> after;
  // Whether `after` reads step.obs; false skips the observation (the IMU model) per tick.
  bool observe = true;
};

// Jobs 0 .. n_jobs-1 on `threads` workers (resolve_threads), each keeping `lanes` jobs in
// flight and ticking their tasks together (step_lanes), a lane refilled with the next job
// as soon as its job ends. Every task start() returns must be lane_capable. A job's
// result depends only on the job (and its lane's task), not on the lanes, the threads or
// the order in which workers take jobs.
void run_in_lanes(long n_jobs, int threads, int lanes, const LaneJobs& jobs);

}  // namespace fizzy
