#pragma once
// The Fizzy goal-reaching task (controllers/goal_task.hpp, SPEC §4) as a learning Env:
// observation the task's 12 numbers, action u ∈ [−1, 1] (one motor command per 0.1 s
// tick), reward as the task's. Arrival is a true termination; the 20 s limit is a
// truncation (learners bootstrap). The simulator is the bulk-rollout integrator of the
// evaluation harness, so training and `fizzy evaluate` see the same dynamics.
#include <memory>

#include "controllers/goal_task.hpp"
#include "learning/env.hpp"

namespace fizzy::learning {

class FizzyEnv final : public Env {
 public:
  // `model` must outlive the env.
  // `contact` picks the analytic contact model (dynamics/simulator.hpp).
  explicit FizzyEnv(const Model& model, const TaskOptions& task = {},
                    ContactModel contact = kTaskContactModel);
  int obs_dim() const override { return kObsDim; }
  int act_dim() const override { return 1; }
  Eigen::VectorXd action_low() const override { return Eigen::VectorXd::Constant(1, -1.0); }
  Eigen::VectorXd action_high() const override { return Eigen::VectorXd::Constant(1, 1.0); }
  std::string name() const override { return "fizzy"; }
  void reset(std::uint64_t seed, Eigen::Ref<Eigen::VectorXd> obs) override;
  EnvStepInfo step(const Eigen::Ref<const Eigen::VectorXd>& action,
                   Eigen::Ref<Eigen::VectorXd> obs) override;
  const GoalTask& task() const { return task_; }
  GoalTask& mutable_task() { return task_; }
  GoalTask* lane_task() override { return &task_; }

  // The EnvStepInfo of a task step: step() is info(task().step(action[0])), and so are the
  // lanes VecEnv steps (controllers/lanes.hpp step_lanes over the envs' lane_task()s).
  static EnvStepInfo info(const StepResult& r);

 private:
  GoalTask task_;
};

}  // namespace fizzy::learning
