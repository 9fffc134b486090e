// Backend factory: the task and VMC run unchanged on either simulator and agree where the
// analytic contact monitor stays quiet.
#include <catch2/catch.hpp>

#include "common/error.hpp"
#include "controllers/goal_task.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/hybrid_ball.hpp"
#include "validation/backend.hpp"
#include "validation/mujoco_ball.hpp"

using namespace fizzy;

TEST_CASE("make_simulator picks the backend by name", "[validation]") {
  const Model model(preset_design("original"));
  SimulatorOptions o;
  // The analytic options default to the task's hybrid model; MuJoCo ignores them (its
  // contact is its own), so the default options build a MuJoCo simulator too.
  REQUIRE(o.analytic.contact == ContactModel::kHybrid);
  o.backend = parse_backend("mujoco");
  CHECK(dynamic_cast<MujocoBall*>(make_simulator(model, o).get()) != nullptr);
  o.backend = parse_backend("analytic");
  CHECK(dynamic_cast<HybridIntegrator*>(make_simulator(model, o).get()) != nullptr);
  o.analytic.contact = ContactModel::kRolling;
  CHECK(dynamic_cast<Integrator*>(make_simulator(model, o).get()) != nullptr);
  CHECK_THROWS_AS(parse_backend("bullet"), InputError);
  o.backend = Backend::kMujoco;
  o.mujoco.timestep = -1;
  CHECK_THROWS_AS(make_simulator(model, o), InputError);
}

TEST_CASE("VMC episode from rest: same outcome on both backends", "[validation]") {
  // From rest to a 1 m goal the analytic monitor stays quiet (validation case `vmc`), and
  // the backends part by < 0.2 mm over 10 s there (docs/validation.md §4). The arrival
  // time may differ by the MuJoCo step plus that drift at ~0.3 m/s: 2 ms + 1 ms.
  constexpr double kArrivalTol = 0.01;  // s
  const Model model(preset_design("original"));
  StateVector x0 = StateVector::Zero();
  x0[kQw] = 1.0;
  const Vec2 target(0.8, 0.6);
  double arrival[2] = {0, 0};
  bool success[2] = {false, false};
  for (int b = 0; b < 2; ++b) {
    SimulatorOptions so;
    so.backend = b == 0 ? Backend::kAnalytic : Backend::kMujoco;
    so.analytic.method = IntegrationMethod::kCvodeAdams;
    so.analytic.rtol = 1e-10;
    so.analytic.atol = 1e-12;
    GoalTask task(model, TaskOptions{}, make_simulator(model, so));
    VmcController vmc;
    task.reset(x0, target);
    StepResult s;
    do {
      s = task.step(vmc.command(task));
    } while (!s.done);
    success[b] = s.success;
    arrival[b] = s.time;
    if (b == 0) REQUIRE_FALSE(task.contact_events().any());
  }
  CHECK(success[0] == success[1]);
  CHECK(std::abs(arrival[0] - arrival[1]) < kArrivalTol);
}
