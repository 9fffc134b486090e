#include "dynamics/simulation_case.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <stdexcept>
#include <iomanip>
#include <ostream>

#include "common/error.hpp"
#include "common/json_fields.hpp"
#include "dynamics/hybrid_ball.hpp"

namespace fizzy {

namespace jf = json_fields;

BallState state_from_json(const nlohmann::json& j, const std::string& where) {
  jf::check_keys(j, where,
                 {"position", "quaternion", "motor_angle", "angular_velocity", "motor_rate"});
  BallState s;
  const auto p = jf::number_array(j, where, "position", 2);
  const auto q = jf::number_array(j, where, "quaternion", 4);
  const auto w = jf::number_array(j, where, "angular_velocity", 3);
  s.p_WO = Vec2(p[0], p[1]);
  const double qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(qn > 1e-12)) throw InputError("'" + where + ".quaternion' must not be zero");
  s.q_WB = Eigen::Quaterniond(q[0] / qn, q[1] / qn, q[2] / qn, q[3] / qn);
  s.phi = jf::number(j, where, "motor_angle");
  s.w_WB_W = Vec3(w[0], w[1], w[2]);
  s.phidot = jf::number(j, where, "motor_rate");
  return s;
}

nlohmann::json state_to_json(const BallState& s) {
  return {{"position", {s.p_WO.x(), s.p_WO.y()}},
          {"quaternion", {s.q_WB.w(), s.q_WB.x(), s.q_WB.y(), s.q_WB.z()}},
          {"motor_angle", s.phi},
          {"angular_velocity", {s.w_WB_W.x(), s.w_WB_W.y(), s.w_WB_W.z()}},
          {"motor_rate", s.phidot}};
}

SimulationCase simulation_case_from_json(const nlohmann::json& j, const MotorConstants& motor) {
  jf::check_keys(j, "case", {"design", "state", "torque_profile", "duration", "dt_out"});
  SimulationCase c;
  if (!j.contains("design")) throw InputError("missing field 'design'");
  c.design = design_from_json(j.at("design"), "design", motor);
  if (!j.contains("state")) throw InputError("missing field 'state'");
  c.state = state_from_json(j.at("state"), "state");
  c.duration = jf::number(j, "", "duration");
  if (!(c.duration > 0)) throw InputError("'duration' must be > 0");
  c.dt_out = jf::number(j, "", "dt_out");
  if (!(c.dt_out > 0)) throw InputError("'dt_out' must be > 0");
  if (c.duration / c.dt_out > 1e7) throw InputError("'dt_out' is too small for 'duration' (over 1e7 rows)");
  if (j.contains("torque_profile")) {
    const auto& tp = j.at("torque_profile");
    if (!tp.is_array()) throw InputError("'torque_profile' must be an array of [t, u] pairs");
    double t_prev = -INFINITY;
    for (std::size_t i = 0; i < tp.size(); ++i) {
      const std::string name = "torque_profile[" + std::to_string(i) + "]";
      if (!tp[i].is_array() || tp[i].size() != 2) throw InputError("'" + name + "' must be a pair [t, u]");
      const double t = jf::as_number(tp[i][0], name + "[0]");
      const double u = jf::as_number(tp[i][1], name + "[1]");
      if (t < 0) throw InputError("'" + name + "' time must be >= 0");
      if (!(t > t_prev)) throw InputError("'" + name + "' time must be strictly greater than the previous one");
      t_prev = t;
      c.torque_profile.emplace_back(t, u);
    }
  }
  return c;
}

// Binary search (times are strictly increasing): a 1e6-entry profile costs O(log n) per
// command, so a whole run is O(n log n) rather than quadratic.
double profile_command(const std::vector<std::pair<double, double>>& profile, double t) {
  const auto after = std::upper_bound(profile.begin(), profile.end(), t,
                                      [](double tt, const std::pair<double, double>& e) { return tt < e.first; });
  return after == profile.begin() ? 0.0 : std::prev(after)->second;
}

SimulationResult run_simulation(BallSimulator& sim, const SimulationCase& c, const RowSink& sink) {
  sim.reset(to_vector(c.state), 0.0);
  const long rhs_before = sim.rhs_evaluations();
  SimulationResult res;
  // Command switch times inside (0, duration), then the end: each is a restart point.
  std::vector<double> switches;
  for (const auto& [ti, ui] : c.torque_profile) {
    if (ti > 0.0 && ti < c.duration) switches.push_back(ti);
  }
  switches.push_back(c.duration);
  std::size_t k = 0;  // next switch
  auto hold_next = [&](double t_now) {
    sim.set_control(profile_command(c.torque_profile, t_now), switches[k]);
  };
  auto sample = [&](double t) {
    const StateVector& x = sim.state();
    const ContactForce cf = sim.floor_force();
    // A non-finite state is a failed run, never a result (RK4 blows up silently).
    if (!x.allFinite()) {
      throw std::runtime_error("the simulation diverged (non-finite state) before t = " + std::to_string(t) +
                               " s; use a smaller --step, --method adams, or smaller initial speeds");
    }
    const SampleRow row{t, x, sim.model_energy(), cf.normal, cf.friction_ratio, sim.centre_motion()};
    if (sink) {
      sink(row);
    } else {
      res.rows.push_back(row);
    }
  };
  constexpr double kTimeEps = 1e-12;
  hold_next(0.0);
  sample(0.0);
  const long n_out = static_cast<long>(std::floor(c.duration / c.dt_out + 1e-9));
  for (long i = 1; i <= n_out; ++i) {
    const double t_out = std::min(i * c.dt_out, c.duration);
    while (switches[k] < t_out - kTimeEps) {  // command changes before this sample
      sim.advance(switches[k]);
      const double ts = switches[k++];
      hold_next(ts);
    }
    sim.advance(t_out);
    sample(t_out);
    if (std::abs(switches[k] - t_out) <= kTimeEps && k + 1 < switches.size()) {
      ++k;
      hold_next(t_out);
    }
  }
  res.contact = sim.contact_events();
  res.rhs_evaluations = sim.rhs_evaluations() - rhs_before;
  return res;
}

SimulationResult run_simulation(const SimulationCase& c, const IntegratorOptions& opts, const RowSink& sink) {
  const Model model(c.design);
  const std::unique_ptr<BallSimulator> sim = make_analytic_simulator(model, opts);
  return run_simulation(*sim, c, sink);
}

std::string simulation_csv_header() {
  return "t,x,y,qw,qx,qy,qz,phi,wx,wy,wz,phidot,energy,normal_force,friction_ratio,mode,z,vx,vy,vz";
}

void write_simulation_csv_row(std::ostream& out, const SampleRow& row) {
  out << std::setprecision(12) << row.t;
  for (int i = 0; i < 11; ++i) out << "," << row.x[i];
  out << "," << row.energy << "," << row.normal_force << ",";
  if (std::isfinite(row.friction_ratio)) out << row.friction_ratio;
  else out << "inf";
  out << "," << to_string(row.centre.mode) << "," << row.centre.z;
  for (int i = 0; i < 3; ++i) out << "," << row.centre.v[i];
  out << "\n";
}

void write_simulation_csv(std::ostream& out, const SimulationResult& r) {
  out << simulation_csv_header() << "\n";
  for (const SampleRow& row : r.rows) write_simulation_csv_row(out, row);
}

}  // namespace fizzy
