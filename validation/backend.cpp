#include "validation/backend.hpp"

#include <cmath>

#include "common/error.hpp"
#include "dynamics/hybrid_ball.hpp"
#include "validation/mujoco_ball.hpp"

namespace fizzy {

Backend parse_backend(const std::string& name) {
  if (name == "analytic") return Backend::kAnalytic;
  if (name == "mujoco") return Backend::kMujoco;
  throw InputError("--backend: unknown backend '" + name + "' (allowed: analytic, mujoco)");
}

std::string to_string(Backend b) { return b == Backend::kAnalytic ? "analytic" : "mujoco"; }

bool SimulatorOptions::IsValid(std::string* why) const {
  // Only the chosen backend's options are used (and checked): MuJoCo's soft contact is its
  // own, so `analytic` (whose contact model is the task's hybrid by default) is ignored
  // there. An explicit `--contact hybrid --backend mujoco` is refused by the command line
  // and the Python module, which know whether the user asked for it (apps/common_options.hpp).
  return backend == Backend::kAnalytic ? analytic.IsValid(why) : mujoco.IsValid(why);
}

std::unique_ptr<BallSimulator> make_simulator(const Model& model, const SimulatorOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError(to_string(o.backend) + " simulator options: " + why);
  if (o.backend == Backend::kMujoco) return std::make_unique<MujocoBall>(model, o.mujoco);
  return make_analytic_simulator(model, o.analytic);
}

SimulatorFactory simulator_factory(const SimulatorOptions& options) {
  return [options](const Model& model) { return make_simulator(model, options); };
}

}  // namespace fizzy
