#pragma once
// One task, two simulators: the factory that picks the backend from a name, so that the
// task, the controllers and the evaluation harness never know which one runs.
#include <memory>
#include <string>

#include "controllers/evaluation.hpp"
#include "dynamics/integrator.hpp"
#include "dynamics/simulation_case.hpp"
#include "dynamics/simulator.hpp"
#include "validation/mjcf.hpp"

namespace fizzy {

enum class Backend { kAnalytic, kMujoco };

// "analytic" | "mujoco" (InputError otherwise).
Backend parse_backend(const std::string& name);
std::string to_string(Backend b);

struct SimulatorOptions {
  Backend backend = Backend::kAnalytic;
  IntegratorOptions analytic = rollout_integrator();  // used by the analytic backend
  MujocoOptions mujoco;                               // used by the MuJoCo backend

  bool IsValid(std::string* why = nullptr) const;
};

// A new simulator for `model` (which must outlive it).
std::unique_ptr<BallSimulator> make_simulator(const Model& model, const SimulatorOptions& options);
// The same as a factory for run_trials (one simulator per worker).
SimulatorFactory simulator_factory(const SimulatorOptions& options);

}  // namespace fizzy
