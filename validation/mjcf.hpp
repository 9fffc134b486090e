#pragma once
// The MuJoCo reference model of a Fizzy design, built in code (docs/validation.md §1).
//
// Bodies (MJCF, all inertias explicit because MuJoCo 2.2.2 computes no shell inertia):
//   world:  floor plane (z = 0)
//   shell:  free joint, mass m_s at O, inertia I_s 1 (Model::shell_inertia), sphere geom R
//   axle:   welded child of shell, mass m_a at (0, b, 0), diaginertia (eps, I_ax, I_ax)
//           (the SPEC's zero about e1 is not allowed by MuJoCo: eps = tiny_inertia)
//   block:  hinge "motor" about +e1 through (0, b, 0); point mass m_b at (a, b + r, 0) when
//           phi = 0, diaginertia (eps, eps, eps)
//   motor:  ctrl in [-1, 1]; ideal source: <motor gear=tau_max>; DC model: <general>
//           with force tau_max*ctrl - (tau_max/no_load_speed)*phidot clipped to +-tau_max
//   motor_damping -> hinge damping. Only the shell sphere collides (with the floor).
#include <array>
#include <string>

#include "dynamics/model.hpp"

struct mjModel_;

namespace fizzy {

enum class MjIntegrator { kEuler, kRk4, kImplicit };
enum class MjCone { kPyramidal, kElliptic };

// "euler" | "rk4" | "implicit", "pyramidal" | "elliptic" (InputError otherwise).
MjIntegrator parse_mj_integrator(const std::string& s);
MjCone parse_mj_cone(const std::string& s);
std::string to_string(MjIntegrator i);
std::string to_string(MjCone c);

// MuJoCo contact and solver settings. Defaults chosen by the sweep of
// `fizzy validate sweep` (docs/validation.md §3).
struct MujocoOptions {
  // Defaults: the most accurate row of the sweep at 2 ms (docs/validation.md §3): errors
  // against the exact model are set by contact softness, not by the step, once RK4 runs.
  double timestep = 0.002;                 // s, fixed step
  MjIntegrator integrator = MjIntegrator::kRk4;
  MjCone cone = MjCone::kElliptic;
  int condim = 3;                          // 3: sliding friction; 4: + spin; 6: + rolling
  double impratio = 10.0;                  // friction-to-normal impedance ratio (elliptic)
  int noslip_iterations = 10;              // post-solve slip removal sweeps (0 = off)
  double noslip_tolerance = 1e-6;
  std::array<double, 2> solref = {0.004, 1.0};   // (timeconst s, dampratio); >= 2 timestep
  std::array<double, 5> solimp = {0.999, 0.9999, 0.001, 0.5, 2.0};  // (dmin, dmax, width, ...)
  double torsional_friction = 0.0;         // condim >= 4 (m); SPEC: no spin resistance
  double rolling_friction = 0.0;           // condim 6 (m); SPEC: no rolling resistance
  int solver_iterations = 100;
  double solver_tolerance = 1e-10;
  double tiny_inertia = 1e-10;             // kg m^2 where the SPEC has zero (see header)
  // A ball whose contact slips faster than this (m/s) is reported as skidding
  // (ContactEvents::friction_exceeded for this backend).
  double skid_speed = 0.02;

  bool IsValid(std::string* why = nullptr) const;
};

// The MJCF document (XML text) for the model's design under these options.
std::string build_mjcf(const Model& model, const MujocoOptions& options);

// Compiles an MJCF string through MuJoCo's virtual file system (mj_makeEmptyFileVFS +
// mj_loadXML in 2.2.2). Throws std::runtime_error with MuJoCo's message on failure.
// The caller owns the result (mj_deleteModel).
mjModel_* load_mjcf_string(const std::string& xml);

}  // namespace fizzy
