// Evaluation harness: determinism across thread counts, metrics, proxy scores.
#include <catch2/catch.hpp>

#include "controllers/evaluation.hpp"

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

TEST_CASE("proxy scores: deterministic, common trial set, non-physical designs score 20", "[eval]") {
  ProxyOptions po;
  po.n_trials = 6;
  Design bad = preset_design("original");
  bad.b = 0.09;  // block leaves the shell
  const std::vector<Design> designs = {preset_design("original"), preset_design("optimized"), bad};
  const auto s1 = vmc_proxy_scores(designs, 77, po, 1);
  const auto s2 = vmc_proxy_scores(designs, 77, po, 2);
  CHECK(s1 == s2);
  CHECK(s1[2] == po.task.time_limit);
  // Same trial set as the harness with the same seed gives the same mean time.
  EvaluationOptions eo;
  const auto res = run_trials(Model(designs[1]), [] { return std::make_unique<VmcController>(); },
                              analytic_simulator(po.integrator), random_trials(77, 6), eo);
  CHECK(summarize(res).mean_time == Approx(s1[1]).epsilon(1e-12));
}
