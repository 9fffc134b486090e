// Trials in SIMD lanes (controllers/lanes.hpp) against one trial at a time: the harness
// must give identical trial results (the design-search proxy's twin is in
// tests/optimize/vmc_objective_test.cpp), for any thread count, on the
// presets and on random designs with their own seeds.
#include <catch2/catch.hpp>

#include <cmath>

#include "common/random.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/lanes.hpp"

using namespace fizzy;

namespace {
constexpr double kLaneState = 1e-12;     // issue 16: every state entry
constexpr double kLaneEventTime = 1e-9;  // issue 16: arrival time, s

std::vector<TrialResult> run(const Model& model, int lanes, int threads, bool monitor,
                             const std::vector<TrialSpec>& trials) {
  EvaluationOptions eo;
  eo.lanes = lanes;
  eo.threads = threads;
  IntegratorOptions io = rollout_integrator();
  io.monitor_contact = monitor;
  return run_trials(model, [] { return std::make_unique<VmcController>(); },
                    analytic_simulator(io), trials, eo);
}

void require_same(const std::vector<TrialResult>& a, const std::vector<TrialResult>& b) {
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    INFO("trial " << i);
    REQUIRE(a[i].success == b[i].success);
    REQUIRE(std::abs(a[i].time - b[i].time) <= kLaneEventTime);
    REQUIRE(a[i].time == b[i].time);
    REQUIRE((a[i].final_position - b[i].final_position).cwiseAbs().maxCoeff() <= kLaneState);
    REQUIRE(a[i].final_position == b[i].final_position);
    REQUIRE(a[i].episode_return == b[i].episode_return);
    REQUIRE(a[i].lift_off == b[i].lift_off);
    REQUIRE(a[i].friction_exceeded == b[i].friction_exceeded);
  }
}
}  // namespace

TEST_CASE("lanes: trial results equal one-at-a-time results on the presets", "[lanes]") {
  for (const char* preset : {"original", "optimized"}) {
    INFO(preset);
    const Model model(preset_design(preset));
    const auto trials = random_trials(99, 14);  // not a multiple of the lane width
    const auto scalar = run(model, 1, 1, true, trials);
    require_same(run(model, kLaneWidth, 1, true, trials), scalar);
    require_same(run(model, kLaneWidth, 2, true, trials), scalar);
    require_same(run(model, 3, 2, false, trials), run(model, 1, 2, false, trials));
  }
}

TEST_CASE("lanes: options are checked and other backends fall back to one lane", "[lanes]") {
  EvaluationOptions eo;
  eo.lanes = 0;
  std::string why;
  CHECK_FALSE(eo.IsValid(&why));
  CHECK_THAT(why, Catch::Contains("lanes"));
  // CVODE cannot run in lanes: the harness runs it one trial at a time, same results.
  const Model model(preset_design("original"));
  const auto trials = random_trials(3, 3);
  IntegratorOptions io;  // CVODE Adams
  io.monitor_contact = false;
  auto with = [&](int lanes) {
    EvaluationOptions o;
    o.lanes = lanes;
    o.threads = 1;
    return run_trials(model, [] { return std::make_unique<VmcController>(); },
                      analytic_simulator(io), trials, o);
  };
  require_same(with(kLaneWidth), with(1));
  // Nor the hybrid contact model (its own simulator): one trial at a time, same results.
  io = rollout_integrator();
  io.contact = ContactModel::kHybrid;
  require_same(with(kLaneWidth), with(1));
}
