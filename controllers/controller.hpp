#pragma once
// A feedback controller for the goal task: one command per control tick. Controllers see
// the task (its observation, and for model-based ones like VMC the state in the reduced
// convention), never the simulator backend.
#include <memory>
#include <string>

#include "controllers/goal_task.hpp"

namespace fizzy {

class Controller {
 public:
  virtual ~Controller() = default;
  // Called once after each GoalTask::reset.
  virtual void reset() {}
  // Command u in [-1, 1] for the next tick.
  virtual double command(const GoalTask& task) = 0;
  virtual std::string name() const = 0;
};

// Makes a fresh controller (one per worker thread in parallel evaluation).
using ControllerFactory = std::function<std::unique_ptr<Controller>()>;

}  // namespace fizzy
