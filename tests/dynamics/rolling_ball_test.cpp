// The reduced-coordinate model against an independent maximal-coordinate formulation,
// point-mass sums, equilibria, the motor laws, the IMU at rest and the touchdown
// projection. Integrated behaviour (energy, sensors along a trajectory) is in
// integrator_test.cpp.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <numbers>

#include "dynamics/model.hpp"
#include "dynamics/rolling_ball.hpp"
#include "tests/dynamics/dynamics_fixtures.hpp"
#include "tests/dynamics/maximal_coordinates.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;
using namespace fizzy::test;

namespace {
double rel_err(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}
}  // namespace

TEST_CASE("reduced and maximal-coordinate formulations agree on accelerations and contact force",
          "[rolling_ball][formulation]") {
  Rng rng(20240611);
  double worst_acc = 0.0, worst_force = 0.0;
  for (int i = 0; i < 1000; ++i) {
    const bool dc = i % 2 == 1;
    Design d = random_design(rng, dc);
    if (i % 4 == 3) d.motor_damping = rng.uniform(0.0, 0.01);
    const Model m(d);
    const StateVector x = random_state(rng, 3.0, 10.0);
    const double u = rng.uniform(-1.2, 1.2);  // beyond +-1 exercises the clipping
    const Accelerations acc = accelerations(m, x, u);
    const double tau = spec_motor_torque(d, u, x[kPhidot]);
    REQUIRE(acc.tau == Approx(tau).epsilon(1e-14).margin(1e-16));
    const MaxSolution ref = max_accelerations(d, x, tau);

    Vec4 red, max;
    red << acc.w_dot, acc.phi_ddot;
    max << ref.w_dot, ref.phi_ddot;
    const double e_acc = rel_err(red, max);
    const double e_force = rel_err(contact_force(m, x, u).F_C, ref.F_C);
    worst_acc = std::max(worst_acc, e_acc);
    worst_force = std::max(worst_force, e_force);
    INFO("sample " << i << " design " << design_to_json(d).dump());
    REQUIRE(e_acc < kFormulationRel);
    REQUIRE(e_force < kFormulationRel);
    // The block acceleration too (it feeds the accelerometer).
    REQUIRE(rel_err(block_acceleration(m, x, u), ref.a_P) < kFormulationRel);
  }
  WARN("worst relative difference: accelerations " << worst_acc << ", contact force "
                                                   << worst_force);
}

TEST_CASE("braked motor: rigid-ball accelerations agree with the maximal formulation",
          "[rolling_ball][formulation]") {
  Rng rng(7);
  for (int i = 0; i < 200; ++i) {
    Design d = random_design(rng);
    d.motor_locked = true;
    const Model m(d);
    StateVector x = random_state(rng, 3.0);
    x[kPhidot] = 0.0;
    const Accelerations acc = accelerations(m, x, 0.3);
    const MaxSolution ref = max_accelerations(d, x, 0.0);
    REQUIRE(acc.phi_ddot == 0.0);
    REQUIRE(rel_err(acc.w_dot, ref.w_dot) < kFormulationRel);
    REQUIRE(rel_err(contact_force(m, x, 0.3).F_C, ref.F_C) < kFormulationRel);
    // The torque the brake supplies is the arm's tangential force times r... i.e. f_h . t.
    REQUIRE(acc.tau == Approx(ref.f_h.dot(max_geometry(d, x).t)).epsilon(1e-9));
  }
}

TEST_CASE("mass matrix is symmetric positive definite and gives the point-mass energy and momentum",
          "[rolling_ball]") {
  Rng rng(11);
  for (int i = 0; i < 200; ++i) {
    const Design d = random_design(rng, i % 2 == 0);
    const Model m(d);
    const StateVector x = random_state(rng);
    Mat4 M;
    Vec4 f;
    mass_matrix_and_force(m, kinematics(m, x), M, f);
    REQUIRE((M - M.transpose()).norm() <= kRoundoffRel * M.norm());
    const Eigen::SelfAdjointEigenSolver<Mat4> eig(M);
    REQUIRE(eig.eigenvalues().minCoeff() > 0.0);
    REQUIRE(energy(m, x) == Approx(max_energy(d, x)).epsilon(kRoundoffRel));
    REQUIRE(rel_err(generalized_momentum(m, x).head<3>(), max_momentum_about_contact(d, x)) <
            kRoundoffRel);
    // The last entry is the block's momentum along its arm: m_b t . v_P.
    const MaxGeometry g = max_geometry(d, x);
    REQUIRE(generalized_momentum(m, x)[3] ==
            Approx(d.m_b * g.t.dot(max_velocities(d, x).v_P)).epsilon(kRoundoffRel).margin(1e-15));
  }
}

TEST_CASE("the dynamics see only the rotation, not the quaternion's norm", "[rolling_ball]") {
  Rng rng(5);
  const Model m(random_design(rng));
  StateVector x = random_state(rng);
  StateVector x2 = x;
  x2.segment<4>(kQw) *= 1.7;
  StateVector d1, d2;
  state_derivative(m, x, 0.4, d1);
  state_derivative(m, x2, 0.4, d2);
  REQUIRE(rel_err(d2.segment<4>(kWx), d1.segment<4>(kWx)) < kRoundoffRel);
  // q_dot is linear in q, so it keeps q_dot . q = 0 (no radial drift in exact arithmetic).
  REQUIRE(std::abs(d1.segment<4>(kQw).dot(x.segment<4>(kQw))) < 1e-15);
}

namespace {
// The hanging equilibrium of a design with a = 0: axle straight below the centre, block
// straight below the axle (e2 = -e_z, phi = 0). Everything is at rest there.
StateVector hanging_rest(double yaw) {
  BallState s;
  s.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Vec3::UnitZ())) *
           Eigen::Quaterniond(Eigen::AngleAxisd(-std::numbers::pi / 2, Vec3::UnitX()));
  s.phi = 0.0;
  return to_vector(s);
}
}  // namespace

TEST_CASE("at rest the floor carries the whole weight and the accelerometer reads +g up",
          "[rolling_ball][sensors][contact]") {
  Rng rng(3);
  for (int i = 0; i < 50; ++i) {
    Design d = random_design(rng, i % 2 == 0);
    d.a = 0.0;
    const Model m(d);
    const StateVector x = hanging_rest(rng.uniform(0.0, 6.0));
    const Accelerations acc = accelerations(m, x, 0.0);
    REQUIRE(acc.w_dot.norm() < 1e-12);
    REQUIRE(std::abs(acc.phi_ddot) < 1e-12);
    const ContactForce cf = contact_force(m, x, 0.0);
    const double W = (d.m_s + d.m_a + d.m_b) * d.g;
    REQUIRE(cf.normal == Approx(W).epsilon(kRoundoffRel));
    REQUIRE(cf.tangential < kRoundoffRel * W);
    REQUIRE(cf.friction_ratio < kRoundoffRel);
    const ImuReading s = imu(m, x, 0.0);
    // Specific force at rest is the floor's push: +g along world up, seen in the IMU frame.
    const Vec3 accel_W = s.q_WI * s.accel;
    REQUIRE((accel_W - Vec3(0, 0, d.g)).norm() < kRoundoffRel * d.g);
    REQUIRE(s.gyro.norm() == 0.0);
  }
}

TEST_CASE("a braked ball at rest with its centre of mass below the centre carries its weight",
          "[rolling_ball][contact]") {
  Rng rng(8);
  for (int i = 0; i < 50; ++i) {
    Design d = random_design(rng);
    d.motor_locked = true;
    const Model m(d);
    BallState s;
    s.phi = rng.uniform(0.0, 6.28);
    // COM in the body frame, then the rotation that points it straight down.
    const double M = d.m_s + d.m_a + d.m_b;
    const Vec3 g_B = (d.m_a * Vec3(0, d.b, 0) +
                      d.m_b * Vec3(d.a, d.b + d.r * std::cos(s.phi), d.r * std::sin(s.phi))) / M;
    s.q_WB = Eigen::Quaterniond::FromTwoVectors(g_B, -Vec3::UnitZ());
    const StateVector x = to_vector(s);
    REQUIRE(accelerations(m, x, 0.0).w_dot.norm() < 1e-11);
    const ContactForce cf = contact_force(m, x, 0.0);
    REQUIRE(cf.normal == Approx(M * d.g).epsilon(kRoundoffRel));
    REQUIRE(cf.tangential < 1e-11 * M * d.g);
  }
}

TEST_CASE("motor models: ideal source, DC back-EMF with current limit, damping, clipping",
          "[rolling_ball][motor]") {
  Design d = preset_design("original");  // DC, tau_max 0.2, no_load_speed 20
  const Model dc(d);
  CHECK(motor_torque(dc, 1.0, 0.0) == Approx(0.2));
  CHECK(motor_torque(dc, 1.0, 10.0) == Approx(0.1));
  CHECK(motor_torque(dc, 1.0, 20.0) == Approx(0.0).margin(1e-15));  // no-load speed
  CHECK(motor_torque(dc, 0.0, 20.0) == Approx(-0.2));               // back-EMF brakes
  CHECK(motor_torque(dc, 1.0, -40.0) == Approx(0.2));               // current limit
  CHECK(motor_torque(dc, 3.0, 0.0) == Approx(0.2));                 // u clipped
  d.no_load_speed.reset();
  const Model ideal(d);
  CHECK(motor_torque(ideal, 0.5, 100.0) == Approx(0.1));
  CHECK(motor_torque(ideal, -7.0, 0.0) == Approx(-0.2));
  d.motor_damping = 0.001;
  const Model damped(d);
  CHECK(motor_torque(damped, 0.5, 10.0) == Approx(0.09));
}

TEST_CASE("IMU orientation is the shell rotated by phi about e1", "[rolling_ball][sensors]") {
  Rng rng(4);
  const Model m(random_design(rng));
  for (int i = 0; i < 20; ++i) {
    const StateVector x = random_state(rng);
    const MaxGeometry g = max_geometry(m.design(), x);
    const double c = std::cos(x[kPhi]), s = std::sin(x[kPhi]);
    Mat3 R_WI;
    R_WI.col(0) = g.e1;
    R_WI.col(1) = c * g.e2 + s * g.e3;
    R_WI.col(2) = -s * g.e2 + c * g.e3;
    const ImuReading r = imu(m, x, 0.0);
    REQUIRE(near_quaternion(r.q_WI, Eigen::Quaterniond(R_WI), 1e-14));
    // Gyro: the block's angular velocity w + phidot e1, in I.
    const Vec3 w = x.segment<3>(kWx);
    REQUIRE(rel_err(R_WI * r.gyro, w + x[kPhidot] * g.e1) < kRoundoffRel);
  }
}

TEST_CASE("imu() is the reading of e1 and block_acceleration at the state, bit for bit", "[rolling_ball][sensors]") {
  // imu() takes the kinematics once for both (the learning env reads it every tick); the
  // reading must be the one of the two separate calls, to the bit (the VecEnv hashes, the
  // lanes' imu_lanes), on free and braked motors and commands inside and outside [-1, 1].
  Rng rng(41);
  for (int i = 0; i < 200; ++i) {
    Design d = random_design(rng, i % 2 == 0);
    d.motor_locked = i % 7 == 6;
    const Model m(d);
    const StateVector x = random_state(rng);
    const double u = rng.uniform(-1.5, 1.5);
    const ImuReading once = imu(m, x, u);
    const ImuReading twice = imu_from_block_acceleration(m, x, kinematics(m, x).e1, block_acceleration(m, x, u));
    REQUIRE(std::memcmp(once.accel.data(), twice.accel.data(), sizeof(double) * 3) == 0);
    REQUIRE(std::memcmp(once.gyro.data(), twice.gyro.data(), sizeof(double) * 3) == 0);
    REQUIRE(std::memcmp(once.q_WI.coeffs().data(), twice.q_WI.coeffs().data(), sizeof(double) * 4) == 0);
  }
}

TEST_CASE("touchdown keeps the angular momentum about the contact point and matches the impulse solve",
          "[rolling_ball][touchdown]") {
  Rng rng(99);
  for (int i = 0; i < 500; ++i) {
    Design d = random_design(rng, i % 2 == 0);
    d.motor_locked = i % 5 == 4;
    const Model m(d);
    const StateVector pose = random_state(rng);
    const Eigen::Quaterniond q(pose[kQw], pose[kQx], pose[kQy], pose[kQz]);
    // SPEC §4 sampling: v ~ N(0, 0.5^2) horizontally, w and phidot ~ N(0, 1).
    const Vec3 v_O(rng.normal(0, 0.5), rng.normal(0, 0.5), 0.0);
    const Vec3 w(rng.normal(), rng.normal(), rng.normal());
    const double phidot = d.motor_locked ? 0.0 : rng.normal();
    const StateVector x =
        touchdown(m, pose.head<2>(), q, pose[kPhi], v_O, w, phidot);
    INFO("sample " << i);
    // Pose is untouched.
    REQUIRE((x.head<7>() - pose.head<7>()).norm() < 1e-15);
    // Angular momentum about C before (point-mass sums with the sampled velocities)...
    const MaxGeometry g = max_geometry(d, pose);
    const Vec3 Rez(0, 0, d.R);
    const double k = d.shell_inertia == ShellInertia::kThin ? 2.0 / 3.0 : 2.0 / 5.0;
    const Vec3 v_A = v_O + w.cross(g.p_OA), v_P = v_O + w.cross(g.p_OP) + phidot * g.t;
    const Vec3 K_before = d.m_s * Rez.cross(v_O) + k * d.m_s * d.R * d.R * w +
                          d.m_a * (Rez + g.p_OA).cross(v_A) + g.I_rod * w +
                          d.m_b * (Rez + g.p_OP).cross(v_P);
    // ... equals the rolling state's after, from the model and from point-mass sums.
    REQUIRE(rel_err(generalized_momentum(m, x).head<3>(), K_before) < kFormulationRel);
    REQUIRE(rel_err(max_momentum_about_contact(d, x), K_before) < kFormulationRel);
    // The impulse picture: J_C at C, hinge impulse without a component along the arm.
    const MaxImpulse imp = max_touchdown(d, pose, v_O, w, phidot);
    Vec4 red, ref;
    red << x.segment<3>(kWx), x[kPhidot];
    ref << imp.w_plus, imp.phidot_plus;
    REQUIRE(rel_err(red, ref) < kFormulationRel);
    // After the impulse the ball rolls: the maximal solve's v_O equals w x R e_z.
    REQUIRE((imp.v_O_plus - imp.w_plus.cross(Rez)).norm() < 1e-12);
    // Touching down in a state that already rolls changes nothing.
    const StateVector again = touchdown(m, pose.head<2>(), q, pose[kPhi],
                                        x.segment<3>(kWx).cross(Rez), x.segment<3>(kWx), x[kPhidot]);
    REQUIRE(rel_err(again.segment<4>(kWx), x.segment<4>(kWx)) < kFormulationRel);
  }
}

TEST_CASE("the stiffness screen: the LDL^T estimate is lambda to rounding, and the step is lambda's",
          "[rolling_ball]") {
  // stiffness_limited_step trusts the estimate only below (1 - 1e-6) of the limit, so the
  // two lambdas must agree far better than 1e-6; kRoundoffRel (1e-12) shows they do.
  Rng rng(16);
  double worst = 0.0;
  for (int i = 0; i < 4000; ++i) {
    Design d = random_design(rng, i % 2 == 0);
    if (i % 3 == 0) d.motor_damping = rng.uniform(0.0, 0.01);
    if (i % 5 == 0) d.m_b *= 0.01;  // light blocks: the stiff cases
    const Model m(d);
    const StateVector x = random_state(rng, 3.0, 10.0);
    const double exact = motor_rate_stiffness(m, x), estimate = motor_rate_stiffness_estimate(m, x);
    if (exact == 0.0) {
      REQUIRE(estimate == 0.0);
      continue;
    }
    worst = std::max(worst, std::abs(estimate - exact) / exact);
    REQUIRE(std::abs(estimate - exact) <= kRoundoffRel * exact);
    // The step: h, or limit / lambda with the exact lambda's bits.
    for (const double h : {0.001, 0.005, 0.01, 1.0 / exact, 0.02}) {
      const double limit = 1.0;
      const double want = exact * h > limit ? limit / exact : h;
      REQUIRE(stiffness_limited_step(m, x, h, limit) == want);
    }
  }
  WARN("worst relative difference of the stiffness estimate: " << worst);
}
