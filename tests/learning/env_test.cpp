#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "controllers/evaluation.hpp"
#include "dynamics/design.hpp"
#include "learning/fizzy_env.hpp"
#include "learning/pendulum.hpp"
#include "learning/vec_env.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;
using namespace fizzy::learning;

// Expected numbers computed with Gymnasium's formulas in Python (float64).
TEST_CASE("Pendulum-v1 step matches Gymnasium", "[learning][pendulum]") {
  PendulumEnv env;
  Eigen::VectorXd obs(3), u(1);
  env.set_state(0.5, 0.3);
  u << 1.0;
  const EnvStepInfo info = env.step(u, obs);
  CHECK(info.reward == Approx(-0.26).margin(test::kAlgebraAbs));
  CHECK(env.theta_dot() == Approx(0.8095691539531522).margin(test::kAlgebraAbs));
  CHECK(env.theta() == Approx(0.5404784576976576).margin(test::kAlgebraAbs));
  CHECK(obs[0] == Approx(0.8574625908762682).margin(test::kAlgebraAbs));
  CHECK(obs[1] == Approx(0.5145463101099429).margin(test::kAlgebraAbs));
  CHECK_FALSE(info.terminated);
  CHECK_FALSE(info.truncated);
  // Torque clipped to 2, speed clipped to 8, angle wrapped in the cost.
  env.set_state(3.0, 7.9);
  u << 5.0;
  const EnvStepInfo fast = env.step(u, obs);
  CHECK(fast.reward == Approx(-15.245).margin(test::kAlgebraAbs));
  CHECK(env.theta_dot() == 8.0);
  CHECK(env.theta() == Approx(3.4).margin(test::kAlgebraAbs));
}

TEST_CASE("Pendulum angle wrap and 200-step truncation", "[learning][pendulum]") {
  CHECK(angle_normalize(3.5) == Approx(-2.7831853071795862).margin(test::kAlgebraAbs));
  CHECK(angle_normalize(-3.5) == Approx(2.7831853071795862).margin(test::kAlgebraAbs));
  CHECK(angle_normalize(10.0) == Approx(-2.5663706143591725).margin(test::kAlgebraAbs));
  PendulumEnv env;
  Eigen::VectorXd obs(3), u = Eigen::VectorXd::Zero(1);
  env.reset(42, obs);
  CHECK(std::abs(env.theta()) <= std::numbers::pi);
  CHECK(std::abs(env.theta_dot()) <= 1.0);
  CHECK(obs[0] == Approx(std::cos(env.theta())));
  int steps = 0;
  for (;;) {
    ++steps;
    const EnvStepInfo info = env.step(u, obs);
    CHECK_FALSE(info.terminated);
    if (info.truncated) break;
  }
  CHECK(steps == 200);
}

TEST_CASE("VecEnv auto-reset keeps the final observation and is thread-count independent",
          "[learning][vecenv]") {
  auto run = [](int threads) {
    ThreadPool pool(threads);
    std::vector<std::unique_ptr<Env>> envs;
    for (int i = 0; i < 5; ++i) envs.push_back(std::make_unique<PendulumEnv>());
    VecEnv v(std::move(envs), 9, pool);
    v.reset();
    Eigen::MatrixXd a = Eigen::MatrixXd::Constant(1, 5, 0.7);
    Eigen::MatrixXd finals;
    for (int t = 0; t < 200; ++t) v.step(a);
    for (int i = 0; i < 5; ++i) {
      CHECK(v.dones()[i]);
      CHECK(v.truncated()[i]);
    }
    REQUIRE(v.finished().size() == 5);
    CHECK(v.finished()[0].length == 200);
    Eigen::MatrixXd both(3, 10);
    both << v.obs(), v.final_obs();
    return both;
  };
  const Eigen::MatrixXd one = run(1), three = run(3);
  CHECK((one - three).norm() == 0.0);
  CHECK((one.leftCols(5) - one.rightCols(5)).norm() > 0.0);  // reset really happened
}

TEST_CASE("Fizzy env adapter reproduces the goal task", "[learning][fizzy]") {
  const Model model(preset_design("original"));
  FizzyEnv env(model);
  GoalTask task(model, TaskOptions{}, analytic_simulator(rollout_integrator())(model));
  Eigen::VectorXd obs(kObsDim), u(1);
  env.reset(17, obs);
  const Observation o = task.reset(17);
  CHECK((obs - o).norm() == 0.0);
  for (int k = 0; k < 5; ++k) {
    u << 0.8;
    const EnvStepInfo info = env.step(u, obs);
    const StepResult r = task.step(0.8);
    CHECK(info.reward == r.reward);
    CHECK((obs - r.obs).norm() == 0.0);
  }
  CHECK((env.action_low()[0] == -1.0 && env.action_high()[0] == 1.0));
}

TEST_CASE("Fizzy VecEnv in SIMD lanes equals one env at a time, per-lane designs allowed",
          "[learning][fizzy][lanes]") {
  // Two designs alternating over the envs (design-conditioned training), 7 envs: one full
  // pack and a partial one.
  const Model original(preset_design("original")), optimized(preset_design("optimized"));
  auto run = [&](bool lanes, int threads) {
    ThreadPool pool(threads);
    std::vector<std::unique_ptr<Env>> envs;
    for (int i = 0; i < 7; ++i) envs.push_back(std::make_unique<FizzyEnv>(i % 2 ? optimized : original));
    VecEnv v(std::move(envs), 4, pool);
    v.set_lanes(lanes);
    REQUIRE(v.lanes() == lanes);
    v.reset();
    Rng rng(8);
    Eigen::MatrixXd a(1, 7);
    Eigen::MatrixXd trace(kObsDim + 1, 7 * 250);
    for (int t = 0; t < 250; ++t) {  // past the 200-tick limit: auto-resets included
      for (int i = 0; i < 7; ++i) a(0, i) = rng.uniform(-1.2, 1.2);
      v.step(a);
      trace.block(0, 7 * t, kObsDim, 7) = v.obs();
      trace.block(kObsDim, 7 * t, 1, 7) = v.rewards().transpose();
    }
    return trace;
  };
  const Eigen::MatrixXd one_by_one = run(false, 1);
  CHECK((run(true, 1) - one_by_one).cwiseAbs().maxCoeff() == 0.0);
  CHECK((run(true, 2) - one_by_one).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("A diverging Fizzy VecEnv stops with a named error instead of returning NaN",
          "[learning][fizzy][reliability]") {
  // An ideal torque source (no no_load_speed) held at full torque spins the block without
  // bound, and the rolling model's RK4 rollout blows up within a few simulated seconds (issue
  // 13: training on it used to write a NaN policy). Both stepping paths must refuse the NaN.
  // (The hybrid RK4 bounds its step by the rotation rate and follows it: docs/dynamics.md
  // §12.2 "The ideal torque source".)
  Design ideal = preset_design("original");
  ideal.no_load_speed.reset();
  const Model model(ideal);
  for (bool lanes : {true, false}) {
    ThreadPool pool(1);
    std::vector<std::unique_ptr<Env>> envs;
    for (int i = 0; i < 4; ++i) envs.push_back(std::make_unique<FizzyEnv>(model, TaskOptions{}, ContactModel::kRolling));
    VecEnv v(std::move(envs), 3, pool);
    v.set_lanes(lanes);
    v.reset();
    const Eigen::MatrixXd full = Eigen::MatrixXd::Ones(1, 4);
    std::string error;
    int steps = 0;
    try {
      for (; steps < 200; ++steps) {
        v.step(full);
        REQUIRE(v.obs().allFinite());
        REQUIRE(v.rewards().allFinite());
      }
    } catch (const std::runtime_error& e) {
      error = e.what();
    }
    INFO("lanes " << lanes << ", " << steps << " steps");
    CHECK(error.find("diverged") != std::string::npos);
    CHECK(error.find("no_load_speed") != std::string::npos);
  }
}
