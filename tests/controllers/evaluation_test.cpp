// Evaluation harness: determinism across thread counts, metrics (the proxy scores built on
// it: tests/optimize/vmc_objective_test.cpp).
#include <catch2/catch.hpp>

#include <cmath>

#include "common/random.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/goal_task.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/hybrid_ball.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;

TEST_CASE("percentile interpolates linearly between order statistics (numpy default)", "[eval]") {
  const std::vector<double> v = {20, 1, 3, 2, 20};
  CHECK(percentile(v, 50) == 3.0);
  CHECK(percentile(v, 0) == 1.0);
  CHECK(percentile(v, 100) == 20.0);
  CHECK(percentile(v, 5) == Approx(1.2));   // numpy.percentile([1,2,3,20,20], 5)
  CHECK(percentile(v, 95) == Approx(20.0));
  CHECK(percentile({1, 2, 3, 4}, 50) == 2.5);
}

TEST_CASE("results depend only on the seed, not on the thread count", "[eval]") {
  const Model model(preset_design("original"));
  const auto trials = random_trials(123, 24);
  auto run = [&](int threads) {
    EvaluationOptions eo;
    eo.threads = threads;
    return run_trials(model, [] { return std::make_unique<VmcController>(); },
                      analytic_simulator(rollout_integrator()), trials, eo);
  };
  const auto one = run(1), three = run(3);
  REQUIRE(one.size() == three.size());
  for (std::size_t i = 0; i < one.size(); ++i) {
    CHECK(one[i].time == three[i].time);  // bitwise
    CHECK(one[i].final_position == three[i].final_position);
    CHECK(one[i].episode_return == three[i].episode_return);
  }
  const EvaluationSummary s = summarize(one);
  CHECK(s.trials == 24);
  CHECK(s.success_rate >= 0.0);
  CHECK(s.p05_time <= s.median_time);
  CHECK(s.median_time <= s.p95_time);
}

TEST_CASE("fixed-goal trials share goals per group", "[eval]") {
  const auto t = fixed_goal_trials(1, 4, 3, 2.0);
  REQUIRE(t.size() == 12);
  CHECK(t[0].target->norm() == Approx(2.0));
  CHECK(*t[0].target == *t[2].target);
  CHECK(*t[0].target != *t[3].target);
  CHECK(t[11].group == 3);
}

TEST_CASE("the rollout integrator stays accurate for a light, stiff motor block", "[eval]") {
  // m_b r^2 = 5e-6 kg m^2: the back-EMF decay rate lambda = (tau_max/w0) / J_eff is ~2000/s,
  // so plain RK4 at the 10 ms rollout step (lambda h ~ 20) would diverge. The step cap
  // lambda h <= rk4_stiffness_limit keeps it on the CVODE BDF reference.
  Design d = preset_design("original");
  d.m_b = 0.05;
  d.r = 0.01;
  const Model model(d);
  const TaskStart start = sample_task_start(model, TaskOptions{}, 3);
  REQUIRE(motor_rate_stiffness(model, start.x0) * rollout_integrator().rk4_step > 10.0);
  IntegratorOptions ref;
  ref.method = IntegrationMethod::kCvodeBdf;
  ref.rtol = 1e-10;
  ref.atol = 1e-12;
  Integrator a(model, rollout_integrator()), b(model, ref);
  a.reset(start.x0);
  b.reset(start.x0);
  Rng rng(5);
  for (int tick = 0; tick < 20; ++tick) {
    const double u = rng.uniform(-1, 1), t1 = 0.1 * (tick + 1);
    a.set_control(u, t1);
    b.set_control(u, t1);
    a.advance(t1);
    b.advance(t1);
  }
  // Measured 4e-4 (mostly phi, rad) after 2 s; uncapped RK4 diverges (inf/NaN).
  constexpr double kCappedRk4Tol = 2e-3;
  CHECK((a.state() - b.state()).lpNorm<Eigen::Infinity>() < kCappedRk4Tol);
}

TEST_CASE("hybrid RK4 at the rollout step follows CVODE on a Painleve-prone body", "[eval][hybrid]") {
  // `optimized` (heavy block, light shell, mu = 1) slides near the Painleve margin and
  // reverses its slip often. Fixed-step RK4 used to step over slip reversals and stages
  // outside the sliding mode's domain (docs/dynamics.md §12.2): the ball chattered in
  // "sliding" ~48 % of the time (CVODE: ~4 %), 19 of 500 trials blew up, and VMC scored
  // 70 % against CVODE's 87 %. Step rejection keeps it near the CVODE answer (measured over
  // these 40 trials: sliding 5.5 % vs 5.0 %, success 85.0 % vs 87.5 %; 12.9 % vs 5.0 %
  // before the RK4 stuck a slip its deceleration stops within a step).
  const Model model(preset_design("optimized"));
  IntegratorOptions rk4 = rollout_integrator();
  rk4.contact = ContactModel::kHybrid;
  IntegratorOptions adams = rk4;
  adams.method = IntegrationMethod::kCvodeAdams;
  adams.rtol = 1e-6;
  adams.atol = 1e-8;
  const auto trials = random_trials(0, 40);
  EvaluationOptions eo;
  eo.threads = 2;
  const auto vmc = [] { return std::make_unique<VmcController>(VmcOptions{}); };
  const auto a = run_trials(model, vmc, analytic_simulator(rk4), trials, eo);
  const auto b = run_trials(model, vmc, analytic_simulator(adams), trials, eo);
  // Every trial ends finite. Trial 6 went to NaN at t = 18.2 s: a step that met the
  // Painleve margin was accepted because its end showed a lift-off (at N = -6e12), and the
  // event was located on that step's interpolant, at a slip speed of 1e11 m/s. It reaches
  // the target now, as under CVODE (docs/dynamics.md §12.2).
  for (const TrialResult& r : a) CHECK(r.final_position.allFinite());
  CHECK(a[6].success);
  CHECK(b[6].success);
  const EvaluationSummary sa = summarize(a), sb = summarize(b);
  CHECK(std::abs(sa.sliding_share - sb.sliding_share) < test::kHybridModeShareAbs);
  CHECK(std::abs(sa.success_rate - sb.success_rate) < test::kHybridSuccessAbs);
}

TEST_CASE("hybrid RK4 with the ideal torque source: VMC trials end finite and balanced at a bounded cost",
          "[eval][hybrid]") {
  // The ideal-source cell of `fizzy validate sensitivity` (tau_max 0.2 N m, its seed 2024):
  // the ball flies ~90 % of the time with the block at up to ~1000 rad/s. At the rollout
  // step without a bound on Omega h, 7 of these 10 trials went non-finite (the balance B =
  // E + W_lost - W_motor grew from 0.4 J to 40-130 J in the others) and the 10 cost 3.66
  // million right-hand sides, 3.32 million of them stepping NaN states (docs/dynamics.md §12.2
  // "The ideal torque source"). Measured now: all finite, |B - B(0)| <= 0.31 % of the work
  // done, 408,000 right-hand sides.
  Design d = preset_design("original");
  d.tau_max = 0.2;
  d.no_load_speed.reset();
  const Model model(d);
  HybridOptions ho;
  ho.integrator = rollout_integrator();
  const TaskOptions to;
  long rhs = 0;
  for (const TrialSpec& spec : random_trials(2024, 10)) {
    auto sim = std::make_unique<HybridIntegrator>(model, ho);
    HybridIntegrator& h = *sim;
    GoalTask task(model, to, std::move(sim));
    VmcController vmc;
    const TaskStart start = sample_task_start(model, to, spec.seed);
    task.reset(start.x0, start.target);
    const double B0 = h.model_energy();
    for (bool done = false; !done;) done = task.step(vmc.command(task)).done;
    const HybridVector& x = h.hybrid_state();
    INFO("trial seed " << spec.seed);
    REQUIRE(x.allFinite());
    const double B = h.model_energy() + x[kWorkLost] - x[kWorkMotor];
    CHECK(std::abs(B - B0) <= test::kHybridIdealSourceBalance * (std::abs(x[kWorkMotor]) + x[kWorkLost]));
    rhs += h.rhs_evaluations();
  }
  CHECK(rhs < 10 * 100000);
}
