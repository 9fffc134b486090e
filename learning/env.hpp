#pragma once
// A reinforcement-learning environment (Gymnasium's reset/step). Observations and
// actions are Eigen vectors written into caller-owned storage, so stepping allocates
// nothing. Episode ends are split as Gymnasium does: `terminated` (a true end, no
// bootstrap) and `truncated` (time limit: learners bootstrap with V(s_final)).
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include <Eigen/Core>

namespace fizzy {
class GoalTask;  // controllers/goal_task.hpp
}

namespace fizzy::learning {

struct EnvStepInfo {
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
  bool success = false;  // task-defined (Fizzy: reached the target); false for Pendulum
};

class Env {
 public:
  virtual ~Env() = default;
  virtual int obs_dim() const = 0;
  virtual int act_dim() const = 0;
  // Box bounds of the action; actions outside are clipped by the environment.
  virtual Eigen::VectorXd action_low() const = 0;
  virtual Eigen::VectorXd action_high() const = 0;
  virtual std::string name() const = 0;
  // Starts an episode from `seed`; writes the first observation.
  virtual void reset(std::uint64_t seed, Eigen::Ref<Eigen::VectorXd> obs) = 0;
  // One step; writes the next observation (the final one if the episode ended).
  virtual EnvStepInfo step(const Eigen::Ref<const Eigen::VectorXd>& action,
                           Eigen::Ref<Eigen::VectorXd> obs) = 0;
  // The goal task this env is exactly (FizzyEnv: its observation the task's, its step the
  // task's step under FizzyEnv::info), or nullptr. VecEnv steps envs that all have one
  // together in SIMD lanes (controllers/lanes.hpp).
  virtual GoalTask* lane_task() { return nullptr; }
};

using EnvFactory = std::function<std::unique_ptr<Env>()>;

}  // namespace fizzy::learning
