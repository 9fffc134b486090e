#include "validation/backend.hpp"

#include <cmath>

#include "common/error.hpp"
#include "validation/mujoco_ball.hpp"

namespace fizzy {

Backend parse_backend(const std::string& name) {
  if (name == "analytic") return Backend::kAnalytic;
  if (name == "mujoco") return Backend::kMujoco;
  throw InputError("--backend: unknown backend '" + name + "' (allowed: analytic, mujoco)");
}

std::string to_string(Backend b) { return b == Backend::kAnalytic ? "analytic" : "mujoco"; }

bool SimulatorOptions::IsValid(std::string* why) const {
  return backend == Backend::kAnalytic ? analytic.IsValid(why) : mujoco.IsValid(why);
}

std::unique_ptr<BallSimulator> make_simulator(const Model& model, const SimulatorOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError(to_string(o.backend) + " simulator options: " + why);
  if (o.backend == Backend::kMujoco) return std::make_unique<MujocoBall>(model, o.mujoco);
  return std::make_unique<Integrator>(model, o.analytic);
}

SimulatorFactory simulator_factory(const SimulatorOptions& options) {
  return [options](const Model& model) { return make_simulator(model, options); };
}

SimulationResult run_simulation_on(BallSimulator& sim, const SimulationCase& c) {
  const Model& model = sim.model();
  auto* mj = dynamic_cast<MujocoBall*>(&sim);
  sim.reset(to_vector(c.state), 0.0);
  SimulationResult res;
  std::vector<double> switches;  // command switch times inside (0, duration), then the end
  for (const auto& [ti, ui] : c.torque_profile) {
    if (ti > 0.0 && ti < c.duration) switches.push_back(ti);
  }
  switches.push_back(c.duration);
  std::size_t k = 0;
  auto hold_next = [&](double t_now) {
    sim.set_control(profile_command(c.torque_profile, t_now), switches[k]);
  };
  auto sample = [&](double t) {
    const StateVector& x = sim.state();
    double normal, ratio;
    if (mj) {
      normal = mj->normal_force();
      ratio = mj->friction_ratio();
    } else {
      const ContactForce cf = contact_force(model, x, sim.control());
      normal = cf.normal;
      ratio = cf.friction_ratio;
    }
    res.rows.push_back({t, x, energy(model, x), normal, ratio});
  };
  constexpr double kTimeEps = 1e-12;
  hold_next(0.0);
  sample(0.0);
  const long n_out = static_cast<long>(std::floor(c.duration / c.dt_out + 1e-9));
  for (long i = 1; i <= n_out; ++i) {
    const double t_out = std::min(i * c.dt_out, c.duration);
    while (switches[k] < t_out - kTimeEps) {
      sim.advance(switches[k]);
      hold_next(switches[k++]);
    }
    sim.advance(t_out);
    sample(t_out);
    if (std::abs(switches[k] - t_out) <= kTimeEps && k + 1 < switches.size()) {
      ++k;
      hold_next(t_out);
    }
  }
  res.contact = sim.contact_events();
  return res;
}

}  // namespace fizzy
