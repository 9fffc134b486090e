#include "bench/hybrid_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <sstream>
#include <vector>

#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/hybrid_ball.hpp"

namespace fizzy::bench {

namespace {

using Clock = std::chrono::steady_clock;

struct Run {
  std::vector<double> ms;
  double mean_time = 0;          // the proxy value, s
  double simulated_seconds = 0;  // sum of the trials' times
  long rhs = 0;                  // right-hand sides over the 20 trials
  long left_rolling = 0;         // trials that slid or flew (hybrid)
};

// One proxy evaluation: 20 trials, one thread, one simulator reused as the proxy does.
void time_once(const Model& model, const IntegratorOptions& io, const std::vector<TrialSpec>& trials,
               Run& run) {
  std::vector<BallSimulator*> sims;
  const SimulatorFactory base = analytic_simulator(io);
  const SimulatorFactory counted = [&](const Model& m) {
    auto s = base(m);
    sims.push_back(s.get());
    return s;
  };
  EvaluationOptions eo;
  eo.threads = 1;
  const auto t0 = Clock::now();
  const auto res = run_trials(model, [] { return std::make_unique<VmcController>(); }, counted,
                              trials, eo);
  run.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  double sum = 0;
  long left = 0;
  for (const auto& r : res) {
    sum += r.time;
    left += r.lift_off || r.friction_exceeded;
  }
  run.simulated_seconds = sum;
  run.mean_time = sum / static_cast<double>(res.size());
  run.left_rolling = left;
  run.rhs = 0;
  for (const BallSimulator* s : sims) run.rhs += analytic_rhs_evaluations(*s);
}

double best(std::vector<double> v) { return *std::min_element(v.begin(), v.end()); }
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

BenchReport hybrid_section(const BenchConfig& config) {
  const Model model(preset_design("original"));
  const std::vector<TrialSpec> trials = random_trials(config.seed, 20);
  IntegratorOptions rolling = proxy_integrator(), hybrid = proxy_integrator();
  hybrid.contact = ContactModel::kHybrid;
  Run r, h;
  // Interleaved, so that a load change hits both.
  for (int i = 0; i < std::max(1, config.repeats); ++i) {
    time_once(model, rolling, trials, r);
    time_once(model, hybrid, trials, h);
  }
  const double ratio = best(h.ms) / best(r.ms);
  BenchReport rep;
  rep.json = {{"design", "original"},
              {"trials", 20},
              {"threads", 1},
              {"rk4_step", rolling.rk4_step},
              {"proxy_ms_rolling", best(r.ms)},
              {"proxy_ms_rolling_median", median(r.ms)},
              {"proxy_ms_hybrid", best(h.ms)},
              {"proxy_ms_hybrid_median", median(h.ms)},
              {"ratio_hybrid_to_rolling", ratio},
              {"ratio_hybrid_to_rolling_median", median(h.ms) / median(r.ms)},
              {"rhs_per_sim_s_rolling", r.rhs / r.simulated_seconds},
              {"rhs_per_sim_s_hybrid", h.rhs / h.simulated_seconds},
              {"proxy_value_s_rolling", r.mean_time},
              {"proxy_value_s_hybrid", h.mean_time},
              {"trials_leaving_rolling_hybrid", h.left_rolling},
              {"target_met", ratio <= 1.5}};
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "hybrid (20-trial VMC proxy, original, 1 thread, RK4 h=%.3g):\n"
                "  rolling: %8.1f ms (median %.1f), %.0f RHS per simulated s, proxy %.3f s\n"
                "  hybrid:  %8.1f ms (median %.1f), %.0f RHS per simulated s, proxy %.3f s "
                "(%ld of 20 trials left rolling)\n"
                "  ratio %.2fx (median %.2fx; target <= 1.5x)\n",
                rolling.rk4_step, best(r.ms), median(r.ms), r.rhs / r.simulated_seconds,
                r.mean_time, best(h.ms), median(h.ms), h.rhs / h.simulated_seconds, h.mean_time,
                h.left_rolling, ratio, median(h.ms) / median(r.ms));
  rep.text = buf;
  return rep;
}

}  // namespace fizzy::bench
