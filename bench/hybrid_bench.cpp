#include "bench/hybrid_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <sstream>
#include <vector>

#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/hybrid_ball.hpp"
#include "dynamics/lanes.hpp"

namespace fizzy::bench {

namespace {

using Clock = std::chrono::steady_clock;

struct Run {
  std::vector<double> ms;
  std::vector<double> cpu;       // process CPU time per run, ms (less stretched by the load)
  double mean_time = 0;          // the proxy value, s
  double simulated_seconds = 0;  // sum of the trials' times
  long rhs = 0;                  // right-hand sides over the 20 trials
  long left_rolling = 0;         // trials that slid or flew (hybrid)
};

// Forwards to an analytic simulator and adds its RHS count to `total` when destroyed
// (the tasks of run_trials own their simulators). Used for the counting run only.
class Counted final : public BallSimulator {
 public:
  Counted(std::unique_ptr<BallSimulator> s, long* total) : s_(std::move(s)), total_(total) {}
  ~Counted() override { *total_ += s_->rhs_evaluations(); }
  void reset(const StateVector& x, double t) override { s_->reset(x, t); }
  void set_control(double u, double t_hold) override { s_->set_control(u, t_hold); }
  bool advance(double t, const StopFunction* stop) override { return s_->advance(t, stop); }
  const StateVector& state() const override { return s_->state(); }
  double time() const override { return s_->time(); }
  double control() const override { return s_->control(); }
  const ContactEvents& contact_events() const override { return s_->contact_events(); }
  const Model& model() const override { return s_->model(); }

 private:
  std::unique_ptr<BallSimulator> s_;
  long* total_;
};

// One proxy evaluation: 20 trials, one thread, `lanes` trials in flight (timed); with
// `count`, the RHS count instead (the counting wrapper is not lane-capable: one lane).
void run_once(const Model& model, const IntegratorOptions& io, const std::vector<TrialSpec>& trials,
              Run& run, bool count, int lanes = kLaneWidth) {
  const SimulatorFactory base = analytic_simulator(io);
  long rhs = 0;
  const SimulatorFactory counted = [&](const Model& m) -> std::unique_ptr<BallSimulator> {
    return std::make_unique<Counted>(base(m), &rhs);
  };
  EvaluationOptions eo;
  eo.threads = 1;
  eo.lanes = lanes;
  const double c0 = cpu_time_ms();
  const auto t0 = Clock::now();
  const auto res = run_trials(model, [] { return std::make_unique<VmcController>(); },
                              count ? counted : base, trials, eo);
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  if (count) {
    run.rhs = rhs;
    return;
  }
  run.ms.push_back(ms);
  run.cpu.push_back(cpu_time_ms() - c0);
  double sum = 0;
  long left = 0;
  for (const auto& r : res) {
    sum += r.time;
    left += r.lift_off || r.friction_exceeded;
  }
  run.simulated_seconds = sum;
  run.mean_time = sum / static_cast<double>(res.size());
  run.left_rolling = left;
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
  rolling.contact = ContactModel::kRolling;  // both explicit: the task's default is hybrid
  hybrid.contact = ContactModel::kHybrid;
  // The rolling and hybrid proxies as the search runs them (SIMD lanes), and the hybrid one
  // on one lane (the path it took before it ran in lanes), interleaved so that a load
  // change hits all three.
  Run r, h, h1;
  for (int i = 0; i < std::max(1, config.repeats); ++i) {
    run_once(model, rolling, trials, r, false);
    run_once(model, hybrid, trials, h, false);
    run_once(model, hybrid, trials, h1, false, 1);
  }
  run_once(model, rolling, trials, r, true);
  run_once(model, hybrid, trials, h, true);
  h1.rhs = h.rhs;
  const double ratio = best(h.ms) / best(r.ms);
  // Per repeat, the ratio of the same repeat's runs (same load), then their median; on CPU
  // time, which the load stretches much less than wall time.
  std::vector<double> per_repeat, per_repeat1;
  for (std::size_t i = 0; i < r.cpu.size(); ++i) {
    per_repeat.push_back(h.cpu[i] / r.cpu[i]);
    per_repeat1.push_back(h1.cpu[i] / r.cpu[i]);
  }
  BenchReport rep;
  rep.json = {{"design", "original"},
              {"trials", 20},
              {"threads", 1},
              {"lanes", kLaneWidth},
              {"lane_kernel", lane_kernel()},
              {"rk4_step", rolling.rk4_step},
              {"proxy_ms_rolling", best(r.ms)},
              {"proxy_ms_rolling_median", median(r.ms)},
              {"proxy_ms_hybrid", best(h.ms)},
              {"proxy_ms_hybrid_median", median(h.ms)},
              {"proxy_ms_hybrid_one_lane", best(h1.ms)},
              {"proxy_ms_hybrid_one_lane_median", median(h1.ms)},
              {"cpu_ms_rolling", best(r.cpu)},
              {"cpu_ms_hybrid", best(h.cpu)},
              {"cpu_ms_hybrid_one_lane", best(h1.cpu)},
              {"ratio_hybrid_to_rolling", ratio},
              {"ratio_hybrid_to_rolling_median", median(h.ms) / median(r.ms)},
              {"ratio_hybrid_to_rolling_cpu_per_repeat_median", median(per_repeat)},
              {"ratio_hybrid_one_lane_to_rolling_cpu_per_repeat_median", median(per_repeat1)},
              {"rhs_per_sim_s_rolling", r.rhs / r.simulated_seconds},
              {"rhs_per_sim_s_hybrid", h.rhs / h.simulated_seconds},
              {"proxy_value_s_rolling", r.mean_time},
              {"proxy_value_s_hybrid", h.mean_time},
              {"proxy_value_s_hybrid_one_lane", h1.mean_time},
              {"trials_leaving_rolling_hybrid", h.left_rolling},
              {"target_met", median(per_repeat) <= 1.5}};
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "hybrid (20-trial VMC proxy, original, 1 thread, RK4 h=%.3g, %d lanes, %s kernel):\n"
                "  rolling:          %7.1f ms (median %.1f), CPU %.1f ms, %.0f RHS per simulated s, "
                "proxy %.3f s\n"
                "  hybrid:           %7.1f ms (median %.1f), CPU %.1f ms, %.0f RHS per simulated s, "
                "proxy %.3f s (%ld of 20 trials left rolling)\n"
                "  hybrid, one lane: %7.1f ms (median %.1f), CPU %.1f ms, proxy %.3f s\n"
                "  ratio hybrid/rolling: CPU %.2fx (median over repeats; target <= 1.5x), wall %.2fx "
                "(best); one-lane hybrid/rolling CPU %.2fx\n",
                rolling.rk4_step, kLaneWidth, lane_kernel(), best(r.ms), median(r.ms), best(r.cpu),
                r.rhs / r.simulated_seconds, r.mean_time, best(h.ms), median(h.ms), best(h.cpu),
                h.rhs / h.simulated_seconds, h.mean_time, h.left_rolling, best(h1.ms),
                median(h1.ms), best(h1.cpu), h1.mean_time, median(per_repeat), ratio,
                median(per_repeat1));
  rep.text = buf;
  return rep;
}

}  // namespace fizzy::bench
