// SIMD lanes against the scalar path: the lanes' right-hand side and RK4 advances must give
// the scalar results bit for bit (the contract of dynamics/lanes.hpp, which the evaluation
// rows rely on); the tolerances (1e-12 in every state, 1e-9 s in event time) are
// checked as well so a failure says how far off it is.
#include <catch2/catch.hpp>

#include <memory>
#include <string>
#include <vector>

#include "dynamics/lanes.hpp"
#include "tests/dynamics/dynamics_fixtures.hpp"

using namespace fizzy;
using namespace fizzy::test;

namespace {
constexpr double kLaneState = 1e-12;     // issue 16: every state entry
constexpr double kLaneEventTime = 1e-9;  // issue 16: arrival time, s

Design lane_design(Rng& rng, int i) {
  Design d = random_design(rng, i % 2 == 0);
  d.motor_damping = i % 3 == 0 ? 2e-4 : 0.0;
  if (i % 7 == 3) d.motor_locked = true;  // a braked lane takes the scalar route
  return d;
}
}  // namespace

TEST_CASE("lanes: the batched right-hand side equals the scalar one bit for bit", "[lanes]") {
  INFO("kernel " << lane_kernel());
  Rng rng(16);
  for (int rep = 0; rep < 100; ++rep) {
    const int n = 1 + rep % kLaneWidth;
    std::vector<std::unique_ptr<Model>> models;
    std::vector<StateVector> x(n), xd(n);
    std::vector<ContactForce> cf(n);
    std::vector<double> u(n);
    const Model* mp[kLaneWidth];
    const StateVector* xp[kLaneWidth];
    StateVector* xdp[kLaneWidth];
    ContactForce* cfp[kLaneWidth];
    for (int i = 0; i < n; ++i) {
      models.push_back(std::make_unique<Model>(lane_design(rng, rep + i)));
      x[i] = random_state(rng, 3.0, 20.0);
      x[i][kPhi] += 50.0 * rng.normal();  // many turns
      u[i] = rng.uniform(-1.5, 1.5);      // including clipped commands
      mp[i] = models[i].get();
      xp[i] = &x[i];
      xdp[i] = &xd[i];
      cfp[i] = (rep + i) % 2 ? &cf[i] : nullptr;
    }
    double pivots[kLaneWidth];
    const bool has_pivots = state_derivative_lanes(n, mp, xp, u.data(), xdp, cfp, pivots);
    bool any_braked = false;
    for (int i = 0; i < n; ++i) any_braked = any_braked || mp[i]->design().motor_locked;
    // The kernel ran (and gave pivots) exactly where it can: AVX2, several states, no brake.
    CHECK(has_pivots == (std::string(lane_kernel()) == "avx2" && n > 1 && !any_braked));
    for (int i = 0; i < n; ++i) {
      StateVector ref;
      ContactForce cref;
      state_derivative(*mp[i], x[i], u[i], ref, &cref);
      for (int j = 0; j < 11; ++j) REQUIRE(xd[i][j] == ref[j]);
      // The pivot sizes a hybrid span's steps (HybridIntegrator::offer_rolling_stage): the
      // screen's own estimate c / d3 from it, bit for bit.
      if (has_pivots) {
        const Design& d = mp[i]->design();
        const double c = d.tau_max * mp[i]->inv_no_load_speed() + d.motor_damping;
        if (c > 0.0) REQUIRE(c / pivots[i] == motor_rate_stiffness_estimate(*mp[i], x[i]));
      }
      if (cfp[i]) {
        REQUIRE(cf[i].F_C == cref.F_C);
        REQUIRE(cf[i].friction_ratio == cref.friction_ratio);
      }
    }
  }
}

TEST_CASE("lanes: RK4 advances side by side equal the scalar advances", "[lanes]") {
  Rng rng(1616);
  for (bool monitor : {false, true}) {
    const int n = 6;  // more lanes than one pack: two kernel calls per stage
    std::vector<std::unique_ptr<Model>> models;
    std::vector<std::unique_ptr<Integrator>> lanes, scalar;
    std::vector<StateVector> x0;
    std::vector<Vec2> goals;
    IntegratorOptions o;
    o.method = IntegrationMethod::kRk4;
    o.rk4_step = 0.01;
    o.monitor_contact = monitor;
    for (int i = 0; i < n; ++i) {
      models.push_back(std::make_unique<Model>(lane_design(rng, i)));
      x0.push_back(random_state(rng, 3.0, 5.0));
      goals.push_back(x0.back().head<2>() + Vec2(rng.normal(), rng.normal()) * 0.05);
      lanes.push_back(std::make_unique<Integrator>(*models[i], o));
      scalar.push_back(std::make_unique<Integrator>(*models[i], o));
      lanes[i]->reset(x0[i]);
      scalar[i]->reset(x0[i]);
    }
    // A stop event per lane: leaving a small circle round a point near the start.
    std::vector<StopFunction> stops(n);
    for (int i = 0; i < n; ++i) {
      const Vec2 g = goals[i];
      stops[i] = [g](const StateVector& x) { return 0.04 - (x.head<2>() - g).squaredNorm(); };
    }
    std::vector<char> stopped(n, 0);
    for (int tick = 0; tick < 30; ++tick) {
      std::vector<Integrator*> active;
      std::vector<int> idx;
      const double t1 = 0.1 * (tick + 1);
      for (int i = 0; i < n; ++i) {
        if (stopped[i]) continue;
        const double u = rng.uniform(-1.0, 1.0);
        lanes[i]->set_control(u, t1);
        scalar[i]->set_control(u, t1);
        lanes[i]->begin_advance(t1, &stops[i]);
        active.push_back(lanes[i].get());
        idx.push_back(i);
      }
      run_lanes(active);
      for (int i : idx) {
        const bool hit = scalar[i]->advance(t1, &stops[i]);
        REQUIRE(lanes[i]->advance_result() == hit);
        REQUIRE(std::abs(lanes[i]->time() - scalar[i]->time()) <= kLaneEventTime);
        REQUIRE(lanes[i]->time() == scalar[i]->time());
        for (int j = 0; j < 11; ++j) {
          REQUIRE(std::abs(lanes[i]->state()[j] - scalar[i]->state()[j]) <= kLaneState);
          REQUIRE(lanes[i]->state()[j] == scalar[i]->state()[j]);
        }
        REQUIRE(lanes[i]->rhs_evaluations() == scalar[i]->rhs_evaluations());
        const ContactEvents& a = lanes[i]->contact_events();
        const ContactEvents& b = scalar[i]->contact_events();
        REQUIRE(a.lift_off == b.lift_off);
        REQUIRE(a.friction_exceeded == b.friction_exceeded);
        REQUIRE(a.min_normal == b.min_normal);
        REQUIRE(a.max_friction_ratio == b.max_friction_ratio);
        if (hit) stopped[i] = 1;
      }
    }
  }
}

TEST_CASE("lanes: stiffness-limited advances size their steps as the scalar path does", "[lanes]") {
  // The lanes size an advance's steps from their first stage's LDL^T pivot, the scalar
  // path from the stiffness estimate's own assembly; light blocks make the screen bind
  // (lambda h near or above the limit), so the exact lambda sets the step count.
  Rng rng(4242);
  IntegratorOptions o;
  o.method = IntegrationMethod::kRk4;
  o.rk4_step = 0.01;
  const int n = 5;
  std::vector<std::unique_ptr<Model>> models;
  std::vector<std::unique_ptr<Integrator>> lanes, scalar;
  for (int i = 0; i < n; ++i) {
    Design d = random_design(rng, i % 2 == 0);
    d.m_b *= i == 4 ? 1.0 : 0.01;  // one unlimited lane among the limited ones
    d.motor_damping = i % 2 ? 1e-3 : 0.0;
    models.push_back(std::make_unique<Model>(d));
    const StateVector x0 = random_state(rng, 3.0, 5.0);
    lanes.push_back(std::make_unique<Integrator>(*models[i], o));
    scalar.push_back(std::make_unique<Integrator>(*models[i], o));
    lanes[i]->reset(x0);
    scalar[i]->reset(x0);
  }
  long limited = 0;
  for (int tick = 0; tick < 20; ++tick) {
    const double t1 = 0.1 * (tick + 1);
    std::vector<Integrator*> active;
    for (int i = 0; i < n; ++i) {
      const double u = rng.uniform(-1.0, 1.0);
      lanes[i]->set_control(u, t1);
      scalar[i]->set_control(u, t1);
      lanes[i]->begin_advance(t1);
      active.push_back(lanes[i].get());
    }
    run_lanes(active);
    for (int i = 0; i < n; ++i) {
      const long before = scalar[i]->rhs_evaluations();
      scalar[i]->advance(t1);
      if (scalar[i]->rhs_evaluations() - before > 40) ++limited;  // more than 10 steps of 0.01 s
      REQUIRE(lanes[i]->rhs_evaluations() == scalar[i]->rhs_evaluations());
      REQUIRE(lanes[i]->time() == scalar[i]->time());
      for (int j = 0; j < 11; ++j) REQUIRE(lanes[i]->state()[j] == scalar[i]->state()[j]);
    }
  }
  CHECK(limited > 0);
}
