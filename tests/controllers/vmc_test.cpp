// VMC: sign, singularity index, saturation, mirror symmetry (SPEC §5).
#include <catch2/catch.hpp>

#include "common/random.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/rolling_ball.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;

namespace {
StateVector random_state(Rng& rng) {
  BallState s;
  s.p_WO = Vec2(rng.uniform(-1, 1), rng.uniform(-1, 1));
  s.q_WB = Eigen::Quaterniond(rng.normal(), rng.normal(), rng.normal(), rng.normal()).normalized();
  s.phi = rng.uniform(0, 6.283);
  s.w_WB_W = Vec3(rng.normal(), rng.normal(), rng.normal());
  s.phidot = rng.normal();
  return to_vector(s);
}

// Block position in world, from the model's kinematics.
Vec3 block_position(const Model& m, const StateVector& x) {
  const Kinematics k = kinematics(m, x);
  return Vec3(x[kX], x[kY], m.design().R) + k.p_OP;
}
}  // namespace

TEST_CASE("VMC turns the block toward the carrot point", "[vmc]") {
  const Model model(preset_design("original"));
  VmcOptions o;
  o.K = 5.0;  // small enough that most commands are unsaturated
  Rng rng(7);
  int checked = 0;
  for (int n = 0; n < 500; ++n) {
    const StateVector x = random_state(rng);
    const Vec2 target(rng.uniform(-3, 3), rng.uniform(-3, 3));
    const VmcTerms t = vmc_terms(model, o, x, target);
    if (std::abs(t.u) < 1e-6) continue;
    // G from the same rule, independently: carrot point on the floor toward the target.
    const Vec3 P = block_position(model, x);
    Vec2 dir = target - P.head<2>();
    const double dist = dir.norm();
    const Vec3 G(P.x() + std::min(o.carrot, dist) * dir.x() / dist,
                 P.y() + std::min(o.carrot, dist) * dir.y() / dist, 0.0);
    // Turning phi in the direction of u must bring P closer to G.
    const double h = 1e-6;
    StateVector xp = x;
    xp[kPhi] += h * (t.u > 0 ? 1 : -1);
    CHECK((G - block_position(model, xp)).norm() < (G - P).norm());
    ++checked;
  }
  CHECK(checked > 400);
}

TEST_CASE("singularity index: +-1 with the axle aligned with the goal, 0 across", "[vmc]") {
  const Model model(preset_design("original"));
  VmcOptions o;
  o.carrot = 1e3;  // far carrot: r_{G/P} is nearly horizontal
  StateVector x = to_vector(BallState{});  // identity: axle e1 = world x, horizontal
  // Along the axle, both ways.
  CHECK(vmc_terms(model, o, x, Vec2(1e3, 0)).s == Approx(1.0).margin(test::kVmcAlignedIndexAbs));
  CHECK(vmc_terms(model, o, x, Vec2(-1e3, 0)).s == Approx(-1.0).margin(test::kVmcAlignedIndexAbs));
  // Across the axle.
  CHECK(std::abs(vmc_terms(model, o, x, Vec2(0, 1e3)).s) < 1e-4);
  // Axle vertical (rotate 90 deg about y): every floor goal is across.
  BallState s;
  s.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()));
  x = to_vector(s);
  CHECK(std::abs(vmc_terms(model, o, x, Vec2(0.5e3, 0.7e3)).s) < 1e-3);
}

TEST_CASE("stiffening raises the gain near the singularity; the command saturates", "[vmc]") {
  const Model model(preset_design("original"));
  VmcOptions o;
  Rng rng(3);
  for (int n = 0; n < 300; ++n) {
    const StateVector x = random_state(rng);
    const Vec2 target(rng.uniform(-3, 3), rng.uniform(-3, 3));
    const VmcTerms t = vmc_terms(model, o, x, target);
    REQUIRE(std::abs(t.u) <= 1.0);
    CHECK(t.gain == Approx(o.K / (1 - std::abs(t.s) + o.epsilon)));
    VmcOptions big = o;
    big.K = 1e9;
    const VmcTerms tb = vmc_terms(model, big, x, target);
    if (std::abs(t.moment) > 1e-9) CHECK(std::abs(tb.u) == 1.0);
    VmcOptions plain = o;
    plain.stiffen = false;
    CHECK(vmc_terms(model, plain, x, target).gain == o.K);
  }
}

TEST_CASE("a mirrored start gives the mirrored command and the mirrored path", "[vmc]") {
  // Mirror y -> -y (S = diag(1,-1,1)). A right-handed body frame for the mirrored ball is
  // R' = S R diag(1,1,-1), with phi' = -phi; angular velocities are axial: w' = -S w,
  // phidot' = -phidot. VMC's moment flips sign (S a x S b = -S(a x b)), so u' = -u.
  const Model model(preset_design("original"));
  const Mat3 S = Vec3(1, -1, 1).asDiagonal();
  const Mat3 F = Vec3(1, 1, -1).asDiagonal();
  auto mirror = [&](const StateVector& x) {
    BallState s = from_vector(x);
    BallState m;
    m.p_WO = Vec2(s.p_WO.x(), -s.p_WO.y());
    m.q_WB = Eigen::Quaterniond(Mat3(S * s.q_WB.normalized().toRotationMatrix() * F));
    m.phi = -s.phi;
    m.w_WB_W = -S * s.w_WB_W;
    m.phidot = -s.phidot;
    return to_vector(m);
  };
  Rng rng(11);
  const VmcOptions o;
  for (int n = 0; n < 200; ++n) {
    const StateVector x = random_state(rng);
    const Vec2 target(rng.uniform(-3, 3), rng.uniform(-3, 3));
    const double u = vmc_terms(model, o, x, target).u;
    const double um = vmc_terms(model, o, mirror(x), Vec2(target.x(), -target.y())).u;
    CHECK(um == Approx(-u).margin(test::kVmcMirrorCommandAbs));
  }
  // Closed loop: 3 s of VMC from mirrored starts stay mirrored (tight CVODE).
  IntegratorOptions io;
  io.rtol = 1e-11;
  io.atol = 1e-12;
  const TaskStart start = sample_task_start(model, TaskOptions{}, 5);
  GoalTask a(model, TaskOptions{}, std::make_unique<Integrator>(model, io));
  GoalTask b(model, TaskOptions{}, std::make_unique<Integrator>(model, io));
  a.reset(start.x0, start.target);
  b.reset(mirror(start.x0), Vec2(start.target.x(), -start.target.y()));
  VmcController ca(o), cb(o);
  for (int tick = 0; tick < 30 && !a.done(); ++tick) {
    const double ua = ca.command(a), ub = cb.command(b);
    CHECK(ub == Approx(-ua).margin(test::kVmcMirrorLoopCommandAbs));
    a.step(ua);
    b.step(-ua);  // apply the exact mirror so round-off in u cannot fork the paths
    CHECK(b.state()[kX] == Approx(a.state()[kX]).margin(test::kVmcMirrorLoopPositionAbs));
    CHECK(b.state()[kY] == Approx(-a.state()[kY]).margin(test::kVmcMirrorLoopPositionAbs));
  }
}
