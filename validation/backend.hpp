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

// `fizzy simulate` on any backend: the sampling of dynamics' run_simulation() (same rows,
// same zero-order-hold switch points) over a BallSimulator. The contact columns are the
// analytic constraint force for the analytic backend and MuJoCo's measured floor force
// for MuJoCo; energy is the reduced model's energy of the (projected) state.
SimulationResult run_simulation_on(BallSimulator& sim, const SimulationCase& c);

}  // namespace fizzy
