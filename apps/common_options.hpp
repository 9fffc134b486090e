#pragma once
// Flags shared by several subcommands: VMC parameters and the rollout integrator.
#include <string>

#include <CLI/CLI.hpp>

#include "common/error.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"

namespace fizzy::apps {

struct VmcArgs {
  VmcOptions o;
  bool no_stiffen = false;
  VmcOptions options() const {
    VmcOptions v = o;
    v.stiffen = !no_stiffen;
    std::string why;
    if (!v.IsValid(&why)) throw InputError("--vmc-*: " + why);
    return v;
  }
};

inline void add_vmc_options(CLI::App& cmd, VmcArgs& a) {
  cmd.add_option("--vmc-k", a.o.K, "VMC nominal stiffness K")->capture_default_str();
  cmd.add_option("--vmc-eps", a.o.epsilon, "VMC singularity epsilon, in (0, 1)")->capture_default_str();
  cmd.add_option("--vmc-carrot", a.o.carrot, "VMC carrot distance, m")->capture_default_str();
  cmd.add_flag("--no-stiffen", a.no_stiffen, "Drop the 1/(1 - |s| + eps) stiffening");
}

struct RolloutArgs {
  IntegratorOptions o = rollout_integrator();
  std::string method = to_string(rollout_integrator().method);
  IntegratorOptions options() const {
    IntegratorOptions v = o;
    v.method = parse_integration_method(method);
    std::string why;
    if (!v.IsValid(&why)) throw InputError("--method/--step/--rtol: " + why);
    return v;
  }
};

inline void add_rollout_options(CLI::App& cmd, RolloutArgs& a) {
  cmd.add_option("--method", a.method, "Integrator: rk4 (fixed step), adams or bdf (CVODE)")->capture_default_str();
  cmd.add_option("--step", a.o.rk4_step, "RK4 step, s")->capture_default_str();
  cmd.add_option("--rtol", a.o.rtol, "CVODE relative tolerance")->capture_default_str();
  cmd.add_option("--atol", a.o.atol, "CVODE absolute tolerance")->capture_default_str();
}

}  // namespace fizzy::apps
