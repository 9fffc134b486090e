#pragma once
// Cross-validation of the analytic model against MuJoCo (docs/validation.md §3-§5):
// identical starts and command schedules on both backends, errors against the horizon,
// the MuJoCo settings sweep, and the analytic model's own convergence.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dynamics/integrator.hpp"
#include "dynamics/simulator.hpp"
#include "validation/mjcf.hpp"
#include "validation/mujoco_ball.hpp"

namespace fizzy {

// Command for the tick starting at time t, from the state at that time (closed loop).
using CommandSchedule = std::function<double(int tick, double t, const StateVector& x)>;

struct ValidationCase {
  std::string name;
  Design design;
  StateVector x0;
  CommandSchedule command;
  double duration = 5.0;   // s
  double tick = 0.1;       // s, zero-order hold of the command (10 Hz)
  double sample = 0.02;    // s, output interval (divides tick)
};

// The standard cases on `design` (the analytic contact monitor stays quiet on `original`):
// passive roll, held command 0.5, 10 Hz random commands in [-0.2, 0.2] (seeded), VMC
// closed loop to a fixed target. Flagged cases: ideal torque source at full command
// (lift-off), full-range 10 Hz random commands, and the mild schedule on a floor with
// mu = 0.1 (friction demand).
std::vector<ValidationCase> standard_cases(const Design& design, std::uint64_t seed,
                                           double duration);
std::vector<ValidationCase> flagged_cases(const Design& design, std::uint64_t seed,
                                          double duration);

struct Trajectory {
  std::vector<double> t;
  std::vector<StateVector> x;
  std::vector<double> energy;      // MuJoCo's own (measured_contact()), else model_energy()
  std::vector<double> slip;        // contact-point slip speed (MuJoCo), else 0
  std::vector<double> hop;         // z_O - R (MuJoCo), else 0
  ContactEvents events;
  ContactStats mj_stats;           // MuJoCo only (measured_contact()), else zeros
  double wall_seconds = 0.0;
};

// Runs the case on `sim` (reset to x0 at t = 0).
Trajectory run_case(BallSimulator& sim, const ValidationCase& c);

// Errors of b against the reference a at each common sample.
struct TrajectoryError {
  std::vector<double> t, position, angle, phi;  // m, rad (rotation angle), rad
  double final_position() const { return position.empty() ? 0 : position.back(); }
  double max_position() const;
  double max_angle() const;
  double max_phi() const;
};
TrajectoryError compare(const Trajectory& ref, const Trajectory& b);

// The analytic reference: CVODE Adams at rtol 1e-11 / atol 1e-13 (its tolerance sweep,
// analytic_convergence(), shows the position is converged to < 1e-8 m there).
IntegratorOptions reference_integrator();

// ---- Settings sweep --------------------------------------------------------------------
struct SweepVariant {
  std::string name;
  MujocoOptions options;
};
// The variants of the sweep (MuJoCo defaults, then one change at a time, then candidates).
std::vector<SweepVariant> sweep_variants();

struct SweepRow {
  std::string variant, case_name;
  MujocoOptions options;
  double max_slip = 0, mean_slip = 0;   // m/s
  double energy_drift = 0;   // max_t |dE_mj(t) - dE_ref(t)| / (m g R), dE = E(t) - E(0)
  double final_position_error = 0, max_position_error = 0;  // m
  double max_angle_error = 0, max_phi_error = 0;            // rad
  double steps_per_second = 0;          // MuJoCo steps per wall second
  double realtime_factor = 0;           // simulated s per wall s
  bool lift_off = false;
};
std::vector<SweepRow> run_sweep(const std::vector<SweepVariant>& variants,
                                const std::vector<ValidationCase>& cases);
nlohmann::json to_json(const SweepRow& r);

// ---- Analytic convergence --------------------------------------------------------------
struct ConvergenceRow {
  std::string method;       // "adams rtol=1e-6" / "rk4 h=0.01"
  double rtol = 0, step = 0;
  std::string case_name;
  double max_position_error = 0, max_angle_error = 0;  // vs reference_integrator()
  double realtime_factor = 0;
};
std::vector<ConvergenceRow> analytic_convergence(const std::vector<ValidationCase>& cases);

std::string options_summary(const MujocoOptions& o);
nlohmann::json to_json(const MujocoOptions& o);

}  // namespace fizzy
