// MuJoCo reference backend: MJCF for random valid designs, state mapping round trip,
// agreement with the analytic model on a short passive roll, and a lift-off case that hops.
#include <cmath>
#include <numbers>

#include <catch2/catch.hpp>
#include <mujoco/mujoco.h>

#include "common/random.hpp"
#include "dynamics/integrator.hpp"
#include "tests/tolerances.hpp"
#include "validation/mjcf.hpp"
#include "validation/mujoco_ball.hpp"

using namespace fizzy;

namespace {

// Round trip reduced -> MuJoCo -> reduced is algebra only (one rotation and its transpose).
constexpr double kMappingTol = 1e-12;

Eigen::Quaterniond random_quaternion(Rng& rng) {
  Eigen::Quaterniond q(rng.normal(), rng.normal(), rng.normal(), rng.normal());
  return q.normalized();
}

Design random_design(Rng& rng) {
  for (;;) {
    Design d = preset_design("original");
    DesignParams th;
    for (int i = 0; i < kNumDesignParams; ++i) th[i] = rng.uniform(kDesignLower[i], kDesignUpper[i]);
    d = with_design_params(d, th);
    if (block_reach(d) < 0.99 * d.R) return d;
  }
}

StateVector random_state(Rng& rng) {
  BallState s;
  s.p_WO = Vec2(rng.normal(), rng.normal());
  s.q_WB = random_quaternion(rng);
  s.phi = rng.uniform(0.0, 2.0 * std::numbers::pi);
  s.w_WB_W = Vec3(rng.normal(), rng.normal(), rng.normal());
  s.phidot = rng.normal(0.0, 3.0);
  return to_vector(s);
}

// Rotation angle between two orientations, rad.
double angle_between(const StateVector& a, const StateVector& b) {
  const Eigen::Quaterniond qa(a[kQw], a[kQx], a[kQy], a[kQz]), qb(b[kQw], b[kQx], b[kQy], b[kQz]);
  return qa.angularDistance(qb);
}

}  // namespace

TEST_CASE("MJCF compiles for random valid designs and both motor models", "[validation]") {
  Rng rng(7);
  for (int i = 0; i < 20; ++i) {
    Design d = random_design(rng);
    if (i % 2) d.no_load_speed.reset();  // ideal torque source
    if (i % 3 == 0) d.shell_inertia = ShellInertia::kThin;
    const Model model(d);
    mjModel* m = load_mjcf_string(build_mjcf(model, MujocoOptions{}));
    REQUIRE(m != nullptr);
    CHECK(m->nq == 8);
    CHECK(m->nv == 7);
    CHECK(m->nu == 1);
    // Total mass as designed (the tiny inertias add no mass).
    double mass = 0;
    for (int b = 1; b < m->nbody; ++b) mass += m->body_mass[b];
    CHECK(mass == Approx(model.m_total()).epsilon(1e-12));
    mj_deleteModel(m);
  }
}

TEST_CASE("MuJoCo options are checked", "[validation]") {
  MujocoOptions o;
  std::string why;
  CHECK(o.IsValid(&why));
  o.solref[0] = 1.5 * o.timestep;
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why.find("solref") != std::string::npos);
  o = MujocoOptions{};
  o.condim = 2;
  CHECK_FALSE(o.IsValid());
}

TEST_CASE("state mapping round trip, and MujocoBall reset/state agree", "[validation]") {
  Rng rng(11);
  const Model model(preset_design("original"));
  MujocoBall ball(model, MujocoOptions{});
  for (int i = 0; i < 50; ++i) {
    const StateVector x = random_state(rng);
    const MjState s = reduced_to_mujoco(model, x, model.design().R);
    // Rolling: the centre velocity is w x (R e_z), with no vertical part.
    CHECK(s.qvel[0] == Approx(model.design().R * x[kWy]).margin(kMappingTol));
    CHECK(s.qvel[1] == Approx(-model.design().R * x[kWx]).margin(kMappingTol));
    CHECK(std::abs(s.qvel[2]) <= kMappingTol);
    const StateVector back = mujoco_to_reduced(s.qpos, s.qvel);
    CHECK((back - x).norm() <= kMappingTol * (1 + x.norm()));

    ball.reset(x, 0.0);
    CHECK((ball.state() - x).norm() <= kMappingTol * (1 + x.norm()));
    CHECK(ball.height() < model.design().R);  // sunk into the soft contact
    CHECK(ball.equilibrium_depth() < 1e-3);
  }
}

TEST_CASE("MuJoCo agrees with the analytic model on a short passive roll", "[validation]") {
  // Tolerances from the settings sweep (docs/validation.md §3): at the default settings
  // the 2 s passive roll of `original` parts from the tight analytic reference by under
  // 1 mm in position; these bounds leave a factor ~5 of margin.
  constexpr double kPositionTol = 5e-3;    // m after 2 s
  constexpr double kAngleTol = 0.05;       // rad after 2 s
  constexpr double kPhiTol = 0.05;         // rad after 2 s
  constexpr double kSlipTol = 5e-3;        // m/s, contact-point slip speed
  const Model model(preset_design("original"));
  BallState s;
  s.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Vec3(0.3, 1, 0.2).normalized()));
  s.phi = 1.0;
  s.w_WB_W = Vec3(2.0, -1.0, 0.5);
  s.phidot = 0.5;
  const StateVector x0 = to_vector(s);

  IntegratorOptions io;
  io.rtol = 1e-10;
  io.atol = 1e-12;
  Integrator ref(model, io);
  MujocoBall mj(model, MujocoOptions{});
  ref.reset(x0);
  mj.reset(x0);
  ref.set_control(0.0, 2.0);
  mj.set_control(0.0, 2.0);
  ref.advance(2.0);
  mj.advance(2.0);
  REQUIRE_FALSE(ref.contact_events().any());
  const StateVector a = ref.state(), b = mj.state();
  CHECK(std::hypot(a[kX] - b[kX], a[kY] - b[kY]) < kPositionTol);
  CHECK(angle_between(a, b) < kAngleTol);
  CHECK(std::abs(a[kPhi] - b[kPhi]) < kPhiTol);
  CHECK(mj.contact_stats().max_slip_speed < kSlipTol);
  CHECK_FALSE(mj.contact_events().lift_off);
  CHECK(mj.time() == Approx(2.0).margin(1e-12));
}

TEST_CASE("ideal torque source at full command: analytic flags lift-off, MuJoCo hops",
          "[validation]") {
  // SPEC §2: an ideal source held at +1 spins the block up until its centrifugal force
  // exceeds the weight. The hop must be well above the soft-contact sink (< 1 mm).
  constexpr double kHopMin = 1e-3;  // m
  Design d = preset_design("original");
  d.no_load_speed.reset();
  const Model model(d);
  StateVector x0 = StateVector::Zero();
  x0[kQw] = 1.0;
  IntegratorOptions io;
  Integrator ref(model, io);
  MujocoBall mj(model, MujocoOptions{});
  ref.reset(x0);
  mj.reset(x0);
  // 1 s: the block's rate grows without bound; MuJoCo's 2 ms step stays stable to ~1.2 s.
  ref.set_control(1.0, 1.0);
  mj.set_control(1.0, 1.0);
  ref.advance(1.0);
  mj.advance(1.0);
  CHECK(ref.contact_events().lift_off);
  CHECK(mj.contact_events().lift_off);
  CHECK(mj.contact_stats().max_hop > kHopMin);
  CHECK(mj.contact_stats().airborne_time > 0.0);
}

TEST_CASE("stop function: crossing time interpolated inside the step", "[validation]") {
  // The unbalanced `original` ball accelerates from rest-orientation; the analytic stop
  // time (CVODE root finding) is the reference. MuJoCo's interpolated crossing must lie
  // within one step of it plus the position error of the roll (< 1 mm at ~0.6 m/s).
  constexpr double kStopTimeTol = 0.004;  // s
  const Model model(preset_design("original"));
  StateVector x0 = StateVector::Zero();
  x0[kQw] = 1.0;
  x0[kWy] = 5.0;  // rolls along +x at 0.5 m/s
  const double x_stop = 0.1;
  const StopFunction stop = [&](const StateVector& x) { return x_stop - x[kX]; };
  MujocoBall mj(model, MujocoOptions{});
  mj.reset(x0);
  mj.set_control(0.0, 1.0);
  IntegratorOptions io;
  io.rtol = 1e-10;
  io.atol = 1e-12;
  Integrator ref(model, io);
  ref.reset(x0);
  ref.set_control(0.0, 1.0);
  REQUIRE(ref.advance(1.0, &stop));
  REQUIRE(mj.advance(1.0, &stop));
  CHECK(mj.state()[kX] == Approx(x_stop).margin(1e-6));
  CHECK(std::abs(mj.time() - ref.time()) < kStopTimeTol);
}
