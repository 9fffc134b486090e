// The design-search objective (optimize/vmc_objective.hpp): deterministic for any thread
// count, the harness's mean time on the same trial set, non-physical designs scored the time
// limit without simulating, and the checkpoint record read back to the same options.
#include "optimize/vmc_objective.hpp"

#include <catch2/catch.hpp>

#include "common/error.hpp"
#include "common/random.hpp"
#include "dynamics/lanes.hpp"

namespace fizzy::optimize {
namespace {

// Mean of n = 6 trial times, each a whole number of 10 ms ticks below 20 s.
constexpr double kSameMeanRel = 1e-12;

TEST_CASE("proxy scores: deterministic, common trial set, non-physical designs score 20", "[eval]") {
  ProxyOptions po;
  po.n_trials = 6;
  Design bad = preset_design("original");
  bad.b = 0.09;  // block leaves the shell
  const std::vector<Design> designs = {preset_design("original"), preset_design("optimized"), bad};
  const auto s1 = vmc_proxy_design_scores(designs, 77, po, 1);
  const auto s2 = vmc_proxy_design_scores(designs, 77, po, 2);
  CHECK(s1 == s2);
  CHECK(s1[2] == po.task.time_limit);
  // The models of the physical designs score exactly as the design list does.
  const auto by_model = vmc_proxy_scores({Model(designs[0]), Model(designs[1])}, 77, po, 2);
  REQUIRE(by_model.size() == 2);
  CHECK(by_model[0] == s1[0]);
  CHECK(by_model[1] == s1[1]);
  // ... and as the batch objective of the search.
  CHECK(vmc_proxy_objective(po, 1)({Model(designs[1]), Model(designs[0])}, 77) ==
        std::vector<double>{s1[1], s1[0]});
  // Same trial set as the harness with the same seed gives the same mean time.
  EvaluationOptions eo;
  const auto res = run_trials(Model(designs[1]), [] { return std::make_unique<VmcController>(); },
                              analytic_simulator(po.integrator), random_trials(77, 6), eo);
  CHECK(summarize(res).mean_time == Approx(s1[1]).epsilon(kSameMeanRel));
}

TEST_CASE("proxy scores under --contact hybrid: the harness's hybrid mean time", "[eval][hybrid]") {
  ProxyOptions po;
  po.n_trials = 4;
  po.integrator.contact = ContactModel::kHybrid;
  const Model model(preset_design("original"));
  const double hybrid = vmc_proxy_scores({model}, 77, po, 2).at(0);
  EvaluationOptions eo;
  const auto res = run_trials(model, [] { return std::make_unique<VmcController>(); },
                              analytic_simulator(po.integrator), random_trials(77, 4), eo);
  CHECK(summarize(res).mean_time == Approx(hybrid).epsilon(kSameMeanRel));
  // The harness ran the hybrid model: VMC on `original` leaves rolling in these trials.
  long left = 0;
  for (const auto& r : res) left += r.lift_off || r.friction_exceeded;
  CHECK(left > 0);
  CHECK(summarize(res).has_modes);
}

TEST_CASE("proxy scores: invalid options are refused even with no design to score", "[eval]") {
  ProxyOptions po;
  po.n_trials = 0;
  CHECK_THROWS_WITH(vmc_proxy_scores({}, 1, po, 1), "proxy options: n_trials must be > 0");
  Design bad = preset_design("original");
  bad.m_s = -1.0;
  CHECK_THROWS_AS(vmc_proxy_design_scores({bad}, 1, po, 1), InputError);
}

TEST_CASE("the objective's checkpoint record reads back to the same options", "[eval]") {
  ProxyOptions po;
  po.n_trials = 7;
  po.task.time_limit = 12.5;
  po.vmc.K = 3.0;
  po.vmc.stiffen = !po.vmc.stiffen;
  po.integrator.rk4_step = 0.005;
  CHECK(po.integrator.contact == ContactModel::kHybrid);  // the task's default
  po.integrator.contact = ContactModel::kRolling;
  const nlohmann::json info = vmc_objective_info(po);
  const ProxyOptions back = proxy_options_from_info(info);
  CHECK(vmc_objective_info(back) == info);
  CHECK_FALSE(info.contains("contact"));  // a rolling record is as before the option...
  CHECK(back.integrator.contact == ContactModel::kRolling);  // ...and reads back rolling
  // The hybrid contact model is recorded and read back.
  po.integrator.contact = ContactModel::kHybrid;
  const nlohmann::json hinfo = vmc_objective_info(po);
  CHECK(hinfo.at("contact") == "hybrid");
  CHECK(proxy_options_from_info(hinfo).integrator.contact == ContactModel::kHybrid);
  CHECK(vmc_objective_info(proxy_options_from_info(hinfo)) == hinfo);
  nlohmann::json broken = info;
  broken.erase("trials");
  CHECK_THROWS_WITH(proxy_options_from_info(broken), Catch::StartsWith("VMC proxy settings: "));
  broken = info;
  broken["trials"] = 0;
  CHECK_THROWS_WITH(proxy_options_from_info(broken), "VMC proxy settings: n_trials must be > 0");
}

TEST_CASE("proxy scores: SIMD lanes give the one-at-a-time bits on random designs", "[eval][lanes]") {
  Rng rng(2026);
  std::vector<Design> designs;
  for (int i = 0; i < 7; ++i) {
    DesignParams theta;
    for (int k = 0; k < kNumDesignParams; ++k) theta[k] = rng.uniform(kDesignLower[k], kDesignUpper[k]);
    designs.push_back(with_design_params(preset_design("original"), theta));  // some non-physical
  }
  ProxyOptions po;
  po.n_trials = 5;
  po.lanes = 1;
  const auto scalar = vmc_proxy_design_scores(designs, 5, po, 1);
  po.lanes = kLaneWidth;
  CHECK(vmc_proxy_design_scores(designs, 5, po, 1) == scalar);
  CHECK(vmc_proxy_design_scores(designs, 5, po, 2) == scalar);
  po.lanes = 0;
  std::string why;
  CHECK_FALSE(po.IsValid(&why));
  CHECK_THAT(why, Catch::Contains("lanes"));
}

// How the design search scores a generation (optimize::score_batch): all candidates in one
// call, the lanes refilled with the next (design, trial) pair of any design. Each design's
// score must be the one it gets alone (its own trial set, not its neighbours'), on any
// thread count, in lanes or one at a time.
TEST_CASE("proxy scores: a population in one call gives every design its one-design score", "[eval][lanes]") {
  Rng rng(11);
  std::vector<Model> population;
  const DesignParams start = design_params(preset_design("original"));
  while (population.size() < 9) {
    DesignParams theta = start;  // a CMA-ES-like spread around `original`
    for (int k = 0; k < kNumDesignParams; ++k) {
      theta[k] += 0.1 * (kDesignUpper[k] - kDesignLower[k]) * rng.normal();
    }
    const Design d = with_design_params(preset_design("original"), theta);
    if (design_error(d).empty()) population.emplace_back(d);
  }
  population.emplace_back(preset_design("original"));  // a design twice: the same score twice
  population.emplace_back(preset_design("original"));
  ProxyOptions po;
  po.n_trials = 7;  // 11 x 7 pairs over 4 lanes: lanes hold trials of different designs
  const auto batch = vmc_proxy_scores(population, 123, po, 1);
  REQUIRE(batch.size() == population.size());
  CHECK(vmc_proxy_scores(population, 123, po, 2) == batch);
  for (std::size_t k = 0; k < population.size(); ++k) {
    CHECK(vmc_proxy_scores({population[k]}, 123, po, 1).at(0) == batch[k]);
  }
  CHECK(batch[9] == batch[10]);
  // The per-trial times behind them, too, and one at a time (lanes = 1) the same bits.
  const auto times = vmc_proxy_trial_times(population, {po.vmc}, 123, po, 2).time;
  const auto alone = vmc_proxy_trial_times({population[3]}, {po.vmc}, 123, po, 1).time;
  REQUIRE(alone.size() == 7u);
  for (int i = 0; i < 7; ++i) CHECK(times[static_cast<std::size_t>(3 * 7 + i)] == alone[static_cast<std::size_t>(i)]);
  po.lanes = 1;
  CHECK(vmc_proxy_scores(population, 123, po, 2) == batch);
  // The batch objective the search calls is the same function.
  po.lanes = kLaneWidth;
  CHECK(vmc_proxy_objective(po, 2)(population, 123) == batch);
}

TEST_CASE("the objective record as checkpoints before the field list wrote it loads and writes back the same bytes",
          "[eval]") {
  // checkpoint.settings.objective of `fizzy optimize --trials 3 --seed 5` (this session's
  // binary before the change).
  const std::string before = R"({"name":"vmc_proxy","rk4_step_s":0.01,"time_limit_s":20.0,"trials":3,"vmc":{"K":30.0,"carrot":1.0,"epsilon":0.5,"stiffen":true}})";
  const ProxyOptions p = proxy_options_from_info(nlohmann::json::parse(before));
  CHECK((p.n_trials == 3 && p.task.time_limit == 20.0 && p.vmc.K == 30.0 && p.integrator.rk4_step == 0.01));
  CHECK(vmc_objective_info(p).dump() == before);
  nlohmann::json broken = nlohmann::json::parse(before);
  broken["vmc"].erase("carrot");
  CHECK_THROWS_WITH(proxy_options_from_info(broken), "VMC proxy settings: missing field 'objective.vmc.carrot'");
  broken = nlohmann::json::parse(before);
  broken["lanes"] = 4;
  CHECK_THROWS_WITH(proxy_options_from_info(broken), Catch::StartsWith("VMC proxy settings: unknown field 'objective.lanes'"));
}

}  // namespace
}  // namespace fizzy::optimize
