#pragma once
// A simulation case (SPEC §7 `fizzy simulate`): design, initial state, zero-order-hold
// torque profile, duration and output interval; and the run that samples it.
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "dynamics/design.hpp"
#include "dynamics/integrator.hpp"
#include "dynamics/rolling_ball.hpp"
#include "dynamics/simulator.hpp"

namespace fizzy {

struct SimulationCase {
  Design design;
  BallState state;
  // (t_i, u_i): u = u_i on [t_i, t_{i+1}); u = 0 before t_0. Times >= 0, strictly increasing.
  std::vector<std::pair<double, double>> torque_profile;
  double duration = 1.0;  // s, > 0
  double dt_out = 0.01;   // s, > 0
};

// Strict parsing: unknown keys, wrong types, missing fields, non-finite numbers,
// non-physical designs, a zero quaternion, non-positive duration/dt_out and bad profile
// times are InputErrors naming the field.
// `motor`: the --constants preset's motor for a "preset" design (design_from_json).
SimulationCase simulation_case_from_json(const nlohmann::json& j, const MotorConstants& motor = {});
nlohmann::json state_to_json(const BallState& s);
BallState state_from_json(const nlohmann::json& j, const std::string& where = "state");

// One output row (SPEC §7 columns, then the contact mode and the centre's height and
// velocity, which the hybrid model and MuJoCo can leave the rolling values).
struct SampleRow {
  double t;
  StateVector x;
  double energy;
  double normal_force;
  double friction_ratio;
  CentreMotion centre;
};

struct SimulationResult {
  std::vector<SampleRow> rows;
  ContactEvents contact;
  long rhs_evaluations = 0;
};

// Receives the rows of a streaming run (see run_simulation below).
using RowSink = std::function<void(const SampleRow&)>;

// Command in force at time t under the profile.
double profile_command(const std::vector<std::pair<double, double>>& profile, double t);

// On the analytic simulator opts.contact selects (make_analytic_simulator).
SimulationResult run_simulation(const SimulationCase& c, const IntegratorOptions& opts, const RowSink& sink = {});

// The case on any backend (starting from c.state, the profile held between its switch
// times, a row at every multiple of dt_out). The contact columns are the backend's
// floor_force() (the hybrid model's own, MuJoCo's measured one, the reduced model's
// contact_force otherwise); energy its model_energy() (the hybrid energy, height and
// velocity of O included, for the hybrid simulator; the reduced model's otherwise).
// rhs_evaluations counts those of this run.
// With a `sink`, each row goes to it as soon as it is sampled and `rows` stays empty, so a
// 1e7-row case runs in constant memory (fizzy simulate streams its CSV this way). A row
// reaches the sink only after its state was checked finite.
SimulationResult run_simulation(BallSimulator& sim, const SimulationCase& c, const RowSink& sink = {});

// CSV header and rows: t,x,y,qw,qx,qy,qz,phi,wx,wy,wz,phidot,energy,normal_force,friction_ratio,
// mode,z,vx,vy,vz (mode: rolling, sliding or flight).
std::string simulation_csv_header();
void write_simulation_csv(std::ostream& out, const SimulationResult& r);
// One row as write_simulation_csv writes it (12 significant digits), for streaming.
void write_simulation_csv_row(std::ostream& out, const SampleRow& row);

}  // namespace fizzy
