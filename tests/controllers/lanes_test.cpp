// Trials in SIMD lanes (controllers/lanes.hpp) against one trial at a time: the harness
// must give identical trial results (the design-search proxy's twin is in
// tests/optimize/vmc_objective_test.cpp), for any thread count, on the
// presets and on random designs with their own seeds.
#include <catch2/catch.hpp>

#include <cmath>

#include "common/random.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/lanes.hpp"
#include "dynamics/hybrid_ball.hpp"
#include "tests/dynamics/dynamics_fixtures.hpp"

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
}

// The hybrid contact model in lanes (its rolling phases batched, sliding, flight and the
// transitions on the scalar path inside each simulator) against one trial at a time, on
// random designs (DC motors, random friction) and their own trial seeds: the
// same mode after every tick, the same full hybrid state (17 entries) and time at the end,
// the same arrival time and contact record.
TEST_CASE("lanes: hybrid trials equal one-at-a-time hybrid trials on random designs",
          "[lanes][hybrid]") {
  struct Trace {
    std::vector<int> modes;  // mode after every tick
    HybridVector last = HybridVector::Zero();
    double t = 0.0;
  };
  auto run_hybrid = [](const Model& model, const IntegratorOptions& io, int lanes, int threads,
                       const std::vector<TrialSpec>& trials, std::vector<Trace>& traces) {
    traces.assign(trials.size(), Trace{});
    EvaluationOptions eo;
    eo.lanes = lanes;
    eo.threads = threads;
    eo.on_tick = [&traces](long i, const GoalTask& task, double) {
      const auto& sim = dynamic_cast<const HybridIntegrator&>(task.simulator());
      Trace& tr = traces[static_cast<std::size_t>(i)];
      tr.modes.push_back(static_cast<int>(sim.mode()));
      tr.last = sim.hybrid_state();
      tr.t = sim.time();
    };
    return run_trials(model, [] { return std::make_unique<VmcController>(); },
                      analytic_simulator(io), trials, eo);
  };
  Rng rng(4242);
  long left_rolling = 0;
  for (int k = 0; k < 6; ++k) {
    Design d = test::random_design(rng, true);
    d.mu = rng.uniform(0.2, 1.2);
    const Model model(d);
    IntegratorOptions io = k % 3 == 0 ? rollout_integrator() : proxy_integrator();
    io.contact = ContactModel::kHybrid;
    const auto trials = random_trials(rng.next(), 7);  // not a multiple of the lane width
    std::vector<Trace> one, many;
    const auto scalar = run_hybrid(model, io, 1, 1, trials, one);
    for (int threads : {1, 2}) {
      INFO("design " << k << ", threads " << threads);
      const auto lanes = run_hybrid(model, io, kLaneWidth, threads, trials, many);
      require_same(lanes, scalar);
      for (std::size_t i = 0; i < trials.size(); ++i) {
        INFO("trial " << i);
        REQUIRE(std::isfinite(one[i].last.sum()));
        CHECK(many[i].modes == one[i].modes);
        CHECK((many[i].last - one[i].last).cwiseAbs().maxCoeff() <= kLaneState);
        CHECK(many[i].t == one[i].t);
        CHECK(lanes[i].time_sliding == scalar[i].time_sliding);
        CHECK(lanes[i].time_flight == scalar[i].time_flight);
        CHECK(lanes[i].impacts == scalar[i].impacts);
        CHECK(lanes[i].painleve == scalar[i].painleve);
      }
    }
    for (const auto& r : scalar) left_rolling += r.lift_off || r.friction_exceeded;
  }
  // The comparison covers trials that slide or fly, not only rolling ones.
  CHECK(left_rolling >= 10);
}
