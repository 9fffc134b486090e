#include "bench/lanes_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <sstream>
#include <vector>

#include "common/random.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/lanes.hpp"
#include "learning/fizzy_env.hpp"
#include "learning/thread_pool.hpp"
#include "learning/vec_env.hpp"
#include "optimize/vmc_objective.hpp"

namespace fizzy::bench {

namespace {
using Clock = std::chrono::steady_clock;

// Best and median wall time of `repeats` runs, ms, and the best process CPU time.
struct Timing {
  double first = 0, second = 0, cpu = 0;  // best wall, median wall, best CPU
};
template <class F>
Timing best_median_ms(int repeats, F&& f) {
  std::vector<double> ms, cpu;
  for (int r = 0; r < std::max(1, repeats); ++r) {
    const auto t0 = Clock::now();
    const double c0 = cpu_time_ms();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    cpu.push_back(cpu_time_ms() - c0);
  }
  std::sort(ms.begin(), ms.end());
  return {ms.front(), ms[ms.size() / 2], *std::min_element(cpu.begin(), cpu.end())};
}

// ns per state of the right-hand side, one lane vs kLaneWidth lanes, on random states.
std::pair<double, double> rhs_ns(const Model& m, int repeats, std::uint64_t seed) {
  Rng rng(seed);
  constexpr int kStates = 4000;
  std::vector<StateVector> xs(kStates), xd(kStates);
  std::vector<double> u(kStates);
  for (int i = 0; i < kStates; ++i) {
    BallState s;
    s.q_WB = Eigen::Quaterniond(rng.normal(), rng.normal(), rng.normal(), rng.normal()).normalized();
    s.phi = rng.uniform(0.0, 6.28);
    s.w_WB_W = Vec3(rng.normal(), rng.normal(), rng.normal()) * 2.0;
    s.phidot = 5.0 * rng.normal();
    xs[i] = to_vector(s);
    u[i] = rng.uniform(-1.0, 1.0);
  }
  const auto one = best_median_ms(repeats * 4, [&] {
    for (int i = 0; i < kStates; ++i) state_derivative(m, xs[i], u[i], xd[i]);
  });
  const auto lanes = best_median_ms(repeats * 4, [&] {
    const Model* mp[kLaneWidth] = {&m, &m, &m, &m};
    ContactForce* cf[kLaneWidth] = {nullptr, nullptr, nullptr, nullptr};
    for (int i = 0; i < kStates; i += kLaneWidth) {
      const StateVector* xp[kLaneWidth] = {&xs[i], &xs[i + 1], &xs[i + 2], &xs[i + 3]};
      StateVector* dp[kLaneWidth] = {&xd[i], &xd[i + 1], &xd[i + 2], &xd[i + 3]};
      state_derivative_lanes(kLaneWidth, mp, xp, &u[i], dp, cf);
    }
  });
  return {one.first * 1e6 / kStates, lanes.first * 1e6 / kStates};
}

Timing proxy_ms(const Design& d, int trials, int lanes, int threads, int repeats,
                std::uint64_t seed) {
  optimize::ProxyOptions po;
  po.n_trials = trials;
  po.lanes = lanes;
  po.integrator.contact = ContactModel::kRolling;  // this section's model (below); it followed the task's default
  const std::vector<Model> models = {Model(d)};
  return best_median_ms(repeats, [&] { optimize::vmc_proxy_scores(models, seed, po, threads); });
}

// The design search's use of the proxy: `fizzy optimize` (CMA-ES) scores a whole generation
// in one vmc_proxy_scores call (optimize::score_batch; one call per MPI rank with its
// slice), so the lanes are refilled with the next (design, trial) pair of any design and
// only the call's last few trials run with lanes idle. Here a population of n copies of
// `d` (its per-design cost, without the tail a one-design call has); times per call.
Timing proxy_population_ms(const Design& d, int n_designs, int trials, int threads, int repeats,
                           std::uint64_t seed) {
  optimize::ProxyOptions po;
  po.n_trials = trials;
  po.integrator.contact = ContactModel::kRolling;
  const std::vector<Model> models(static_cast<std::size_t>(n_designs), Model(d));
  return best_median_ms(repeats, [&] { optimize::vmc_proxy_scores(models, seed, po, threads); });
}

// The sections here time the reduced rolling model's SIMD lanes (docs/performance.md), as
// before the task's default became hybrid (`fizzy bench --only hybrid` times that one).
IntegratorOptions rolling() {
  IntegratorOptions o = rollout_integrator();
  o.contact = ContactModel::kRolling;
  return o;
}

Timing evaluate_ms(const Model& m, int trials, int lanes, int threads, int repeats,
                   std::uint64_t seed) {
  EvaluationOptions eo;
  eo.lanes = lanes;
  eo.threads = threads;
  const auto specs = random_trials(seed, trials);
  return best_median_ms(repeats, [&] {
           run_trials(m, [] { return std::make_unique<VmcController>(); }, analytic_simulator(rolling()), specs, eo);
         });
}

// Environment steps per second of a 16-env Fizzy VecEnv under random actions.
double env_steps_per_s(const Model& m, bool lanes, int threads, int repeats, std::uint64_t seed) {
  learning::ThreadPool pool(threads);
  std::vector<std::unique_ptr<learning::Env>> envs;
  for (int i = 0; i < 16; ++i) envs.push_back(std::make_unique<learning::FizzyEnv>(m, TaskOptions{}, ContactModel::kRolling));
  learning::VecEnv v(std::move(envs), seed, pool);
  v.set_lanes(lanes);
  v.reset();
  Rng rng(seed);
  constexpr int kTicks = 400;
  Eigen::MatrixXd a(1, 16);
  const double ms = best_median_ms(repeats, [&] {
                      for (int t = 0; t < kTicks; ++t) {
                        for (int i = 0; i < 16; ++i) a(0, i) = rng.uniform(-1.0, 1.0);
                        v.step(a);
                      }
                    }).first;
  return 16.0 * kTicks / (ms * 1e-3);
}
}  // namespace

BenchReport lanes_section(const BenchConfig& config) {
  const int reps = std::max(3, config.repeats);
  const Design original = preset_design("original");
  const Model model(original);
  BenchReport rep;
  std::ostringstream t;
  char buf[256];
  t << "lanes (kernel " << lane_kernel() << ", width " << kLaneWidth << ", original)\n";
  const auto [rhs1, rhsW] = rhs_ns(model, reps, config.seed);
  std::snprintf(buf, sizeof buf, "  right-hand side: %.1f ns/state one lane, %.1f ns/state in lanes (%.2fx)\n",
                rhs1, rhsW, rhs1 / rhsW);
  t << buf;
  nlohmann::json proxy = nlohmann::json::array();
  for (int threads : {1, 2}) {
    const Timing t1 = proxy_ms(original, 20, 1, threads, reps, config.seed);
    const Timing tW = proxy_ms(original, 20, kLaneWidth, threads, reps, config.seed);
    const double one = t1.first, lanes = tW.first;
    proxy.push_back({{"threads", threads}, {"ms_one_lane", one}, {"ms_lanes", lanes},
                     {"cpu_ms_one_lane", t1.cpu}, {"cpu_ms_lanes", tW.cpu}});
    std::snprintf(buf, sizeof buf, "  20-trial VMC proxy, %d thread(s): %.2f ms one lane, %.2f ms in lanes (%.2fx); CPU %.2f / %.2f ms\n",
                  threads, one, lanes, one / lanes, t1.cpu, tW.cpu);
    t << buf;
  }
  // One thread (the per-design target is on one core), a generation of kPopulation designs.
  constexpr int kPopulation = 16;
  const Timing tp = proxy_population_ms(original, kPopulation, 20, 1, reps, config.seed);
  const nlohmann::json population = {{"designs", kPopulation}, {"threads", 1},
                                     {"ms_per_design", tp.first / kPopulation},
                                     {"cpu_ms_per_design", tp.cpu / kPopulation}};
  std::snprintf(buf, sizeof buf,
                "  20-trial VMC proxy, population of %d designs, 1 thread(s), per design: %.2f ms in lanes; CPU %.2f ms\n",
                kPopulation, tp.first / kPopulation, tp.cpu / kPopulation);
  t << buf;
  nlohmann::json scaling = nlohmann::json::array();
  for (int trials : {20, 100, 500}) {
    for (int threads : {1, 2}) {
      const int r = trials >= 500 ? 1 : reps;
      const Timing t1 = evaluate_ms(model, trials, 1, threads, r, config.seed);
      const Timing tW = evaluate_ms(model, trials, kLaneWidth, threads, r, config.seed);
      const double one = t1.first, lanes = tW.first;
      scaling.push_back({{"trials", trials}, {"threads", threads}, {"ms_one_lane", one}, {"ms_lanes", lanes},
                         {"cpu_ms_one_lane", t1.cpu}, {"cpu_ms_lanes", tW.cpu}});
      std::snprintf(buf, sizeof buf, "  evaluate %3d trials, %d thread(s): %8.1f ms one lane, %8.1f ms in lanes (%.2fx)\n",
                    trials, threads, one, lanes, one / lanes);
      t << buf;
    }
  }
  nlohmann::json env = nlohmann::json::array();
  for (int threads : {1, 2}) {
    const double one = env_steps_per_s(model, false, threads, reps, config.seed);
    const double lanes = env_steps_per_s(model, true, threads, reps, config.seed);
    env.push_back({{"threads", threads}, {"steps_per_s_one_lane", one}, {"steps_per_s_lanes", lanes}});
    std::snprintf(buf, sizeof buf, "  VecEnv, 16 envs, %d thread(s): %8.0f steps/s one lane, %8.0f in lanes (%.2fx)\n",
                  threads, one, lanes, lanes / one);
    t << buf;
  }
  rep.json = {{"kernel", lane_kernel()}, {"width", kLaneWidth}, {"design", "original"},
              {"rhs_ns_one_lane", rhs1}, {"rhs_ns_lanes", rhsW}, {"proxy_20_trials", proxy},
              {"proxy_20_trials_population", population},
              {"evaluate", scaling}, {"vec_env_16", env}};
  rep.text = t.str();
  return rep;
}

}  // namespace fizzy::bench
