#include "validation/crossval.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numbers>
#include <sstream>

#include "common/random.hpp"
#include "common/run_clock.hpp"
#include "controllers/vmc.hpp"

namespace fizzy {

namespace {

StateVector tilted_rolling_start() {
  BallState s;
  s.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Vec3(0.3, 1, 0.2).normalized()));
  s.phi = 1.0;
  s.w_WB_W = Vec3(2.0, -1.0, 0.5);
  s.phidot = 0.5;
  return to_vector(s);
}

StateVector upright_rest() {
  StateVector x = StateVector::Zero();
  x[kQw] = 1.0;
  return x;
}

// 10 Hz commands, uniform in [-amplitude, amplitude], from a seeded stream (the same for
// both backends).
CommandSchedule random_schedule(std::uint64_t seed, double duration, double tick,
                                double amplitude) {
  Rng rng(seed);
  const int n = static_cast<int>(std::ceil(duration / tick)) + 1;
  auto u = std::make_shared<std::vector<double>>();
  for (int i = 0; i < n; ++i) u->push_back(amplitude * rng.uniform(-1.0, 1.0));
  return [u](int k, double, const StateVector&) {
    return (*u)[std::min<std::size_t>(static_cast<std::size_t>(k), u->size() - 1)];
  };
}

double quat_angle(const StateVector& a, const StateVector& b) {
  const Eigen::Quaterniond qa(a[kQw], a[kQx], a[kQy], a[kQz]);
  const Eigen::Quaterniond qb(b[kQw], b[kQx], b[kQy], b[kQz]);
  return qa.normalized().angularDistance(qb.normalized());
}

double max_of(const std::vector<double>& v) {
  return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
}

}  // namespace

std::vector<ValidationCase> standard_cases(const Design& design, std::uint64_t seed,
                                           double duration) {
  std::vector<ValidationCase> cs;
  ValidationCase c;
  c.design = design;
  c.duration = duration;

  c.name = "passive";
  c.x0 = tilted_rolling_start();
  c.command = [](int, double, const StateVector&) { return 0.0; };
  cs.push_back(c);

  c.name = "held";
  c.x0 = upright_rest();
  c.command = [](int, double, const StateVector&) { return 0.5; };
  cs.push_back(c);

  // Full-range random steps make the analytic contact monitor fire (friction demand and
  // lift-off at every reversal, docs/validation.md §4); +-0.2 keeps the ball rolling.
  c.name = "random10hz_0.2";
  c.x0 = tilted_rolling_start();
  c.command = random_schedule(seed, duration, c.tick, 0.2);
  cs.push_back(c);

  c.name = "vmc";
  c.x0 = upright_rest();
  {
    const auto model = std::make_shared<Model>(design);
    const Vec2 target(1.5, 1.0);
    c.command = [model, target](int, double, const StateVector& x) {
      return vmc_terms(*model, VmcOptions{}, x, target).u;
    };
  }
  cs.push_back(c);
  return cs;
}

std::vector<ValidationCase> flagged_cases(const Design& design, std::uint64_t seed,
                                          double duration) {
  std::vector<ValidationCase> cs;
  ValidationCase c;
  c.duration = duration;

  // SPEC §2: the ideal source at full command spins the block up until it lifts the ball.
  c.name = "liftoff_ideal";
  // Kept short: phidot grows without bound, and past ~1.2 s MuJoCo's 2 ms RK4 step is
  // unstable (phidot h > 2 rad per step).
  c.duration = std::min(duration, 1.0);
  c.design = design;
  c.design.no_load_speed.reset();
  c.x0 = upright_rest();
  c.command = [](int, double, const StateVector&) { return 1.0; };
  cs.push_back(c);

  // Full-range random 10 Hz commands: each reversal demands more than mu N of friction
  // and briefly a negative normal force.
  c.name = "random10hz_full";
  c.duration = duration;
  c.design = design;
  c.x0 = tilted_rolling_start();
  c.command = random_schedule(seed, duration, c.tick, 1.0);
  cs.push_back(c);

  // Mild random commands on a slippery floor: the demanded friction exceeds mu N.
  c.name = "skid_mu0.1";
  c.design = design;
  c.design.mu = 0.1;
  c.x0 = tilted_rolling_start();
  c.command = random_schedule(seed, duration, c.tick, 0.2);
  cs.push_back(c);
  return cs;
}

Trajectory run_case(BallSimulator& sim, const ValidationCase& c) {
  Trajectory tr;
  std::optional<MeasuredContact> measured;  // at the last record, so its stats are final
  auto record = [&] {
    tr.t.push_back(sim.time());
    tr.x.push_back(sim.state());
    measured = sim.measured_contact();
    tr.energy.push_back(measured ? measured->energy : sim.model_energy());
    tr.slip.push_back(measured ? measured->slip_speed : 0.0);
    tr.hop.push_back(measured ? measured->hop : 0.0);
  };
  const auto t0 = std::chrono::steady_clock::now();
  sim.reset(c.x0, 0.0);
  const int ticks = static_cast<int>(std::llround(c.duration / c.tick));
  const int per_tick = std::max(1, static_cast<int>(std::llround(c.tick / c.sample)));
  record();
  for (int k = 0; k < ticks; ++k) {
    const double t_start = k * c.tick, t_end = (k + 1) * c.tick;
    sim.set_control(c.command(k, t_start, sim.state()), t_end);
    for (int j = 1; j <= per_tick; ++j) {
      sim.advance(j == per_tick ? t_end : t_start + j * c.tick / per_tick);
      record();
    }
  }
  tr.wall_seconds = seconds_since(t0);
  tr.events = sim.contact_events();
  if (measured) tr.mj_stats = measured->stats;
  return tr;
}

double TrajectoryError::max_position() const { return max_of(position); }
double TrajectoryError::max_angle() const { return max_of(angle); }
double TrajectoryError::max_phi() const { return max_of(phi); }

TrajectoryError compare(const Trajectory& a, const Trajectory& b) {
  TrajectoryError e;
  const std::size_t n = std::min(a.t.size(), b.t.size());
  for (std::size_t i = 0; i < n; ++i) {
    e.t.push_back(a.t[i]);
    e.position.push_back(std::hypot(a.x[i][kX] - b.x[i][kX], a.x[i][kY] - b.x[i][kY]));
    e.angle.push_back(quat_angle(a.x[i], b.x[i]));
    e.phi.push_back(std::abs(a.x[i][kPhi] - b.x[i][kPhi]));
  }
  return e;
}

IntegratorOptions reference_integrator() {
  IntegratorOptions o;
  o.method = IntegrationMethod::kCvodeAdams;
  o.rtol = 1e-11;
  o.atol = 1e-13;
  return o;
}

// ---- Settings sweep --------------------------------------------------------------------

std::vector<SweepVariant> sweep_variants() {
  std::vector<SweepVariant> v;
  // MuJoCo's own defaults (timestep 2 ms, Euler, pyramidal, condim 3, impratio 1,
  // solref 0.02 1, solimp 0.9 0.95 0.001, tolerance 1e-8).
  MujocoOptions d;
  d.timestep = 0.002;
  d.integrator = MjIntegrator::kEuler;
  d.cone = MjCone::kPyramidal;
  d.condim = 3;
  d.impratio = 1.0;
  d.noslip_iterations = 0;
  d.solref = {0.02, 1.0};
  d.solimp = {0.9, 0.95, 0.001, 0.5, 2.0};
  d.solver_tolerance = 1e-8;
  v.push_back({"mujoco_defaults", d});
  auto add = [&](const std::string& name, auto change) {
    MujocoOptions o = d;
    change(o);
    v.push_back({name, o});
  };
  add("dt_1ms", [](MujocoOptions& o) { o.timestep = 0.001; });
  add("dt_0.5ms", [](MujocoOptions& o) { o.timestep = 0.0005; });
  add("rk4", [](MujocoOptions& o) { o.integrator = MjIntegrator::kRk4; });
  add("implicit", [](MujocoOptions& o) { o.integrator = MjIntegrator::kImplicit; });
  add("elliptic", [](MujocoOptions& o) { o.cone = MjCone::kElliptic; });
  add("elliptic_impratio10", [](MujocoOptions& o) {
    o.cone = MjCone::kElliptic;
    o.impratio = 10;
  });
  add("elliptic_impratio100", [](MujocoOptions& o) {
    o.cone = MjCone::kElliptic;
    o.impratio = 100;
  });
  add("condim6", [](MujocoOptions& o) { o.condim = 6; });
  add("condim6_elliptic", [](MujocoOptions& o) {
    o.condim = 6;
    o.cone = MjCone::kElliptic;
  });
  add("noslip10", [](MujocoOptions& o) { o.noslip_iterations = 10; });
  add("noslip10_elliptic", [](MujocoOptions& o) {
    o.noslip_iterations = 10;
    o.cone = MjCone::kElliptic;
  });
  add("solref_4ms", [](MujocoOptions& o) { o.solref = {0.004, 1.0}; });
  add("solimp_stiff", [](MujocoOptions& o) { o.solimp = {0.95, 0.99, 0.001, 0.5, 2.0}; });
  add("tol_1e-10", [](MujocoOptions& o) { o.solver_tolerance = 1e-10; });
  // Combined candidates.
  auto candidate = [&](const std::string& name, double dt, MjIntegrator integ, int noslip) {
    MujocoOptions o = d;
    o.timestep = dt;
    o.integrator = integ;
    o.cone = MjCone::kElliptic;
    o.impratio = 10;
    o.noslip_iterations = noslip;
    o.solref = {std::max(0.004, 2 * dt), 1.0};
    o.solimp = {0.95, 0.99, 0.001, 0.5, 2.0};
    o.solver_tolerance = 1e-10;
    v.push_back({name, o});
  };
  candidate("cand_euler_1ms", 0.001, MjIntegrator::kEuler, 0);
  candidate("cand_rk4_1ms", 0.001, MjIntegrator::kRk4, 0);
  candidate("cand_rk4_1ms_noslip", 0.001, MjIntegrator::kRk4, 10);
  candidate("cand_rk4_0.5ms", 0.0005, MjIntegrator::kRk4, 0);
  candidate("cand_rk4_2ms", 0.002, MjIntegrator::kRk4, 0);
  candidate("cand_euler_0.5ms_noslip", 0.0005, MjIntegrator::kEuler, 10);
  candidate("cand_rk4_2ms_noslip", 0.002, MjIntegrator::kRk4, 10);
  candidate("cand_rk4_2ms_noslip", 0.002, MjIntegrator::kRk4, 10);
  v.back().name = "cand_rk4_2ms_noslip_solimp999";
  v.back().options.solimp = {0.99, 0.999, 0.001, 0.5, 2.0};
  candidate("cand_rk4_1ms_noslip_solref2ms", 0.001, MjIntegrator::kRk4, 10);
  v.back().options.solref = {0.002, 1.0};
  candidate("cand_rk4_2ms_noslip_pyramidal", 0.002, MjIntegrator::kRk4, 10);
  v.back().options.cone = MjCone::kPyramidal;
  v.back().options.impratio = 1;
  const std::array<double, 5> solimp999 = {0.99, 0.999, 0.001, 0.5, 2.0};
  candidate("cand_rk4_2ms_solimp999", 0.002, MjIntegrator::kRk4, 0);
  v.back().options.solimp = solimp999;
  candidate("cand_rk4_2ms_noslip_solimp9999", 0.002, MjIntegrator::kRk4, 10);
  v.back().options.solimp = {0.999, 0.9999, 0.001, 0.5, 2.0};
  candidate("cand_rk4_4ms_noslip_solimp999", 0.004, MjIntegrator::kRk4, 10);
  v.back().options.solimp = solimp999;
  // Same cost per simulated second as RK4 at 2 ms (four force evaluations per 2 ms).
  candidate("cand_euler_0.5ms_noslip_solimp999", 0.0005, MjIntegrator::kEuler, 10);
  v.back().options.solimp = solimp999;
  candidate("cand_euler_0.5ms_noslip_solimp999_solref1ms", 0.0005, MjIntegrator::kEuler, 10);
  v.back().options.solimp = solimp999;
  v.back().options.solref = {0.001, 1.0};
  v.push_back({"chosen_defaults", MujocoOptions{}});
  return v;
}

std::vector<SweepRow> run_sweep(const std::vector<SweepVariant>& variants,
                                const std::vector<ValidationCase>& cases) {
  std::vector<SweepRow> rows;
  for (const ValidationCase& c : cases) {
    const Model model(c.design);
    Integrator ref_sim(model, reference_integrator());
    const Trajectory ref = run_case(ref_sim, c);
    for (const SweepVariant& v : variants) {
      MujocoBall mj(model, v.options);
      const Trajectory tr = run_case(mj, c);
      const TrajectoryError e = compare(ref, tr);
      SweepRow r;
      r.variant = v.name;
      r.case_name = c.name;
      r.options = v.options;
      r.max_slip = tr.mj_stats.max_slip_speed;
      r.mean_slip = tr.mj_stats.slip_distance / c.duration;
      // Energy change against the reference's change (the DC motor's back-EMF brakes
      // both), in units of m g R.
      const double scale = model.m_total() * model.design().g * model.design().R;
      double de = 0.0;
      for (std::size_t i = 0; i < std::min(tr.energy.size(), ref.energy.size()); ++i) {
        de = std::max(de, std::abs((tr.energy[i] - tr.energy[0]) - (ref.energy[i] - ref.energy[0])));
      }
      r.energy_drift = de / scale;
      r.final_position_error = e.final_position();
      r.max_position_error = e.max_position();
      r.max_angle_error = e.max_angle();
      r.max_phi_error = e.max_phi();
      r.steps_per_second = tr.mj_stats.steps / tr.wall_seconds;
      r.realtime_factor = c.duration / tr.wall_seconds;
      r.lift_off = tr.events.lift_off;
      rows.push_back(r);
    }
  }
  return rows;
}

std::string options_summary(const MujocoOptions& o) {
  std::ostringstream s;
  s << "dt=" << o.timestep * 1e3 << "ms " << to_string(o.integrator) << " " << to_string(o.cone)
    << " condim=" << o.condim << " impratio=" << o.impratio << " noslip=" << o.noslip_iterations
    << " solref=(" << o.solref[0] << "," << o.solref[1] << ") solimp=(" << o.solimp[0] << ","
    << o.solimp[1] << ") tol=" << o.solver_tolerance;
  return s.str();
}

nlohmann::json to_json(const MujocoOptions& o) {
  return {{"timestep", o.timestep},
          {"integrator", to_string(o.integrator)},
          {"cone", to_string(o.cone)},
          {"condim", o.condim},
          {"impratio", o.impratio},
          {"noslip_iterations", o.noslip_iterations},
          {"solref", o.solref},
          {"solimp", o.solimp},
          {"solver_iterations", o.solver_iterations},
          {"solver_tolerance", o.solver_tolerance},
          {"tiny_inertia", o.tiny_inertia}};
}

nlohmann::json to_json(const SweepRow& r) {
  auto num = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(); };
  return {{"variant", r.variant},
          {"case", r.case_name},
          {"options", to_json(r.options)},
          {"max_slip_m_s", r.max_slip},
          {"mean_slip_m_s", r.mean_slip},
          {"energy_drift_rel", num(r.energy_drift)},
          {"final_position_error_m", r.final_position_error},
          {"max_position_error_m", r.max_position_error},
          {"max_angle_error_rad", r.max_angle_error},
          {"max_phi_error_rad", r.max_phi_error},
          {"steps_per_second", r.steps_per_second},
          {"realtime_factor", r.realtime_factor},
          {"lift_off", r.lift_off}};
}

// ---- Analytic convergence --------------------------------------------------------------

std::vector<ConvergenceRow> analytic_convergence(const std::vector<ValidationCase>& cases) {
  std::vector<ConvergenceRow> rows;
  for (const ValidationCase& c : cases) {
    const Model model(c.design);
    Integrator ref_sim(model, reference_integrator());
    const Trajectory ref = run_case(ref_sim, c);
    auto add = [&](const IntegratorOptions& o, const std::string& label) {
      Integrator sim(model, o);
      const Trajectory tr = run_case(sim, c);
      const TrajectoryError e = compare(ref, tr);
      ConvergenceRow r;
      r.method = label;
      r.rtol = o.method == IntegrationMethod::kRk4 ? 0 : o.rtol;
      r.step = o.method == IntegrationMethod::kRk4 ? o.rk4_step : 0;
      r.case_name = c.name;
      r.max_position_error = e.max_position();
      r.max_angle_error = e.max_angle();
      r.realtime_factor = c.duration / tr.wall_seconds;
      rows.push_back(r);
    };
    for (double rtol : {1e-4, 1e-6, 1e-8, 1e-10, 1e-12}) {
      IntegratorOptions o;
      o.rtol = rtol;
      o.atol = rtol * 1e-2;
      std::ostringstream s;
      s << "adams rtol=" << rtol;
      add(o, s.str());
    }
    for (double h : {0.02, 0.01, 0.005, 0.002, 0.001}) {
      IntegratorOptions o;
      o.method = IntegrationMethod::kRk4;
      o.rk4_step = h;
      std::ostringstream s;
      s << "rk4 h=" << h;
      add(o, s.str());
    }
  }
  return rows;
}

}  // namespace fizzy
