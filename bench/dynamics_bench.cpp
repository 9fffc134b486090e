#include "bench/dynamics_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <sstream>

#include "common/random.hpp"
#include "dynamics/integrator.hpp"
#include "dynamics/model.hpp"

namespace fizzy::bench {

namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The benchmark's start: the original design rolling at 0.3 m/s along +x, block at
// phi = 0 and still relative to the shell (passive: it then swings and rocks).
StateVector start_state() {
  BallState s;
  s.w_WB_W = Vec3(0.0, 3.0, 0.0);
  return to_vector(s);
}

// One rollout of `span` seconds under the 10 Hz schedule `u` (empty: passive, one hold).
StateVector rollout(const Model& m, const IntegratorOptions& o, const std::vector<double>& u,
                    double span, long* rhs) {
  Integrator sim(m, o);
  sim.reset(start_state());
  if (u.empty()) {
    sim.set_control(0.0, span);
    sim.advance(span);
  } else {
    for (std::size_t k = 0; k < u.size(); ++k) {
      const double t1 = std::min(span, 0.1 * static_cast<double>(k + 1));
      sim.set_control(u[k], t1);
      sim.advance(t1);
    }
  }
  if (rhs) *rhs = sim.rhs_evaluations();
  return sim.state();
}

RhsTiming time_rhs(const Model& m, const std::vector<double>& u, int repeats) {
  // States along a real driven trajectory, so branches and magnitudes are typical.
  std::vector<StateVector> states;
  {
    IntegratorOptions o;
    o.monitor_contact = false;
    Integrator sim(m, o);
    sim.reset(start_state());
    for (std::size_t k = 0; k < u.size(); ++k) {
      sim.set_control(u[k], 0.1 * static_cast<double>(k + 1));
      for (int j = 1; j <= 5; ++j) {
        sim.advance(0.1 * static_cast<double>(k) + 0.02 * j);
        states.push_back(sim.state());
      }
    }
  }
  constexpr int kSweeps = 50;
  RhsTiming t;
  t.evaluations = kSweeps * static_cast<long>(states.size());
  std::vector<double> plain, contact;
  StateVector xd;
  ContactForce cf;
  volatile double sink = 0.0;  // keeps the optimizer from dropping the work
  for (int r = 0; r < std::max(3, repeats); ++r) {
    auto t0 = Clock::now();
    for (int s = 0; s < kSweeps; ++s) {
      for (std::size_t i = 0; i < states.size(); ++i) {
        state_derivative(m, states[i], u[i / 5], xd);
        sink = sink + xd[kPhidot];
      }
    }
    auto t1 = Clock::now();
    for (int s = 0; s < kSweeps; ++s) {
      for (std::size_t i = 0; i < states.size(); ++i) {
        state_derivative(m, states[i], u[i / 5], xd, &cf);
        sink = sink + xd[kPhidot] + cf.normal;
      }
    }
    auto t2 = Clock::now();
    plain.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / t.evaluations);
    contact.push_back(std::chrono::duration<double, std::nano>(t2 - t1).count() / t.evaluations);
  }
  t.ns_best = *std::min_element(plain.begin(), plain.end());
  t.ns_median = median(plain);
  t.ns_contact_best = *std::min_element(contact.begin(), contact.end());
  t.ns_contact_median = median(contact);
  return t;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

DynamicsBenchResult run_dynamics_bench(const BenchConfig& config) {
  DynamicsBenchResult res;
  const Model m(preset_design("original"));
  const double span = res.simulated_seconds;
  Rng rng(config.seed);
  std::vector<double> random_u(static_cast<std::size_t>(span * 10.0 + 0.5));
  for (double& v : random_u) v = rng.uniform(-1.0, 1.0);
  res.rhs = time_rhs(m, random_u, config.repeats);

  IntegratorOptions reference;
  reference.rtol = 1e-12;
  reference.atol = 1e-14;
  reference.monitor_contact = false;
  struct Spec {
    IntegrationMethod method;
    double rtol, step;
  };
  const Spec specs[] = {{IntegrationMethod::kCvodeAdams, 1e-6, 0.0},
                        {IntegrationMethod::kRk4, 0.0, 0.005},
                        {IntegrationMethod::kRk4, 0.0, 0.010}};
  for (const bool driven : {false, true}) {
    const std::vector<double> u = driven ? random_u : std::vector<double>{};
    const StateVector ref = rollout(m, reference, u, span, nullptr);
    for (const Spec& sp : specs) {
      IntegratorOptions o;  // contact monitoring on, as every simulation runs it
      o.method = sp.method;
      if (sp.method == IntegrationMethod::kRk4) {
        o.rk4_step = sp.step;
      } else {
        o.rtol = sp.rtol;
      }
      RolloutTiming rt;
      rt.command = driven ? "random 10 Hz" : "passive";
      rt.method = to_string(sp.method);
      rt.rtol = sp.rtol;
      rt.step = sp.step;
      rt.name = rt.command + " / " +
                (sp.method == IntegrationMethod::kRk4 ? "rk4 h " + fmt("%g", sp.step * 1e3) + " ms"
                                                      : "adams rtol " + fmt("%g", sp.rtol));
      std::vector<double> ms, cpu;
      StateVector x;
      for (int r = 0; r < std::max(1, config.repeats); ++r) {
        auto t0 = Clock::now();
        const double c0 = cpu_time_ms();
        x = rollout(m, o, u, span, &rt.rhs_evaluations);
        ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        cpu.push_back(cpu_time_ms() - c0);
      }
      rt.ms_best = *std::min_element(ms.begin(), ms.end());
      rt.ms_median = median(ms);
      rt.cpu_ms_best = *std::min_element(cpu.begin(), cpu.end());
      rt.cpu_ms_median = median(cpu);
      rt.final_position_error = (x.head<2>() - ref.head<2>()).norm();
      res.rollouts.push_back(rt);
    }
  }
  return res;
}

nlohmann::json to_json(const DynamicsBenchResult& r) {
  nlohmann::json rollouts = nlohmann::json::array();
  for (const RolloutTiming& t : r.rollouts) {
    nlohmann::json j = {{"name", t.name},
                        {"command", t.command},
                        {"method", t.method},
                        {"ms_best", t.ms_best},
                        {"ms_median", t.ms_median},
                        {"cpu_ms_best", t.cpu_ms_best},
                        {"cpu_ms_median", t.cpu_ms_median},
                        {"rhs_evaluations", t.rhs_evaluations},
                        {"final_position_error_m", t.final_position_error}};
    if (t.method == "rk4") {
      j["step_s"] = t.step;
    } else {
      j["rtol"] = t.rtol;
    }
    rollouts.push_back(j);
  }
  return {{"design", "original"},
          {"simulated_seconds", r.simulated_seconds},
          {"rhs_ns_best", r.rhs.ns_best},
          {"rhs_ns_median", r.rhs.ns_median},
          {"rhs_with_contact_ns_best", r.rhs.ns_contact_best},
          {"rhs_with_contact_ns_median", r.rhs.ns_contact_median},
          {"rhs_evaluations_timed", r.rhs.evaluations},
          {"rollouts", rollouts}};
}

std::string to_text(const DynamicsBenchResult& r) {
  std::ostringstream o;
  o << "dynamics (original design)\n";
  o << "  right-hand side:              " << fmt("%7.1f", r.rhs.ns_best) << " ns best, "
    << fmt("%.1f", r.rhs.ns_median) << " median\n";
  o << "  right-hand side + contact:    " << fmt("%7.1f", r.rhs.ns_contact_best) << " ns best, "
    << fmt("%.1f", r.rhs.ns_contact_median) << " median\n";
  o << "  " << r.simulated_seconds << " simulated seconds:\n";
  for (const RolloutTiming& t : r.rollouts) {
    char line[200];
    std::snprintf(line, sizeof line,
                  "    %-30s %8.3f ms best, %8.3f median (CPU %.3f best), %7ld RHS, end position error %.1e m\n",
                  t.name.c_str(), t.ms_best, t.ms_median, t.cpu_ms_best, t.rhs_evaluations,
                  t.final_position_error);
    o << line;
  }
  return o.str();
}

BenchReport dynamics_section(const BenchConfig& config) {
  const DynamicsBenchResult r = run_dynamics_bench(config);
  return {to_json(r), to_text(r)};
}

}  // namespace fizzy::bench
