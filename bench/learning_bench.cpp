#include "bench/learning_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <sstream>
#include <thread>
#include <vector>

#include "common/run_clock.hpp"
#include "dynamics/design.hpp"
#include "dynamics/model.hpp"
#include "learning/network.hpp"
#include "learning/ppo.hpp"
#include "learning/sac.hpp"
#include "learning/thread_pool.hpp"
#include "learning/train.hpp"
#include "learning/vec_env.hpp"

namespace fizzy::bench {

namespace {

using namespace fizzy::learning;

// Best of `repeats` timings of one forward + backward pass (batch 256, the paper's
// network with SAC's action input) in the given precision, microseconds.
double pass_us(Precision p, int repeats, std::uint64_t seed) {
  Network net(NetworkSpec::TwoBranch(12, 2, 1, 1));
  Rng rng(seed);
  net.init_uniform_fan_in(rng);
  Matrix x(13, 256), g(1, 256);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = rng.normal();
  for (Eigen::Index i = 0; i < g.size(); ++i) g.data()[i] = rng.normal();
  NetworkWorkspace ws(p);
  Vector grad = Vector::Zero(net.num_params());
  double best = 1e300;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = Clock::now();
    for (int k = 0; k < 20; ++k) {
      net.forward(x, ws);
      net.backward(g, ws, &grad, nullptr);
    }
    best = std::min(best, seconds_since(t0) / 20.0 * 1e6);
  }
  return best;
}

struct TrainSpeed {
  std::int64_t steps = 0;
  double wall = 0, rollout_seconds = 0, update_seconds = 0;
  double steps_per_s() const { return static_cast<double>(steps) / wall; }
  double rollout_steps_per_s() const { return static_cast<double>(steps) / rollout_seconds; }
};

template <class Trainer, class Options>
TrainSpeed train_speed(const Options& options, const Model& model, int threads, int iterations,
                       int warmup, std::uint64_t seed) {
  // The rolling model, as docs/learning.md's and docs/performance.md's steps/s were measured.
  const EnvFactory factory = make_env_factory("fizzy", &model, ContactModel::kRolling);
  std::vector<std::unique_ptr<Env>> envs;
  for (int i = 0; i < 16; ++i) envs.push_back(factory());
  ThreadPool pool(threads);
  VecEnv venv(std::move(envs), seed, pool);
  Trainer trainer(options, venv, seed);
  for (int i = 0; i < warmup; ++i) trainer.iterate();  // SAC: fill learning_starts
  const TrainerTimes before = trainer.times();
  const std::int64_t steps0 = trainer.steps();
  const auto t0 = Clock::now();
  for (int i = 0; i < iterations; ++i) trainer.iterate();
  TrainSpeed s;
  s.wall = seconds_since(t0);
  s.steps = trainer.steps() - steps0;
  s.rollout_seconds = trainer.times().rollout_seconds - before.rollout_seconds;
  s.update_seconds = trainer.times().update_seconds - before.update_seconds;
  return s;
}

nlohmann::json speed_json(const TrainSpeed& s) {
  return {{"steps", s.steps},
          {"wall_s", s.wall},
          {"steps_per_s", s.steps_per_s()},
          {"rollout_steps_per_s", s.rollout_steps_per_s()},
          {"update_fraction", s.update_seconds / s.wall},
          {"minutes_for_5M_steps", 5e6 / s.steps_per_s() / 60.0}};
}

}  // namespace

BenchReport learning_section(const BenchConfig& config) {
  const int repeats = std::max(1, config.repeats);
  const double us64 = pass_us(Precision::kFloat64, repeats, config.seed);
  const double us32 = pass_us(Precision::kFloat32, repeats, config.seed);
  const Model model(preset_design("original"));
  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // PPO: 4 iterations of 256 x 16 steps after one warm-up iteration.
  const TrainSpeed ppo = train_speed<PpoTrainer>(PpoOptions{}, model, threads, 4, 1, config.seed);
  // SAC: 500 vector steps (1000 updates) after learning_starts (100 steps = 7 vector steps).
  SacOptions so;
  const int sac_warmup = so.learning_starts / 16 + 1;
  const TrainSpeed sac = train_speed<SacTrainer>(so, model, threads, 500, sac_warmup, config.seed);

  BenchReport rep;
  rep.json = {{"threads", threads},
              {"pass_batch256_us", {{"float64", us64}, {"float32", us32}, {"ratio", us64 / us32}}},
              {"ppo", speed_json(ppo)},
              {"sac", speed_json(sac)},
              {"paper_ppo_minutes_for_5M_steps", {5.0, 30.0}}};
  std::ostringstream t;
  char line[256];
  t << "learning (fizzy, original, 16 envs, paper networks, " << threads << " threads)\n";
  std::snprintf(line, sizeof line,
                "  network pass (forward + backward, batch 256): float64 %.0f us, float32 %.0f us "
                "(%.1fx)\n",
                us64, us32, us64 / us32);
  t << line;
  for (const auto& [name, s] : {std::pair{"PPO", ppo}, std::pair{"SAC", sac}}) {
    std::snprintf(line, sizeof line,
                  "  %s: %8.0f steps/s training, %8.0f steps/s rollout, updates %.0f%% of wall; "
                  "5M steps in %.1f min (paper PPO: 5-30 min)\n",
                  name, s.steps_per_s(), s.rollout_steps_per_s(), 100.0 * s.update_seconds / s.wall,
                  5e6 / s.steps_per_s() / 60.0);
    t << line;
  }
  rep.text = t.str();
  return rep;
}

}  // namespace fizzy::bench
