// Integrated behaviour: conservation laws, work-energy, rigid-ball special cases with
// known answers, sensors against finite differences, contact events, quaternion drift,
// CVODE against RK4, stop events.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <vector>

#include "common/error.hpp"
#include "dynamics/integrator.hpp"
#include "dynamics/model.hpp"
#include "tests/dynamics/dynamics_fixtures.hpp"
#include "tests/dynamics/maximal_coordinates.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;
using namespace fizzy::test;

namespace {

IntegratorOptions tight() {
  IntegratorOptions o;
  o.rtol = 1e-12;
  o.atol = 1e-14;
  o.monitor_contact = false;
  return o;
}

IntegratorOptions rk4(double h) {
  IntegratorOptions o;
  o.method = IntegrationMethod::kRk4;
  o.rk4_step = h;
  o.monitor_contact = false;
  return o;
}

// A design whose centre of mass sits at O when phi = pi (a = 0, r = b (m_a + m_b) / m_b),
// braked: the Chaplygin ball with an anisotropic inertia from the axle and block.
Design chaplygin_design() {
  Design d;
  d.m_s = 0.2;
  d.m_a = 0.1;
  d.m_b = 0.15;
  d.a = 0.0;
  d.b = 0.02;
  d.r = d.b * (d.m_a + d.m_b) / d.m_b;
  d.motor_locked = true;
  return d;
}

double vec_rel(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

}  // namespace

TEST_CASE("energy is conserved with u = 0 on random designs and states", "[integrator][energy]") {
  Rng rng(2024);
  double worst = 0.0;
  for (int trial = 0; trial < 12; ++trial) {
    const Model m(random_design(rng));  // ideal torque source, no damping
    Integrator sim(m, tight());
    sim.reset(random_state(rng, 2.0, 5.0));
    sim.set_control(0.0, 20.0);
    const double E0 = energy(m, sim.state());
    double drift = 0.0;
    for (int i = 1; i <= 200; ++i) {
      sim.advance(0.1 * i);
      drift = std::max(drift, std::abs(energy(m, sim.state()) - E0) / E0);
    }
    INFO("trial " << trial << " design " << design_to_json(m.design()).dump());
    REQUIRE(drift < kEnergyDriftRel);
    worst = std::max(worst, drift);
  }
  WARN("worst relative energy drift over 20 s: " << worst);
}

TEST_CASE("energy drift stays below 1e-9 on fast-spinning states", "[integrator][energy][slow]") {
  // |w| ~ 20 rad/s, phidot ~ 50 rad/s: phi makes hundreds of turns, which is what broke
  // the plain |y_i| error weights (docs/dynamics.md, Integrators).
  Rng rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Model m(random_design(rng));
    Integrator sim(m, tight());
    sim.reset(random_state(rng, 20.0, 30.0));
    sim.set_control(0.0, 20.0);
    const double E0 = energy(m, sim.state());
    double drift = 0.0;
    for (int i = 1; i <= 200; ++i) {
      sim.advance(0.1 * i);
      drift = std::max(drift, std::abs(energy(m, sim.state()) - E0) / E0);
    }
    INFO("trial " << trial);
    REQUIRE(drift < kEnergyDriftRel);
  }
}

TEST_CASE("work-energy balance with an ideal torque source: E(t) - E(0) = sum tau dphi",
          "[integrator][energy]") {
  // Under a zero-order hold an ideal source's torque is constant over each tick, so its
  // work there is exactly tau_k (phi(t_k+1) - phi(t_k)); no quadrature error enters.
  Rng rng(31);
  for (int trial = 0; trial < 4; ++trial) {
    // A tenth of the preset torque: the full 0.2 N m spins a light block to thousands of
    // rad/s in 20 s, which only makes the test slow.
    Design d = random_design(rng);
    d.tau_max = 0.02;
    const Model m(d);
    Integrator sim(m, tight());
    sim.reset(random_state(rng, 1.0, 1.0));
    const double E0 = energy(m, sim.state());
    double W = 0.0, throughput = 0.0, worst = 0.0;
    for (int k = 0; k < 200; ++k) {  // 20 s of 10 Hz commands
      const double u = rng.uniform(-1.0, 1.0);
      const double tau = m.design().tau_max * u;
      const double phi0 = sim.state()[kPhi];
      sim.set_control(u, 0.1 * (k + 1));
      sim.advance(0.1 * (k + 1));
      const double dW = tau * (sim.state()[kPhi] - phi0);
      W += dW;
      throughput += std::abs(dW);
      worst = std::max(worst, std::abs(energy(m, sim.state()) - E0 - W));
    }
    INFO("trial " << trial << ": work throughput " << throughput << " J");
    REQUIRE(throughput > 0.1 * E0);  // the motor really did work
    REQUIRE(worst < kWorkEnergyRel * throughput);
  }
}

TEST_CASE("work-energy balance with the DC motor and viscous damping", "[integrator][energy]") {
  // tau = tau_max (u - phidot/w0) - c phidot (inside the current limit, checked below):
  // the u-part works tau_max u dphi exactly per tick; the rest is -(tau_max/w0 + c) phidot^2,
  // integrated with the end-corrected trapezoid rule (error h^4/720 f'''' per unit time;
  // phidot relaxes in ~10 ms, so h = 0.1 ms) with f' = 2 phidot phiddot from the model.
  Design d = preset_design("original");
  d.motor_damping = 0.002;
  const Model m(d);
  Integrator sim(m, tight());
  Rng rng(5);
  sim.reset(random_state(rng, 1.0, 1.0));
  const double E0 = energy(m, sim.state());
  const double k_visc = d.tau_max / *d.no_load_speed + d.motor_damping;
  double W = 0.0, throughput = 0.0, worst = 0.0;
  constexpr int kSub = 1000;  // 0.1 ms samples per 0.1 s tick
  for (int k = 0; k < 50; ++k) {
    const double u = rng.uniform(-0.5, 0.5);
    sim.set_control(u, 0.1 * (k + 1));
    auto f_and_df = [&](const StateVector& x, double& f, double& df) {
      const double pd = x[kPhidot];
      REQUIRE(std::abs(u - pd / *d.no_load_speed) <= 1.0);  // no current limiting
      f = pd * pd;
      df = 2.0 * pd * accelerations(m, x, u).phi_ddot;
    };
    double f0, df0;
    f_and_df(sim.state(), f0, df0);
    const double phi0 = sim.state()[kPhi];
    for (int j = 1; j <= kSub; ++j) {
      const double h = 0.1 / kSub;
      sim.advance(0.1 * k + j * h);
      double f1, df1;
      f_and_df(sim.state(), f1, df1);
      const double dW = -k_visc * (0.5 * h * (f0 + f1) + h * h / 12.0 * (df0 - df1));
      W += dW;
      throughput += std::abs(dW);
      f0 = f1;
      df0 = df1;
    }
    const double dWu = d.tau_max * u * (sim.state()[kPhi] - phi0);
    W += dWu;
    throughput += std::abs(dWu);
    worst = std::max(worst, std::abs(energy(m, sim.state()) - E0 - W));
  }
  REQUIRE(throughput > 0.1 * E0);
  REQUIRE(worst < kWorkEnergyRel * throughput);
}

TEST_CASE("Chaplygin ball (COM at the centre) rolls straight about a principal axis",
          "[integrator][special]") {
  const Design d = chaplygin_design();
  const Model m(d);
  // Principal axes of the braked ball are e1, e2, e3 (a = 0, all masses in the e2-e3 plane
  // and on e2). Put each one along world x and spin about it.
  const Eigen::Quaterniond axes_to_x[3] = {
      Eigen::Quaterniond::Identity(),
      Eigen::Quaterniond(Eigen::AngleAxisd(-std::numbers::pi / 2, Vec3::UnitZ())),  // e2 -> x
      Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi / 2, Vec3::UnitY()))};  // e3 -> x
  for (int axis = 0; axis < 3; ++axis) {
    BallState s;
    s.q_WB = axes_to_x[axis];
    s.phi = std::numbers::pi;
    const double w0 = 4.0;
    s.w_WB_W = Vec3(w0, 0, 0);
    Integrator sim(m, tight());
    sim.reset(to_vector(s));
    sim.set_control(0.0, 5.0);
    sim.advance(5.0);
    const StateVector& x = sim.state();
    INFO("axis e" << axis + 1);
    // v_O = w x R e_z = -w0 R e_y: a straight line along -y at constant speed.
    CHECK(std::abs(x[kX]) < 1e-9);
    CHECK(x[kY] == Approx(-w0 * d.R * 5.0).epsilon(1e-9));
    CHECK((x.segment<3>(kWx) - s.w_WB_W).norm() < 1e-9 * w0);
  }
}

TEST_CASE("Chaplygin ball conserves energy and the angular momentum about the contact point",
          "[integrator][special]") {
  const Model m(chaplygin_design());
  Rng rng(17);
  for (int trial = 0; trial < 4; ++trial) {
    StateVector x0 = random_state(rng, 3.0, 0.0);
    x0[kPhi] = std::numbers::pi;
    Integrator sim(m, tight());
    sim.reset(x0);
    sim.set_control(0.0, 20.0);
    const double E0 = energy(m, sim.state());
    const Vec3 K0 = generalized_momentum(m, sim.state()).head<3>();
    double dE = 0.0, dK = 0.0, turn = 0.0;
    for (int i = 1; i <= 100; ++i) {
      sim.advance(0.2 * i);
      dE = std::max(dE, std::abs(energy(m, sim.state()) - E0) / E0);
      dK = std::max(dK, vec_rel(generalized_momentum(m, sim.state()).head<3>(), K0));
      turn = std::max(turn, vec_rel(sim.state().segment<3>(kWx), x0.segment<3>(kWx)));
    }
    INFO("trial " << trial);
    REQUIRE(dE < kEnergyDriftRel);
    REQUIRE(dK < kEnergyDriftRel);
    REQUIRE(turn > 0.05);  // w itself does change: the check above is not trivial
  }
}

TEST_CASE("small rocking of the rigid unbalanced ball has the analytic period",
          "[integrator][special]") {
  for (const char* name : {"original", "optimized"}) {
    Design d = preset_design(name);
    d.a = 0.0;  // e1 principal: the rocking about e1 stays planar
    d.motor_locked = true;
    const Model m(d);
    const double phi = 0.7;
    // COM in the body frame (all on the e2-e3 plane) and its distance l from O.
    const double M = d.m_s + d.m_a + d.m_b;
    const Vec3 g_B = (d.m_a * Vec3(0, d.b, 0) +
                      d.m_b * Vec3(0, d.b + d.r * std::cos(phi), d.r * std::sin(phi))) / M;
    const double l = g_B.norm();
    // Inertia about e1 through O, then through G (parallel axes).
    const double k = d.shell_inertia == ShellInertia::kThin ? 2.0 / 3.0 : 2.0 / 5.0;
    const Vec3 p_B(0, d.b + d.r * std::cos(phi), d.r * std::sin(phi));
    const double I_O = k * d.m_s * d.R * d.R + d.m_a * d.b * d.b +
                       d.m_a * 4.0 * (d.R * d.R - d.b * d.b) / 12.0 * 0.0 +  // rod: none about e1
                       d.m_b * (p_B.y() * p_B.y() + p_B.z() * p_B.z());
    const double I_G = I_O - M * l * l;
    const double T = 2.0 * std::numbers::pi *
                     std::sqrt((I_G + M * (d.R - l) * (d.R - l)) / (M * d.g * l));
    // Equilibrium: COM straight below O; tilt it by eps about e1 = world x.
    const double eps = 1e-3;
    BallState s;
    s.phi = phi;
    s.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(eps, Vec3::UnitX())) *
             Eigen::Quaterniond::FromTwoVectors(g_B, -Vec3::UnitZ());
    REQUIRE(std::abs(s.q_WB.toRotationMatrix().col(0).z()) < 1e-12);  // e1 horizontal
    // e1 must be along world x for the tilt to be about e1: rotate the yaw to make it so.
    const Vec3 e1 = s.q_WB.toRotationMatrix().col(0);
    s.q_WB = Eigen::Quaterniond::FromTwoVectors(e1, Vec3::UnitX()) * s.q_WB;
    Integrator sim(m, tight());
    sim.reset(to_vector(s));
    const double t_end = 5.2 * T;
    sim.set_control(0.0, t_end);
    // Zero crossings of w_x (the turning points of the rocking angle), linear interpolation.
    std::vector<double> crossings;
    double t_prev = 0.0, w_prev = 0.0;
    const double dt = T / 2000.0;
    for (double t = dt; t <= t_end; t += dt) {
      sim.advance(t);
      const double w = sim.state()[kWx];
      if (t_prev > 0.0 && (w_prev < 0.0) != (w < 0.0)) {
        crossings.push_back(t_prev + (t - t_prev) * w_prev / (w_prev - w));
      }
      t_prev = t;
      w_prev = w;
    }
    REQUIRE(crossings.size() >= 8);
    const double T_sim = 2.0 * (crossings.back() - crossings.front()) / (crossings.size() - 1);
    INFO(name << ": simulated " << T_sim << " s, analytic " << T << " s");
    REQUIRE(std::abs(T_sim - T) < kRockingPeriodRel * T);
    // The motion stayed a planar rocking: no yaw or sideways roll built up.
    REQUIRE(std::abs(sim.state()[kX]) < 1e-12);
  }
}

TEST_CASE("gyroscope, IMU quaternion and accelerometer agree with finite differences",
          "[integrator][sensors]") {
  Rng rng(12);
  for (int trial = 0; trial < 5; ++trial) {
    // DC motor: an ideal source would spin a light block to ~1e3 rad/s within the
    // window, where the h^2 truncation of the differences dominates.
    const Design d = random_design(rng, true);
    const Model m(d);
    Integrator sim(m, tight());
    sim.reset(random_state(rng, 2.0, 3.0));
    const double u = 0.6;
    sim.set_control(u, 1.0);
    const double h = 1e-5;
    for (double t_c : {0.3, 0.6, 0.9}) {
      sim.advance(t_c - h);
      const StateVector xm = sim.state();
      sim.advance(t_c);
      const StateVector x0 = sim.state();
      sim.advance(t_c + h);
      const StateVector xp = sim.state();
      const ImuReading r0 = imu(m, x0, u);
      const Eigen::Quaterniond qm = imu(m, xm, u).q_WI, qp = imu(m, xp, u).q_WI;
      // Body-frame rate from q_dot: w_I = 2 vec(q^-1 q_dot).
      const Eigen::Vector4d qdot = (qp.coeffs() - qm.coeffs()) / (2 * h);
      const Eigen::Quaterniond qd(qdot[3], qdot[0], qdot[1], qdot[2]);
      const Vec3 w_I_fd = 2.0 * (r0.q_WI.conjugate() * qd).vec();
      INFO("trial " << trial << " t " << t_c);
      REQUIRE(vec_rel(r0.gyro, w_I_fd) < kFiniteDiffRel);
      // The shell's world rate from its quaternion matches the state's w.
      const Eigen::Vector4d qbm = xm.segment<4>(kQw), qbp = xp.segment<4>(kQw);
      const Eigen::Vector4d qbd = (qbp - qbm) / (2 * h);
      const Eigen::Quaterniond qB(x0[kQw], x0[kQx], x0[kQy], x0[kQz]);
      const Vec3 w_W_fd = 2.0 * (Eigen::Quaterniond(qbd[0], qbd[1], qbd[2], qbd[3]) * qB.conjugate()).vec();
      REQUIRE(vec_rel(x0.segment<3>(kWx), w_W_fd) < kFiniteDiffRel);
      // Accelerometer: (dv_P/dt - g) in I, with v_P from point-mass kinematics.
      const Vec3 a_fd = (max_velocities(d, xp).v_P - max_velocities(d, xm).v_P) / (2 * h);
      const Vec3 f_I = r0.q_WI.conjugate() * (a_fd + Vec3(0, 0, d.g));
      REQUIRE(vec_rel(r0.accel, f_I) < kFiniteDiffRel);
    }
  }
}

TEST_CASE("a heavy block whirled by an ideal torque source lifts the ball off",
          "[integrator][contact]") {
  Design d;
  d.m_s = 0.05;
  d.m_a = 0.01;
  d.m_b = 0.3;
  d.a = 0.0;
  d.b = 0.02;
  d.r = 0.05;
  d.no_load_speed.reset();  // ideal source
  const Model m(d);
  for (auto method : {IntegrationMethod::kCvodeAdams, IntegrationMethod::kRk4}) {
    IntegratorOptions o;
    o.method = method;
    Integrator sim(m, o);
    BallState s;
    s.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(-std::numbers::pi / 2, Vec3::UnitX()));
    sim.reset(to_vector(s));
    sim.set_control(1.0, 3.0);
    sim.advance(3.0);
    const ContactEvents& ev = sim.contact_events();
    INFO(to_string(method));
    REQUIRE(ev.lift_off);
    REQUIRE(ev.lift_off_time > 0.0);
    REQUIRE(ev.lift_off_time < 3.0);
    REQUIRE(ev.min_normal <= 0.0);
    // The state at the recorded time really has N <= 0 (sub-tick accuracy for CVODE).
    if (method == IntegrationMethod::kCvodeAdams) {
      Integrator again(m, o);
      again.reset(to_vector(s));
      again.set_control(1.0, 3.0);
      again.advance(ev.lift_off_time);
      REQUIRE(contact_force(m, again.state(), 1.0).normal < 1e-6 * m.m_total() * d.g);
    }
    // reset() clears the record.
    sim.reset(to_vector(s));
    REQUIRE_FALSE(sim.contact_events().any());
  }
}

TEST_CASE("a passive roll of the original design stays on the floor", "[integrator][contact]") {
  const Model m(preset_design("original"));
  IntegratorOptions o;
  Integrator sim(m, o);
  BallState s;
  s.w_WB_W = Vec3(1.0, 2.0, 0.0);
  sim.reset(to_vector(s));
  sim.set_control(0.0, 10.0);
  sim.advance(10.0);
  REQUIRE_FALSE(sim.contact_events().any());
  REQUIRE(sim.contact_events().min_normal > 0.0);
}

TEST_CASE("the DC motor bounds phidot by its no-load speed; the ideal source does not",
          "[integrator][motor]") {
  Design d = preset_design("original");
  const double w0 = *d.no_load_speed;
  auto max_rate = [](const Design& des, int n_centis) {
    const Model m(des);
    IntegratorOptions o;
    o.monitor_contact = false;
    Integrator sim(m, o);
    sim.reset(to_vector(BallState{}));
    sim.set_control(1.0, 0.01 * n_centis);
    double top = 0.0;
    for (int i = 1; i <= n_centis; ++i) {
      sim.advance(0.01 * i);
      top = std::max(top, std::abs(sim.state()[kPhidot]));
    }
    return top;
  };
  const double dc = max_rate(d, 1000);  // 10 s
  d.no_load_speed.reset();
  const double ideal = max_rate(d, 200);  // 2 s
  INFO("max |phidot|: DC " << dc << ", ideal " << ideal << " rad/s");
  // Gravity on the block (moment up to m_b g r) can drive it past w0 until the back-EMF
  // brake tau_max (phidot/w0 - 1) balances it: phidot <= w0 (1 + m_b g r / tau_max),
  // plus a 10% allowance for the shell's reaction.
  REQUIRE(dc < 1.1 * w0 * (1.0 + d.m_b * d.g * d.r / d.tau_max));
  REQUIRE(dc > 0.5 * w0);
  REQUIRE(ideal > 5.0 * w0);
}

TEST_CASE("the quaternion stays on the unit sphere", "[integrator]") {
  Rng rng(21);
  const Model m(random_design(rng));
  const StateVector x0 = random_state(rng, 3.0, 5.0);
  for (auto opts : {tight(), rk4(0.005), IntegratorOptions{}}) {
    Integrator sim(m, opts);
    sim.reset(x0);
    for (int k = 0; k < 200; ++k) {  // 20 s of 10 Hz ticks, restarts at each
      sim.set_control(std::sin(0.3 * k), 0.1 * (k + 1));
      sim.advance(0.1 * (k + 1));
      REQUIRE(std::abs(sim.state().segment<4>(kQw).norm() - 1.0) < kQuatNorm);
    }
  }
}

TEST_CASE("RK4 converges at fourth order to the CVODE solution", "[integrator][rk4]") {
  const Model m(preset_design("original"));
  Rng rng(77);
  const StateVector x0 = random_state(rng, 1.0, 2.0);
  // |u| <= 0.4 keeps the DC motor inside its current limit, whose kink in tau(phidot)
  // would cost RK4 an order wherever a step straddles it.
  std::vector<double> u(20);
  for (double& ui : u) ui = rng.uniform(-0.4, 0.4);
  auto run = [&](const IntegratorOptions& o) {
    Integrator sim(m, o);
    sim.reset(x0);
    for (int k = 0; k < 20; ++k) {
      sim.set_control(u[k], 0.1 * (k + 1));
      sim.advance(0.1 * (k + 1));
    }
    return StateVector(sim.state());
  };
  const StateVector ref = run(tight());
  auto err = [&](const StateVector& x) {
    return (x.segment<9>(kQw) - ref.segment<9>(kQw)).norm();  // pose-free part + angles
  };
  // The DC motor's back-EMF relaxes phidot in ~10 ms (M_pp w0 / tau_max), so the
  // asymptotic fourth-order regime starts below the 5-10 ms bulk steps.
  const double e1 = err(run(rk4(0.005))), e2 = err(run(rk4(0.0025))),
               e3 = err(run(rk4(0.00125)));
  const double p1 = std::log2(e1 / e2), p2 = std::log2(e2 / e3);
  INFO("RK4 errors " << e1 << " " << e2 << " " << e3 << ", orders " << p1 << " " << p2);
  REQUIRE(p1 > kRk4OrderMin);
  REQUIRE(p1 < kRk4OrderMax);
  REQUIRE(p2 > kRk4OrderMin);
  REQUIRE(p2 < kRk4OrderMax);
  // And CVODE at its bulk tolerance lands close to the reference.
  IntegratorOptions loose;
  loose.monitor_contact = false;
  REQUIRE(err(run(loose)) < 1e-4);
}

TEST_CASE("stop events: CVODE lands on the root, RK4 locates it inside the step",
          "[integrator][rk4][events]") {
  const Model m(preset_design("original"));
  BallState s;
  s.w_WB_W = Vec3(0.0, 5.0, 0.0);  // rolls towards +x at about 0.5 m/s
  const double x_goal = 0.3;
  const StopFunction stop = [&](const StateVector& x) { return x_goal - x[kX]; };
  Integrator cv(m, tight());
  cv.reset(to_vector(s));
  cv.set_control(0.2, 5.0);
  REQUIRE(cv.advance(5.0, &stop));
  REQUIRE(std::abs(stop(cv.state())) < 1e-10);
  const double t_cv = cv.time();
  REQUIRE(t_cv > 0.1);
  REQUIRE(t_cv < 5.0);
  for (double h : {0.005, 0.01}) {
    IntegratorOptions o = rk4(h);
    Integrator r(m, o);
    r.reset(to_vector(s));
    r.set_control(0.2, 5.0);
    REQUIRE(r.advance(5.0, &stop));
    INFO("h " << h << ": RK4 " << r.time() << " s, CVODE " << t_cv << " s");
    REQUIRE(std::abs(r.time() - t_cv) < kEventTimeRk4 * (h / 0.005) * (h / 0.005) * (h / 0.005) * (h / 0.005));
    REQUIRE(std::abs(stop(r.state())) < 1e-8);
    // Integration continues past the event when asked to.
    REQUIRE_FALSE(r.advance(5.0));
    REQUIRE(r.time() == Approx(5.0));
  }
}

TEST_CASE("integrator options and the hold interval are checked", "[integrator]") {
  const Model m(preset_design("original"));
  IntegratorOptions o;
  std::string why;
  o.rtol = 0.0;
  REQUIRE_FALSE(o.IsValid(&why));
  REQUIRE_THAT(why, Catch::Contains("rtol"));
  REQUIRE_THROWS_AS(Integrator(m, o), InputError);
  o = IntegratorOptions{};
  o.rk4_step = 0.5;
  REQUIRE_FALSE(o.IsValid(&why));
  REQUIRE_THAT(why, Catch::Contains("rk4_step"));
  Integrator sim(m, IntegratorOptions{});
  sim.reset(to_vector(BallState{}));
  sim.set_control(0.5, 0.1);
  REQUIRE_THROWS_AS(sim.advance(0.2), std::invalid_argument);
  sim.advance(0.1);
  REQUIRE(sim.time() == 0.1);
  REQUIRE_THROWS_AS(sim.set_control(0.0, 0.05), std::invalid_argument);
  REQUIRE(parse_integration_method("rk4") == IntegrationMethod::kRk4);
  REQUIRE_THROWS_AS(parse_integration_method("euler"), InputError);
}
