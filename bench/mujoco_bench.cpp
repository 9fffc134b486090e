#include "bench/mujoco_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <sstream>
#include <vector>

#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"
#include "validation/backend.hpp"
#include "validation/crossval.hpp"

namespace fizzy::bench {

namespace {

using Clock = std::chrono::steady_clock;

struct ProxyTiming {
  double ms_best = 0, ms_median = 0;
  double simulated_seconds = 0;  // sum of trial times
  double mean_time = 0;          // the proxy value (mean time to target), s
};

ProxyTiming time_proxy(const Model& model, const SimulatorOptions& so, int repeats,
                       std::uint64_t seed) {
  const std::vector<TrialSpec> trials = random_trials(seed, 20);
  EvaluationOptions eo;
  eo.threads = 1;  // per-core speed: the search parallelizes over designs and trials
  std::vector<double> ms;
  ProxyTiming p;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = Clock::now();
    const auto res = run_trials(model, [] { return std::make_unique<VmcController>(); },
                                simulator_factory(so), trials, eo);
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    double sum = 0;
    for (const auto& t : res) sum += t.time;
    p.simulated_seconds = sum;
    p.mean_time = sum / static_cast<double>(res.size());
  }
  std::sort(ms.begin(), ms.end());
  p.ms_best = ms.front();
  p.ms_median = ms[ms.size() / 2];
  return p;
}

// Max position error against the reference over the unflagged validation cases.
double max_error(const std::vector<ValidationCase>& cases, const SimulatorOptions& so) {
  double e = 0;
  for (const ValidationCase& c : cases) {
    const Model model(c.design);
    Integrator ref_sim(model, reference_integrator());
    const Trajectory ref = run_case(ref_sim, c);
    auto sim = make_simulator(model, so);
    e = std::max(e, compare(ref, run_case(*sim, c)).max_position());
  }
  return e;
}

}  // namespace

BenchReport mujoco_section(const BenchConfig& config) {
  const Design design = preset_design("original");
  const Model model(design);
  SimulatorOptions analytic, matched, mujoco;
  analytic.backend = Backend::kAnalytic;  // rollout_integrator(): RK4 at its default step,
  // on the reduced rolling model (the ratios in docs/validation.md are that model's)
  analytic.analytic.contact = ContactModel::kRolling;
  mujoco.backend = Backend::kMujoco;
  const std::vector<ValidationCase> cases = standard_cases(design, config.seed, 5.0);
  const double err_mj = max_error(cases, mujoco);
  const double err_an = max_error(cases, analytic);
  // Halve the analytic step until it is at least as accurate as MuJoCo.
  matched.backend = Backend::kAnalytic;
  matched.analytic.contact = ContactModel::kRolling;
  double err_matched = err_an;
  while (err_matched > err_mj && matched.analytic.rk4_step > 1e-4) {
    matched.analytic.rk4_step *= 0.5;
    err_matched = max_error(cases, matched);
  }
  // MuJoCo takes seconds per repeat: at most 2 repeats of it.
  const ProxyTiming pa = time_proxy(model, analytic, config.repeats, config.seed);
  const ProxyTiming pm = time_proxy(model, matched, config.repeats, config.seed);
  const ProxyTiming pj = time_proxy(model, mujoco, std::min(config.repeats, 2), config.seed);
  auto rate = [](const ProxyTiming& p) { return p.simulated_seconds / (p.ms_best * 1e-3); };
  BenchReport rep;
  rep.json = {
      {"design", "original"},
      {"trials", 20},
      {"threads", 1},
      {"mujoco_options", to_json(MujocoOptions{})},
      {"analytic_rk4_step", analytic.analytic.rk4_step},
      {"matched_rk4_step", matched.analytic.rk4_step},
      {"vmc_proxy_ms_analytic", pa.ms_best},
      {"vmc_proxy_ms_analytic_median", pa.ms_median},
      {"vmc_proxy_ms_analytic_matched", pm.ms_best},
      {"vmc_proxy_ms_mujoco", pj.ms_best},
      {"vmc_proxy_ms_mujoco_median", pj.ms_median},
      {"vmc_proxy_value_analytic_s", pa.mean_time},
      {"vmc_proxy_value_mujoco_s", pj.mean_time},
      {"sim_s_per_wall_s_analytic", rate(pa)},
      {"sim_s_per_wall_s_analytic_matched", rate(pm)},
      {"sim_s_per_wall_s_mujoco", rate(pj)},
      {"speed_ratio", pj.ms_best / pa.ms_best},
      {"speed_ratio_matched", pj.ms_best / pm.ms_best},
      {"max_position_error_m_analytic", err_an},
      {"max_position_error_m_analytic_matched", err_matched},
      {"max_position_error_m_mujoco", err_mj},
      {"target_met", pj.ms_best / pm.ms_best >= 30.0 && err_matched <= err_mj}};
  char buf[512];
  std::ostringstream o;
  o << "mujoco (20-trial VMC proxy, original, 1 thread):\n";
  std::snprintf(buf, sizeof buf,
                "  analytic rk4 h=%.4g:  %9.1f ms (%.0f sim s / wall s), error %.1e m\n"
                "  analytic rk4 h=%.4g:  %9.1f ms (%.0f sim s / wall s), error %.1e m (matched)\n"
                "  mujoco:               %9.1f ms (%.0f sim s / wall s), error %.1e m\n"
                "  ratio %.0fx (rollout step), %.0fx (accuracy-matched step)\n",
                analytic.analytic.rk4_step, pa.ms_best, rate(pa), err_an, matched.analytic.rk4_step,
                pm.ms_best, rate(pm), err_matched, pj.ms_best, rate(pj), err_mj,
                pj.ms_best / pa.ms_best, pj.ms_best / pm.ms_best);
  o << buf;
  rep.text = o.str();
  return rep;
}

}  // namespace fizzy::bench
