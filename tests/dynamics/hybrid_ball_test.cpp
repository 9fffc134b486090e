// The hybrid contact model (dynamics/hybrid_ball.hpp): the free-body equations against the
// reduced model and against the maximal-coordinate formulation in every mode; rolling runs
// equal the rolling model; flight, frictionless sliding, energy balance with slip and
// impacts; the impact law; consistent slip start; RK4 events against CVODE; Painleve.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "dynamics/hybrid_ball.hpp"
#include "dynamics/integrator.hpp"
#include "dynamics/model.hpp"
#include "tests/dynamics/dynamics_fixtures.hpp"
#include "tests/dynamics/maximal_coordinates.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;
using namespace fizzy::test;

namespace {

HybridOptions tight_hybrid() {
  HybridOptions o;
  o.integrator.rtol = 1e-12;
  o.integrator.atol = 1e-14;
  return o;
}

HybridOptions rk4_hybrid(double h) {
  HybridOptions o;
  o.integrator.method = IntegrationMethod::kRk4;
  o.integrator.rk4_step = h;
  return o;
}

// A random hybrid state: pose and speeds from random_state, plus a centre velocity.
HybridVector random_hybrid(Rng& rng, const Model& m, double v_scale, double z = -1.0) {
  HybridVector x = hybrid_from_rolling(m, random_state(rng));
  x[kVx] = v_scale * rng.normal();
  x[kVy] = v_scale * rng.normal();
  x[kVz] = 0.0;
  if (z > 0) {
    x[kZ] = z;
    x[kVz] = v_scale * rng.normal();
  }
  return x;
}

// Angular momentum of the whole ball about the contact point C = O - R e_z.
Vec3 momentum_about_contact(const Model& m, const HybridVector& x) {
  const Vec3 p_G_rel = hybrid_com(m, x) - Vec3(x[kX], x[kY], x[kZ] - m.design().R);
  return hybrid_angular_momentum_about_com(m, x) +
         m.m_total() * p_G_rel.cross(hybrid_com_velocity(m, x));
}

double rel(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

// A heavy block far out on a light shell, ideal torque source: poses with (G n)_z <= 0
// for some slip direction exist (the Painleve tests).
Design heavy_block_design() {
  Design d = preset_design("original");
  d.m_s = 0.05;
  d.m_a = 0.01;
  d.m_b = 0.3;
  d.a = 0.0;
  d.b = 0.045;
  d.r = 0.05;
  d.no_load_speed.reset();
  return d;
}
// The body the rolling quick search found (docs/validation/found_quick_design.json): a light
// shell and a heavy block on a short arm, where the hybrid RK4's hard cases were met.
Design found_quick_design() {
  return design_from_json(nlohmann::json{
      {"R", 0.1}, {"a", 0.0034916028712456792}, {"b", 0.006639893085677792}, {"g", 9.81},
      {"m_a", 0.02744869818939226}, {"m_b", 0.2801633658916852}, {"m_s", 0.064168074163812}, {"mu", 1.0},
      {"no_load_speed", 20.0}, {"r", 0.046442825856160025}, {"shell_inertia", "solid"}, {"tau_max", 0.2}});
}
}  // namespace

TEST_CASE("the free-body equations restricted to rolling are the reduced model",
          "[hybrid][formulation]") {
  Rng rng(15);
  double worst_M = 0, worst_acc = 0, worst_F = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Design d = random_design(rng, trial % 2 == 0);
    const Model m(d);
    const StateVector x = random_state(rng);
    const double u = rng.uniform(-1, 1);
    const HybridVector h = hybrid_from_rolling(m, x);
    Mat7 Mf;
    Vec7 ff;
    free_mass_matrix_and_force(m, h, u, Mf, ff);
    // nu_f = S nu_r with v_O = w x R e_z = -R [e_z]x w.
    Eigen::Matrix<double, 7, 4> S = Eigen::Matrix<double, 7, 4>::Zero();
    S.block<3, 3>(0, 0) = -d.R * skew(Vec3::UnitZ());
    S.block<3, 3>(3, 0).setIdentity();
    S(6, 3) = 1.0;
    const Kinematics k = kinematics(m, x);
    Mat4 Mr;
    Vec4 fr;
    mass_matrix_and_force(m, k, Mr, fr);
    worst_M = std::max(worst_M, (S.transpose() * Mf * S - Mr).norm() / Mr.norm());
    // The rolling constraint J nu' = 0 with multiplier F: [M -J^T; J 0] [nu'; F] = [f; 0].
    const auto J = contact_jacobian(m);
    Eigen::Matrix<double, 10, 10> K = Eigen::Matrix<double, 10, 10>::Zero();
    K.topLeftCorner<7, 7>() = Mf;
    K.block<7, 3>(0, 7) = -J.transpose();
    K.block<3, 7>(7, 0) = J;
    Eigen::Matrix<double, 10, 1> rhs = Eigen::Matrix<double, 10, 1>::Zero();
    rhs.head<7>() = ff;
    const Eigen::Matrix<double, 10, 1> sol = K.fullPivLu().solve(rhs);
    const Accelerations acc = accelerations(m, x, u);
    Vec4 nur;
    nur << acc.w_dot, acc.phi_ddot;
    worst_acc = std::max(worst_acc, rel(Vec4(sol[3], sol[4], sol[5], sol[6]), nur));
    const ContactForce cf = contact_force(m, x, u);
    worst_F = std::max(worst_F, rel(sol.tail<3>(), cf.F_C));
  }
  INFO("M " << worst_M << "  accelerations " << worst_acc << "  contact force " << worst_F);
  CHECK(worst_M < kFormulationRel);
  CHECK(worst_acc < kFormulationRel);
  CHECK(worst_F < kFormulationRel);
}

TEST_CASE("sliding and flight agree with the maximal-coordinate formulation",
          "[hybrid][formulation]") {
  Rng rng(1515);
  double worst = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Design d = random_design(rng, trial % 2 == 0);
    d.mu = rng.uniform(0.0, 1.2);
    d.motor_locked = trial % 7 == 3;
    const Model m(d);
    for (ContactMode mode : {ContactMode::kSliding, ContactMode::kFlight}) {
      const HybridVector x = random_hybrid(rng, m, 1.0, mode == ContactMode::kFlight ? 0.5 : -1);
      const double u = rng.uniform(-1, 1);
      const Vec2 hint = Vec2(rng.normal(), rng.normal()).normalized();
      HybridVector xd;
      HybridContact c;
      hybrid_derivative(m, x, u, mode, hint, xd, &c);
      const Vec2 dir = c.slip_dir;
      const MaxSolution ref = max_accelerations_mode(d, x.head<11>(), c.tau,
                                                     mode == ContactMode::kSliding ? 1 : 2, dir);
      Eigen::Matrix<double, 10, 1> a, b;
      a << xd.segment<3>(kWx), xd[kPhidot], xd.segment<3>(kVx), c.F_C;
      b << ref.w_dot, ref.phi_ddot, ref.a_O, ref.F_C;
      // Scale: the largest of accelerations (1/s^2 m) and forces over the total weight.
      const double scale = std::max({b.head<7>().norm(), ref.F_C.norm() / m.m_total(), d.g});
      Eigen::Matrix<double, 10, 1> diff = a - b;
      diff.tail<3>() /= m.m_total();
      worst = std::max(worst, diff.norm() / scale);
    }
  }
  INFO("worst relative difference " << worst);
  CHECK(worst < kFormulationRel);
}

TEST_CASE("while no transition fires, hybrid equals the rolling model", "[hybrid][rolling]") {
  const Model m(preset_design("original"));
  Rng rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    const StateVector x0 = random_state(rng, 0.5, 1.0);
    std::vector<double> us;
    for (int i = 0; i < 10; ++i) us.push_back(rng.uniform(-0.3, 0.3));
    for (const bool use_rk4 : {true, false}) {
      IntegratorOptions io;
      if (use_rk4) {
        io.method = IntegrationMethod::kRk4;
        io.rk4_step = 0.01;
      } else {
        io.rtol = 1e-10;
        io.atol = 1e-12;
      }
      HybridOptions ho;
      ho.integrator = io;
      Integrator rolling(m, io);
      HybridIntegrator hybrid(m, ho);
      rolling.reset(x0);
      hybrid.reset(x0);
      for (int i = 0; i < 10; ++i) {
        const double t1 = 0.1 * (i + 1);
        rolling.set_control(us[i], t1);
        hybrid.set_control(us[i], t1);
        rolling.advance(t1);
        hybrid.advance(t1);
      }
      REQUIRE(hybrid.contact_events().transitions == 0);
      REQUIRE(!rolling.contact_events().any());
      CHECK(hybrid.mode() == ContactMode::kRolling);
      CHECK(hybrid.contact_events().time_rolling == Approx(1.0).margin(1e-12));
      const double diff = rel(hybrid.state(), rolling.state());
      INFO((use_rk4 ? "rk4 " : "cvode ") << diff);
      // RK4: the same arithmetic on the same numbers. CVODE: the extra components change
      // the step sequence, so the runs agree to the tolerance.
      CHECK(diff <= (use_rk4 ? kRoundoffRel : 1e-8));
    }
  }
}

TEST_CASE("flight: the centre of mass falls on a parabola and H_G is conserved",
          "[hybrid][flight]") {
  Rng rng(99);
  for (int trial = 0; trial < 10; ++trial) {
    Design d = random_design(rng, trial % 2 == 1);
    const Model m(d);
    HybridVector x0 = random_hybrid(rng, m, 0.5, 2.0);
    x0[kVz] = std::abs(x0[kVz]);
    HybridIntegrator sim(m, tight_hybrid());
    sim.reset_hybrid(x0, ContactMode::kFlight);
    const Vec3 G0 = hybrid_com(m, x0), V0 = hybrid_com_velocity(m, x0);
    const Vec3 H0 = hybrid_angular_momentum_about_com(m, x0);
    const double u = rng.uniform(-1, 1);  // the motor torque is internal
    sim.set_control(u, 0.4);
    sim.advance(0.4);
    REQUIRE(sim.mode() == ContactMode::kFlight);
    const HybridVector& x = sim.hybrid_state();
    const double t = 0.4;
    const Vec3 G_exact = G0 + V0 * t + Vec3(0, 0, -0.5 * d.g * t * t);
    CHECK((hybrid_com(m, x) - G_exact).norm() < kHybridInvariantRel * 1.0);  // scale 1 m
    CHECK((hybrid_angular_momentum_about_com(m, x) - H0).norm() <=
          kHybridInvariantRel * std::max(1e-3, H0.norm()));
    // Energy: the motor's work only.
    CHECK(hybrid_energy(m, x) - hybrid_energy(m, x0) ==
          Approx(x[kWorkMotor]).margin(kHybridInvariantRel * std::max(1.0, std::abs(x[kWorkMotor]))));
  }
}

TEST_CASE("on a frictionless floor the horizontal momentum is conserved in every mode",
          "[hybrid][sliding]") {
  Rng rng(4242);
  long transitions = 0;
  for (int trial = 0; trial < 8; ++trial) {
    Design d = random_design(rng, false);
    d.mu = 0.0;
    const Model m(d);
    const HybridVector x0 = random_hybrid(rng, m, 0.5);
    HybridIntegrator sim(m, tight_hybrid());
    sim.reset_hybrid(x0, ContactMode::kSliding);
    const Vec2 p0 = m.m_total() * hybrid_com_velocity(m, sim.hybrid_state()).head<2>();
    const double E0 = hybrid_energy(m, sim.hybrid_state());
    for (int i = 0; i < 10; ++i) {
      sim.set_control(rng.uniform(-1, 1), 0.1 * (i + 1));
      sim.advance(0.1 * (i + 1));
    }
    const HybridVector& x = sim.hybrid_state();
    transitions += sim.contact_events().transitions;
    const Vec2 p = m.m_total() * hybrid_com_velocity(m, x).head<2>();
    CHECK((p - p0).norm() < kHybridInvariantRel * std::max(p0.norm(), m.m_total() * 1.0));
    CHECK(x[kWorkLost] >= -1e-15);
    CHECK(hybrid_energy(m, x) - E0 ==
          Approx(x[kWorkMotor] - x[kWorkLost]).margin(kHybridInvariantRel * std::max(1.0, std::abs(x[kWorkMotor]))));
  }
  INFO("transitions " << transitions);
}

TEST_CASE("with friction, E(t) - E(0) = motor work - dissipated work, dissipation >= 0",
          "[hybrid][energy]") {
  Rng rng(31337);
  long slipping_runs = 0, flying_runs = 0, impacts = 0;
  double worst = 0;
  for (int trial = 0; trial < 16; ++trial) {
    Design d = random_design(rng, trial % 2 == 0);
    d.mu = rng.uniform(0.05, 1.0);
    d.restitution = trial % 3 == 0 ? rng.uniform(0.0, 1.0) : 0.0;
    const Model m(d);
    const StateVector x0 = random_state(rng, 4.0, 10.0);
    HybridIntegrator sim(m, tight_hybrid());
    sim.reset(x0);
    const double E0 = hybrid_energy(m, sim.hybrid_state());
    double lost_prev = sim.hybrid_state()[kWorkLost];
    for (int i = 0; i < 10; ++i) {
      sim.set_control(rng.uniform(-1, 1), 0.1 * (i + 1));
      sim.advance(0.1 * (i + 1));
      const HybridVector& x = sim.hybrid_state();
      CHECK(x[kWorkLost] >= lost_prev - 1e-12);  // dissipation never negative
      lost_prev = x[kWorkLost];
      const double balance = hybrid_energy(m, x) - E0 - (x[kWorkMotor] - x[kWorkLost]);
      worst = std::max(worst, std::abs(balance) / std::max(1.0, E0));
    }
    const ContactEvents& ev = sim.contact_events();
    slipping_runs += ev.time_sliding > 0;
    flying_runs += ev.time_flight > 0;
    impacts += ev.impacts;
    CHECK(ev.time_rolling + ev.time_sliding + ev.time_flight == Approx(1.0).margin(1e-9));
  }
  INFO("worst balance " << worst << "; runs with slip " << slipping_runs << ", flight "
                        << flying_runs << ", impacts " << impacts);
  CHECK(worst < kWorkEnergyRel);
  CHECK(slipping_runs >= 4);  // the test exercises slip phases ...
  CHECK(impacts >= 1);        // ... and impacts
}

TEST_CASE("impact: impulse at C only, cone, no approach after, no energy gain",
          "[hybrid][impact]") {
  Rng rng(777);
  int sticks = 0, slides = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Design d = random_design(rng, trial % 2 == 0);
    d.mu = rng.uniform(0.0, 1.5);
    const double e = trial % 4 == 0 ? 0.0 : rng.uniform(0.0, 1.0);
    const Model m(d);
    HybridVector x = random_hybrid(rng, m, 1.0, d.R);
    x[kVz] = -std::abs(x[kVz]) - 0.01;  // approaching at the contact (v_C,z = v_O,z)
    const HybridVector before = x;
    const Vec3 L_C0 = momentum_about_contact(m, before);
    Mat7 M0;
    Vec7 f0;
    free_mass_matrix_and_force(m, before, 0.0, M0, f0);
    const double p_phi0 = (M0 * free_speeds(before))[6];
    const Vec3 v_minus = slip_velocity(m, before);
    const ImpactResult r = apply_impact(m, x, e);
    const Vec3 v_plus = slip_velocity(m, x);
    const double scale = std::max(1.0, L_C0.norm());
    CHECK((momentum_about_contact(m, x) - L_C0).norm() <= 1e-12 * scale);  // impulse at C
    Mat7 M1;
    Vec7 f1;
    free_mass_matrix_and_force(m, x, 0.0, M1, f1);
    CHECK((M1 * free_speeds(x))[6] == Approx(p_phi0).margin(1e-12));  // no hinge impulse along t
    CHECK(v_plus.z() >= -1e-12);
    CHECK(v_plus.z() == Approx(-e * v_minus.z()).margin(1e-12));
    CHECK(r.impulse.z() >= 0.0);
    CHECK(r.impulse.head<2>().norm() <= d.mu * r.impulse.z() * (1 + 1e-9) + 1e-15);
    CHECK(r.energy_loss >= -1e-12 * std::max(1.0, hybrid_kinetic_energy(m, before)));
    if (r.stick) {
      ++sticks;
      CHECK((v_plus.head<2>() + e * v_minus.head<2>()).norm() < 1e-12);
      if (e == 0.0) {  // the plastic stick is the touchdown projection
        const BallState s = from_vector(before.head<11>());
        const StateVector xr = touchdown(m, s.p_WO, s.q_WB, s.phi,
                                         Vec3(before[kVx], before[kVy], before[kVz]), s.w_WB_W,
                                         s.phidot);
        CHECK(rel(x.segment<4>(kWx), xr.segment<4>(kWx)) < 1e-10);
      }
    } else {
      ++slides;  // the tangential xi is opposite to the friction impulse
      const Vec2 xi = v_plus.head<2>() + e * v_minus.head<2>();
      const Vec2 Pt = r.impulse.head<2>();
      CHECK(xi.x() * Pt.y() - xi.y() * Pt.x() == Approx(0).margin(1e-9 * xi.norm() * Pt.norm()));
      CHECK(xi.dot(Pt) <= 1e-12);
    }
  }
  INFO("sticks " << sticks << ", slides " << slides);
  CHECK(sticks > 100);
  CHECK(slides > 100);
}

TEST_CASE("rolling turns to sliding in the consistent slip direction", "[hybrid][sliding]") {
  Rng rng(2718);
  int checked = 0;
  for (int trial = 0; trial < 400 && checked < 10; ++trial) {
    Design d = random_design(rng, false);
    d.mu = 0.05;
    const Model m(d);
    const StateVector x0 = random_state(rng, 2.0, 5.0);
    const double u = rng.uniform(-1, 1);
    const ContactForce cf = contact_force(m, x0, u);
    if (!(cf.normal > 0.0 && cf.friction_ratio > 1.0)) continue;
    HybridIntegrator sim(m, tight_hybrid());
    sim.set_control(u, 1e9);
    sim.reset(x0);
    sim.set_control(u, 1e-4);
    if (sim.mode() != ContactMode::kSliding) continue;  // e.g. Painleve: stays rolling
    ++checked;
    // Starting from zero slip, the slip speed grows along a direction d with friction
    // -mu N d: after a short time, v_C / |v_C| = d to first order.
    const HybridContact c0 = sim.contact();
    sim.advance(1e-4);
    const HybridContact c1 = sim.contact();
    if (sim.mode() != ContactMode::kSliding) continue;
    const Vec2 dir = c1.slip.head<2>().normalized();
    CHECK((dir - c0.slip_dir).norm() < 2e-3);
    CHECK(c1.slip.head<2>().norm() > 0);
  }
  CHECK(checked >= 5);
}

TEST_CASE("RK4 locates the lift-off and touchdown events CVODE finds", "[hybrid][events]") {
  // The heavy block whirled by an ideal source lifts the ball off the floor.
  Design d = preset_design("original");
  d.no_load_speed.reset();
  d.m_b = 0.3;
  const Model m(d);
  BallState s;
  s.phidot = 40.0;
  const StateVector x0 = to_vector(s);
  HybridIntegrator cv(m, tight_hybrid());
  HybridIntegrator rk(m, rk4_hybrid(0.001));
  for (HybridIntegrator* sim : {&cv, &rk}) {
    sim->reset(x0);
    sim->set_control(1.0, 1.0);
    sim->advance(1.0);
  }
  const ContactEvents& a = cv.contact_events();
  const ContactEvents& b = rk.contact_events();
  INFO("lift-off cvode " << a.lift_off_time << " rk4 " << b.lift_off_time << "; impacts "
                         << a.impacts << " / " << b.impacts);
  REQUIRE(a.lift_off);
  REQUIRE(b.lift_off);
  CHECK(std::abs(a.lift_off_time - b.lift_off_time) < 1e-5);
  CHECK(a.impacts >= 1);
  CHECK(a.time_flight == Approx(b.time_flight).margin(2e-3));
}

TEST_CASE("Painleve configurations at the friction limit are detected and flagged",
          "[hybrid][painleve]") {
  // A heavy block far out on a light shell at mu = 1: about a fifth of random poses have a
  // direction d with (G n)_z <= 0.
  Design d = heavy_block_design();
  d.mu = 1.0;
  const Model m(d);
  const HybridOptions opts = tight_hybrid();
  Rng rng(1899);
  int flagged = 0, sliding = 0;
  for (int trial = 0; trial < 3000 && (flagged < 5 || sliding < 5); ++trial) {
    const StateVector x0 = random_state(rng, 3.0, 20.0);
    const double u = rng.uniform(-1, 1);
    const ContactForce cf = contact_force(m, x0, u);
    if (!(cf.normal > 0.0 && cf.friction_ratio > 1.0)) continue;
    // Brute force over the friction circle: consistent sliding starts
    // (slip acceleration xi_t parallel to d, xi_t . d >= 0, N >= 0, (G n)_z > margin).
    const HybridVector h = hybrid_from_rolling(m, x0);
    Mat7 M;
    Vec7 f;
    free_mass_matrix_and_force(m, h, u, M, f);
    const auto J = contact_jacobian(m);
    const Mat3 G = J * M.fullPivLu().solve(J.transpose());
    const Vec3 b = J * M.fullPivLu().solve(f);
    std::vector<Vec2> consistent;
    constexpr int kGrid = 7200;
    auto cross_at = [&](double th, double* D, double* N, double* lam) {
      const Vec2 dd(std::cos(th), std::sin(th));
      const Vec3 n(-dd.x(), -dd.y(), 1.0);
      const Vec3 Gn = G * n;
      *D = Gn.z() / G(2, 2);
      *N = -b.z() / Gn.z();
      const Vec2 xi = b.head<2>() + *N * Gn.head<2>();
      *lam = xi.dot(dd);
      return xi.x() * dd.y() - xi.y() * dd.x();
    };
    double D0, N0, l0;
    double h0 = cross_at(0.0, &D0, &N0, &l0);
    for (int i = 1; i <= kGrid; ++i) {
      const double th = 2 * std::numbers::pi * i / kGrid;
      double D1, N1, l1;
      const double h1 = cross_at(th, &D1, &N1, &l1);
      if ((h0 <= 0) != (h1 <= 0) && D0 > opts.painleve_margin && D1 > opts.painleve_margin &&
          N1 >= 0 && l1 >= 0) {
        consistent.emplace_back(std::cos(th), std::sin(th));
      }
      h0 = h1;
      D0 = D1;
    }
    HybridIntegrator sim(m, opts);
    sim.set_control(u, 1e9);
    sim.reset(x0);
    if (consistent.empty()) {
      ++flagged;
      CHECK(sim.contact_events().painleve);
      CHECK(sim.mode() == ContactMode::kRolling);  // the documented resolution
    } else if (sim.mode() == ContactMode::kSliding) {
      ++sliding;
      double best = 1e9;
      for (const Vec2& c : consistent) best = std::min(best, (c - sim.contact().slip_dir).norm());
      CHECK(best < 2e-3);  // the solver's direction is one the brute force finds
    }
  }
  INFO("flagged " << flagged << ", sliding " << sliding);
  CHECK(flagged >= 5);
  CHECK(sliding >= 5);
}

namespace {
// The Delassus matrix G = J M_f^-1 J^T and the free slip acceleration b = J M_f^-1 f_f,
// by a full-pivoting LU (the simulator uses a Cholesky factor): the tests' own route.
void delassus_brute(const Model& m, const HybridVector& h, double u, Mat3& G, Vec3& b) {
  Mat7 M;
  Vec7 f;
  free_mass_matrix_and_force(m, h, u, M, f);
  const auto J = contact_jacobian(m);
  const auto lu = M.fullPivLu();
  G = J * lu.solve(J.transpose());
  b = J * lu.solve(f);
}
}  // namespace

TEST_CASE("Painleve in sliding: detection flips exactly where (G n)_z crosses zero",
          "[hybrid][painleve]") {
  // In sliding along d, n = e_z - mu d and
  //   D = (G n)_z / G_zz = 1 - mu g.d,   g = (G_zx, G_zy) / G_zz,
  // so D <= 0 (no or two consistent normal forces) for some d iff mu |g| >= 1: at
  // mu* = 1/|g| along d* = g/|g|, or at mu > mu* within the angle cos a = 1/(mu |g|) of d*.
  // G depends on the pose only, so a pose with |g| > 1 and the slip direction give a
  // state whose denominator crosses zero as mu or d is moved.
  Design d = heavy_block_design();
  const HybridOptions opts = rk4_hybrid(1e-3);
  Rng rng(2026);
  HybridVector h;
  Vec2 g;
  Mat3 G;
  Vec3 b;
  bool found = false;
  for (int i = 0; i < 2000 && !found; ++i) {
    h = hybrid_from_rolling(Model(d), random_state(rng));
    delassus_brute(Model(d), h, 0.0, G, b);
    g = G.row(2).head<2>().transpose() / G(2, 2);
    found = g.norm() > 1.1 && g.norm() < 3.0;
  }
  REQUIRE(found);
  const double mu_star = 1.0 / g.norm();
  const Vec2 d_star = g.normalized();
  // Slip of 5 cm/s along a direction d: v_O = v_C - R e_z x w.
  auto sliding_along = [&](const Vec2& dir) {
    HybridVector s = h;
    const Vec3 w(h[kWx], h[kWy], h[kWz]);
    const Vec3 v = Vec3(0.05 * dir.x(), 0.05 * dir.y(), 0.0) - d.R * Vec3::UnitZ().cross(w);
    s[kVx] = v.x();
    s[kVy] = v.y();
    s[kVz] = 0.0;
    return s;
  };
  // What the model does at D <= margin (docs/dynamics.md §12): flight when the free normal
  // acceleration of C is upward (b_z >= 0), else an impulsive stick onto rolling.
  const ContactMode resolution = b.z() >= 0.0 ? ContactMode::kFlight : ContactMode::kRolling;
  auto run = [&](double mu, const Vec2& dir, double expected_D) {
    Design dm = d;
    dm.mu = mu;
    const Model m(dm);
    const HybridVector s = sliding_along(dir);
    HybridVector xd;
    HybridContact c;
    hybrid_derivative(m, s, 0.0, ContactMode::kSliding, dir, xd, &c);
    CHECK(std::abs(c.painleve_denominator - expected_D) <= kFormulationRel * 10.0);
    CHECK((c.slip_dir - dir).norm() <= kRoundoffRel * 10.0);
    HybridIntegrator sim(m, opts);
    sim.set_control(0.0, 1e9);
    sim.reset_hybrid(s, ContactMode::kSliding);
    return std::make_pair(sim.contact_events(), sim.mode());
  };
  INFO("|g| = " << g.norm() << ", b_z = " << b.z());
  // Across mu* along d*: D = 1 - mu/mu*.
  for (const double f : {0.98, 0.995}) {
    const auto [ev, mode] = run(f * mu_star, d_star, 1.0 - f);
    CHECK_FALSE(ev.painleve);
  }
  for (const double f : {1.005, 1.02, 1.5}) {
    const auto [ev, mode] = run(f * mu_star, d_star, 1.0 - f);
    CHECK(ev.painleve);
    CHECK(ev.painleve_time == 0.0);
    CHECK(mode == resolution);
  }
  // Across the angle at mu = 1.25 mu*: D = 1 - 1.25 cos a, zero at cos a = 0.8.
  const double a0 = std::acos(0.8);
  for (const double da : {-0.02, 0.02}) {
    const double a = a0 + da;
    const Vec2 dir(std::cos(a) * d_star.x() - std::sin(a) * d_star.y(),
                   std::sin(a) * d_star.x() + std::cos(a) * d_star.y());
    const auto [ev, mode] = run(1.25 * mu_star, dir, 1.0 - 1.25 * std::cos(a));
    CHECK(ev.painleve == (da < 0));
  }
  // Friction-free floor: n = e_z, D = 1 whatever the pose.
  const auto [ev0, mode0] = run(0.0, d_star, 1.0);
  CHECK_FALSE(ev0.painleve);
}

TEST_CASE("hybrid RK4 sliding next to the Painleve margin does not blow up",
          "[hybrid][painleve]") {
  // Sliding along d* at mu = 0.99 mu* (0.999 mu*): D = 0.01 (0.001 + margin) at the start,
  // and the pose moves D across the margin within a step or two. A step that meets the
  // margin is rejected whatever its end shows (the right-hand side is unbounded there),
  // down to rk4_step / 64, where the Painleve rule is applied at the step's start. Accepting
  // such a step because its end showed a lift-off put the located event at a garbage state
  // and the runs went to NaN (docs/dynamics.md §12.2).
  const Design d = heavy_block_design();
  Rng rng(2026);
  int runs = 0, painleve = 0;
  double worst = 0.0;
  for (int i = 0; i < 4000 && runs < 160; ++i) {
    const HybridVector h = hybrid_from_rolling(Model(d), random_state(rng));
    Mat3 G;
    Vec3 b;
    delassus_brute(Model(d), h, 0.0, G, b);
    const Vec2 g = G.row(2).head<2>().transpose() / G(2, 2);
    if (!(g.norm() > 1.1 && g.norm() < 3.0)) continue;
    Design dm = d;
    dm.mu = (runs % 2 == 0 ? 0.99 : 0.999) / g.norm();
    const Model m(dm);
    HybridVector s = h;  // slip of 5 cm/s along d*: v_O = v_C - R e_z x w
    const Vec3 w(h[kWx], h[kWy], h[kWz]);
    const Vec2 dir = g.normalized();
    const Vec3 v = Vec3(0.05 * dir.x(), 0.05 * dir.y(), 0.0) - d.R * Vec3::UnitZ().cross(w);
    s[kVx] = v.x();
    s[kVy] = v.y();
    // The rejection itself with the stick rule of the stick speed alone (rk4_stick_steps =
    // 0): with the default one, which sticks a slip its deceleration stops within a step,
    // most of these starts (N is large near the margin) stick at once. Both end finite.
    HybridOptions bare = rk4_hybrid(0.01);
    bare.rk4_stick_steps = 0.0;
    HybridIntegrator sim(m, bare), with_default(m, rk4_hybrid(0.01));
    with_default.set_control(0.0, 1e9);
    with_default.reset_hybrid(s, ContactMode::kSliding);
    with_default.set_control(0.0, 0.1);
    with_default.advance(0.1);
    CHECK(with_default.hybrid_state().allFinite());
    sim.set_control(0.0, 1e9);
    sim.reset_hybrid(s, ContactMode::kSliding);
    if (sim.mode() != ContactMode::kSliding) continue;  // N < 0 there: flight at once
    ++runs;
    const double E0 = hybrid_energy(m, sim.hybrid_state());
    sim.set_control(0.0, 0.1);
    sim.advance(0.1);
    const HybridVector& x = sim.hybrid_state();
    REQUIRE(x.allFinite());
    CHECK(x[kWorkLost] >= 0.0);
    const double balance = hybrid_energy(m, x) - E0 - (x[kWorkMotor] - x[kWorkLost]);
    worst = std::max(worst, std::abs(balance) / std::max(1.0, E0));
    painleve += sim.contact_events().painleve;
  }
  INFO("runs " << runs << ", Painleve met in " << painleve << ", worst balance " << worst);
  REQUIRE(runs == 160);
  CHECK(painleve >= 20);  // the runs do reach the margin
  CHECK(worst < kHybridRk4NearPainleveBalance);
}

TEST_CASE("hybrid RK4: a sliding start whose fixed step goes unstable is re-stepped by the energy test",
          "[hybrid][sliding]") {
  // The found body (docs/validation/found_quick_design.json) at t = 2.6 s of a GoalEnv episode
  // under random +-1 commands (episode 48 of numpy's default_rng(1), docs/dynamics.md §12.3
  // "Session 8"): rolling, then the command turns from +1 to -1 and the ball starts sliding.
  // The first sliding step (8.3 ms, the stiffness-limited step) made the balance
  // E + W_lost - W_motor jump from 0.55 J to 120 J, and the trial went to NaN within 30 ms.
  const Design d = found_quick_design();
  const Model m(d);
  StateVector x;
  x << 0.8864507036746664, 0.39249103947563413, 0.03224392135615903, 0.007850381237444666, 0.6851889975394193,
      -0.7276089187887476, -12.256189370998028, 17.596839928717834, 0.31015187934005545, -0.3254171457248075,
      3.5420198089085275;
  auto run = [&](double energy_tol) {
    HybridOptions o = rk4_hybrid(0.01);
    o.rk4_energy_tol = energy_tol;
    // The code before the energy test had no rotation limit either; the limit alone, acting
    // on the spans after the unstable step (phidot 1,270 rad/s), keeps this tick finite too.
    if (!std::isfinite(energy_tol)) o.rk4_rotation_limit = energy_tol;
    // Nor the impulse stick test (session 11), which keeps this tick finite on its own too
    // (rk4_stick_steps = 0 turns the deceleration rule off with it).
    if (!std::isfinite(energy_tol)) o.rk4_stick_steps = 0.0;
    HybridIntegrator sim(m, o);
    const double t0 = 2.600000000000001, t1 = t0 + 0.1;  // the tick as GoalTask steps it
    sim.set_control(1.0, t0);
    sim.reset(x, t0);
    const double B0 = hybrid_energy(m, sim.hybrid_state());
    sim.set_control(-1.0, t1);
    sim.advance(t1);
    const HybridVector& h = sim.hybrid_state();
    return std::pair{h.allFinite(), hybrid_energy(m, h) + h[kWorkLost] - h[kWorkMotor] - B0};
  };
  // Without the test (the code before it) the tick ends non-finite: the case is the bug's.
  CHECK_FALSE(run(std::numeric_limits<double>::infinity()).first);
  const auto [finite, balance] = run(HybridOptions{}.rk4_energy_tol);
  REQUIRE(finite);
  CHECK(std::abs(balance) < kHybridRk4NearPainleveBalance);
}

TEST_CASE("hybrid RK4: a small slip that friction stops within the step is stuck, not stepped",
          "[hybrid][sliding]") {
  // The rolling-found body (docs/validation/found_quick_design.json) in VMC trial 404 of
  // `fizzy evaluate --trials 500 --seed 8`, the tick from t = 2.2 s (docs/dynamics.md §12.2
  // "Sliding near stick"). Reset here, the ball starts sliding at once; the slip decays with
  // the rolling force well inside the cone (19 % of mu N at the end). Near stick Coulomb's
  // direction v_C/|v_C| turns with the slip at a rate ~ mu N g_t / |v_C|, beyond RK4's
  // stability limit even at rk4_step / 64, while the slip's speed along its direction does not
  // fall (the deceleration rule never fires): before the stick test below, one 0.14 ms step at
  // |v_C| = 6.8 mm/s (t = 2.2163 s) sent w_x from -25 to -135 rad/s and the tick made 1.05 J,
  // 1.2 times the energy scale. Now the slip is stuck where the impulse that stops it within
  // the step lies in the cone (and the rolling force too): at 2.2136 s, at 0.34 m/s.
  const Design d = found_quick_design();
  const Model m(d);
  StateVector x;
  x << 1.3311641292289238, 1.6656572980070128, -0.071738986776214139, -0.00092003640424845399,
      0.37142634322652318, -0.9256863091062274, -14.473241487993283, -19.47676054820181,
      4.4379524061084084, 1.549721005856469, 3.2253942676029514;
  double t0 = 0.0;
  for (int k = 0; k < 22; ++k) t0 += 0.1;  // the tick's start as GoalTask steps it
  const double t1 = t0 + 0.1, u = 0.56458482072609029;
  HybridIntegrator sim(m, rk4_hybrid(0.01));
  sim.set_control(u, t0);
  sim.reset(x, t0);
  REQUIRE(sim.mode() == ContactMode::kSliding);
  const double B0 = hybrid_energy(m, sim.hybrid_state());
  const double scale = m.m_total() * d.g * d.R + hybrid_kinetic_energy(m, sim.hybrid_state());
  sim.set_control(u, t1);
  sim.advance(t1);
  const HybridVector& h = sim.hybrid_state();
  REQUIRE(h.allFinite());
  CHECK(std::abs(hybrid_energy(m, h) + h[kWorkLost] - h[kWorkMotor] - B0) < kHybridRk4StickBalance * scale);
  CHECK(sim.mode() == ContactMode::kRolling);
  CHECK(sim.rhs_evaluations() < 1000);
}

TEST_CASE("hybrid CVODE: a slip started from rest that friction stops again before it grows is stuck",
          "[hybrid][sliding]") {
  // `original`, VMC trial 57 of `fizzy evaluate --method adams --seed 2`, the tick from
  // t = 4.4 s: the new command takes the rolling force out of the cone, the slip starts from
  // rest, and within microseconds friction suffices again while the slip is still below the
  // stick speed, so the stick event (the slip along its direction falling to stick_speed) could
  // not cross. The slip hovered at ~1e-8 m/s, where Coulomb's direction is stiffer than any
  // Adams step: 1,000,000 steps of 3e-9 s to t = 4.4043 s, and the whole evaluation stopped
  // with "CVODE failed in CVode (flag -1)". The event now also fires where the rolling force
  // re-enters the cone (docs/dynamics.md §12.2 "Sliding near stick").
  const Model m(preset_design("original"));
  StateVector x;
  x << 0.48426560313688327, -2.5521735966588763, -0.78539297625128834, 0.51075472607575545,
      -0.267307657358135, 0.22546418554646158, -8.1747849139060502, 9.9391928746756104,
      -1.7541139204686176, 0.061963909856007311, 5.324155017178466;
  double t0 = 0.0;
  for (int k = 0; k < 44; ++k) t0 += 0.1;  // the tick's start as GoalTask steps it
  const double t1 = t0 + 0.1, u = 0.46179797835065634;
  HybridOptions o;
  o.integrator.method = IntegrationMethod::kCvodeAdams;  // rtol 1e-6, atol 1e-8: evaluate's
  o.integrator.max_steps = 100000;                        // fails fast if the crawl is back
  HybridIntegrator sim(m, o);
  sim.set_control(u, t0);
  sim.reset(x, t0);
  REQUIRE(sim.mode() == ContactMode::kSliding);
  const double B0 = hybrid_energy(m, sim.hybrid_state());
  sim.set_control(u, t1);
  REQUIRE_NOTHROW(sim.advance(t1));
  const HybridVector& h = sim.hybrid_state();
  REQUIRE(h.allFinite());
  CHECK(std::abs(hybrid_energy(m, h) + h[kWorkLost] - h[kWorkMotor] - B0) < kHybridRk4StickBalance * (m.m_total() * 9.81 * 0.1));
  CHECK(sim.rhs_evaluations() < 20000);
}

TEST_CASE("hybrid CVODE: a step limit reached is one line saying what to change", "[hybrid]") {
  const Model m(preset_design("original"));
  HybridOptions o;
  o.integrator.method = IntegrationMethod::kCvodeAdams;
  o.integrator.max_steps = 5;
  HybridIntegrator sim(m, o);
  Rng rng(3);
  sim.reset(random_state(rng), 0.0);
  sim.set_control(0.5, 1.0);
  try {
    sim.advance(1.0);
    FAIL("no error");
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    CHECK(what.find("could not advance past t = ") != std::string::npos);
    CHECK(what.find("too many internal steps") != std::string::npos);
    CHECK(what.find('\n') == std::string::npos);
  }
}

TEST_CASE("hybrid RK4: a slide that meets the Painleve margin as it starts does not chatter",
          "[hybrid][painleve]") {
  // The body the hybrid quick search finds (`fizzy reproduce --budget quick`, seed 0: m_b
  // 276 g), at t = 2.1 s of the PPO training episode that diverged (docs/dynamics.md §12.2
  // "Painleve chatter"). Rolling, the rolling force leaves the cone at t = 2.10288 s at a
  // pose with mu |g| = 1.044: the consistent slip start has D = 0.062, but the slip, growing
  // from zero, turns into the Painleve wedge at once, and every halving of the first sliding
  // step meets the margin down to rk4_step / 64, where the Painleve rule (b_z < 0) sticks the
  // ball back into the same rolling state. That repeated at one instant, then in event-time
  // increments (1.2 million right-hand sides in the tick), until a step accepted at the finest
  // level made 4,079 J out of 0.29 J and the trial went to NaN.
  const Design d = design_from_json(nlohmann::json{
      {"R", 0.1}, {"a", 0.003978059712148678}, {"b", 0.006771383696165351}, {"g", 9.81},
      {"m_a", 0.02758616748309317}, {"m_b", 0.27600887018963915}, {"m_s", 0.07762970070754704},
      {"mu", 1.0}, {"no_load_speed", 20.0}, {"r", 0.04822899917067645}, {"shell_inertia", "solid"},
      {"tau_max", 0.2}});
  const Model m(d);
  StateVector x;
  x << -1.9820999050588317, 0.17519383552049417, -0.90660053845901778, -0.052865217065857215,
      0.035862297250941449, 0.41712663320181803, 10.502969245002454, -6.145654266482353,
      -7.548268609730358, -2.8746547766432249, -16.497725227036241;
  double t0 = 0.0;
  for (int k = 0; k < 21; ++k) t0 += 0.1;  // the tick's start as GoalTask steps it
  const double t1 = t0 + 0.1;
  HybridIntegrator sim(m, rk4_hybrid(0.01));
  sim.set_control(-0.8200052558372972, t0);  // the previous tick's command
  sim.reset(x, t0);
  REQUIRE(sim.mode() == ContactMode::kRolling);
  const double B0 = hybrid_energy(m, sim.hybrid_state());
  sim.set_control(0.1264296466265373, t1);
  sim.advance(t1);
  const HybridVector& h = sim.hybrid_state();
  REQUIRE(h.allFinite());
  CHECK(std::abs(hybrid_energy(m, h) + h[kWorkLost] - h[kWorkMotor] - B0) < kHybridRk4NearPainleveBalance);
  // The slide had no consistent start: flagged, and the ball rolls on (the floor supplies the
  // force the constraint needs, the rule of a rolling state with no sliding start).
  CHECK(sim.contact_events().painleve);
  CHECK(sim.contact_events().painleve_time == Approx(2.10288).margin(1e-5));
  // A tick's worth of steps, not a chatter: 41 right-hand sides for a rolling tick, 82 here.
  CHECK(sim.rhs_evaluations() < 1000);
}

TEST_CASE("hybrid RK4: a fast-spinning block in flight is stepped at the rotation limit",
          "[hybrid][flight]") {
  // `original` with the ideal torque source (tau = tau_max u, no back-EMF: no stiffness
  // limit), flying 0.5 m up with the block at 2000 rad/s on its axle and the motor on, one
  // 0.1 s tick at the rollout step. VMC trials with this motor reach 1000-4000 rad/s in
  // flight (docs/dynamics.md §12.2 "The ideal torque source"). At 0.01 s (20 rad per step)
  // the fixed step gained energy tick after tick until the trials went non-finite; with
  // Omega h <= rk4_rotation_limit the flight's invariants hold: the centre of mass on its
  // parabola, H_G (the motor torque is internal) and E - E(0) = motor work.
  Design d = preset_design("original");
  d.no_load_speed.reset();
  const Model m(d);
  StateVector x = StateVector::Zero();
  x[kQw] = 1.0;
  x[kWx] = 0.3;
  x[kWy] = -1.2;
  x[kPhidot] = 2000.0;
  HybridVector x0 = hybrid_from_rolling(m, x);
  x0[kZ] = d.R + 0.5;
  x0[kVz] = 1.0;
  const Vec3 G0 = hybrid_com(m, x0), V0 = hybrid_com_velocity(m, x0);
  const Vec3 H0 = hybrid_angular_momentum_about_com(m, x0);
  const double E0 = hybrid_energy(m, x0);
  struct Run {
    double com_err, h_err, balance;
    long rhs;
    bool finite;
  };
  auto run = [&](double limit) {
    HybridOptions o = rk4_hybrid(0.01);
    o.rk4_rotation_limit = limit;
    HybridIntegrator sim(m, o);
    sim.set_control(1.0, 0.0);
    sim.reset_hybrid(x0, ContactMode::kFlight);
    sim.set_control(1.0, 0.1);
    sim.advance(0.1);
    const HybridVector& h = sim.hybrid_state();
    const double t = sim.time();
    const Vec3 G_exact = G0 + V0 * t + Vec3(0, 0, -0.5 * d.g * t * t);
    return Run{(hybrid_com(m, h) - G_exact).norm(), (hybrid_angular_momentum_about_com(m, h) - H0).norm(),
               hybrid_energy(m, h) - E0 - h[kWorkMotor], sim.rhs_evaluations(), h.allFinite()};
  };
  const Run limited = run(HybridOptions{}.rk4_rotation_limit);
  INFO("com " << limited.com_err << " H " << limited.h_err << " of " << H0.norm() << " balance " << limited.balance
              << " of " << E0 << " rhs " << limited.rhs);
  REQUIRE(limited.finite);
  CHECK(limited.com_err < kHybridRk4FastSpinCom);
  CHECK(limited.h_err < kHybridRk4FastSpinRel * H0.norm());
  CHECK(std::abs(limited.balance) < kHybridRk4FastSpinRel * E0);
  // 2000 rad/s at 0.5 rad per step: 400 steps (and the energy test's refinements).
  CHECK(limited.rhs < 4000);
  // Without the limit the same tick is not followed (the check that this test can fail).
  const Run unlimited = run(std::numeric_limits<double>::infinity());
  INFO("unlimited: com " << unlimited.com_err << " H " << unlimited.h_err << " balance " << unlimited.balance);
  CHECK_FALSE((unlimited.finite && std::abs(unlimited.balance) < kHybridRk4FastSpinRel * E0 &&
               unlimited.h_err < kHybridRk4FastSpinRel * H0.norm()));
}

TEST_CASE("hybrid RK4: a state gone non-finite is carried to the target without stepping", "[hybrid]") {
  // A trial whose state is NaN has failed; it runs on to its time limit. Each of its steps
  // used to be rejected down to rk4_step / 64: 5,081 right-hand sides per 0.1 s tick.
  Design d = preset_design("original");
  const Model m(d);
  HybridIntegrator sim(m, rk4_hybrid(0.01));
  StateVector x = StateVector::Zero();
  x[kQw] = 1.0;
  sim.set_control(0.0, 0.0);
  sim.reset(x);
  HybridVector bad = sim.hybrid_state();
  bad[kPhidot] = std::numeric_limits<double>::quiet_NaN();
  sim.reset_hybrid(bad, ContactMode::kRolling);
  const long rhs0 = sim.rhs_evaluations();
  sim.set_control(0.5, 0.1);
  CHECK_FALSE(sim.advance(0.1));
  CHECK(sim.time() == 0.1);
  CHECK(sim.rhs_evaluations() == rhs0);
  CHECK_FALSE(sim.state().allFinite());
  const ContactEvents& e = sim.contact_events();
  CHECK(e.time_rolling + e.time_sliding + e.time_flight == Approx(0.1));
}

TEST_CASE("hybrid options: the RK4 stick rule's step count is checked", "[hybrid]") {
  HybridOptions o;
  CHECK(o.IsValid());
  for (const double bad : {-1.0, 17.0, std::nan("")}) {
    o.rk4_stick_steps = bad;
    std::string why;
    CHECK_FALSE(o.IsValid(&why));
    CHECK(why.find("rk4_stick_steps") != std::string::npos);
  }
  o.rk4_stick_steps = 0.0;  // the stick speed alone
  CHECK(o.IsValid());
  for (const double bad : {0.0, -1.0, std::nan("")}) {
    HybridOptions e;
    e.rk4_energy_tol = bad;
    std::string why;
    CHECK_FALSE(e.IsValid(&why));
    CHECK(why.find("rk4_energy_tol") != std::string::npos);
  }
  for (const double bad : {0.0, -0.5, std::nan("")}) {
    HybridOptions e;
    e.rk4_rotation_limit = bad;
    std::string why;
    CHECK_FALSE(e.IsValid(&why));
    CHECK(why.find("rk4_rotation_limit") != std::string::npos);
  }
}

TEST_CASE("hybrid: never below the floor, and a reused simulator runs as a fresh one",
          "[hybrid][touchdown]") {
  // Full-range commands at 10 Hz on `original` make the ball lift off at command changes
  // that leave N barely negative, and fall back at once. Flight begins at z = R, so a
  // touchdown function z - R starts at zero and is never crossed: the ball fell through
  // the floor (found in `evaluate --trajectories`: 4 cm below it after one tick). And a
  // reset must not carry the last run's slip reference into the new run.
  const Model m(preset_design("original"));
  const double R = m.design().R;
  // RK4 at the harness's step and CVODE at rtol 1e-12. (CVODE's "failure to converge" here
  // was the reused simulator's first pre-run, advanced before any reset from the all-zero
  // state, zero quaternion included; it starts from a ball at rest now.)
  for (const auto& opts : {rk4_hybrid(0.01), rk4_hybrid(0.002), tight_hybrid()}) {
    HybridIntegrator reused(m, opts);
    StateVector rest = StateVector::Zero();
    rest[kQw] = 1.0;
    reused.set_control(0.0, 0.0);
    reused.reset(rest);
    Rng rng(77);
    long flights = 0;
    for (int run = 0; run < 12; ++run) {
      const StateVector x0 = random_state(rng, 3.0, 10.0);
      std::vector<double> u(20);
      for (double& ui : u) ui = rng.uniform(-1, 1);
      HybridIntegrator fresh(m, opts);
      // The reused simulator ends its previous run with another command (u = -0.9).
      reused.set_control(-0.9, reused.time() + 0.05);
      reused.advance(reused.time() + 0.05);
      // As GoalTask::reset: no command before the first tick (reset resolves the start's
      // mode under the command last set).
      for (HybridIntegrator* sim : {&fresh, &reused}) {
        sim->set_control(0.0, sim->time());
        sim->reset(x0);
      }
      CHECK(fresh.mode() == reused.mode());
      for (int k = 0; k < 20; ++k) {
        for (HybridIntegrator* sim : {&fresh, &reused}) {
          sim->set_control(u[k], 0.1 * (k + 1));
          sim->advance(0.1 * (k + 1));
          INFO("run " << run << " tick " << k << " mode " << to_string(sim->mode()) << " vz " << sim->hybrid_state()[kVz] << " events " << sim->contact_events().impacts << " lift " << sim->contact_events().lift_off_time);
          CHECK(sim->hybrid_state()[kZ] >= R * (1.0 - 1e-9));
        }
        CHECK(fresh.hybrid_state() == reused.hybrid_state());
      }
      flights += fresh.contact_events().lift_off;
    }
    CHECK(flights >= 3);  // the runs do leave the floor
  }
}

TEST_CASE("hybrid RK4: a step that blows up at the finest level ends the trial non-finite; a sound one is kept",
          "[hybrid][flight][energy]") {
  // The energy test at rk4_step / 64 (docs/dynamics.md §12.2 "The energy test at the finest
  // level"): a sliding or flight step there, which cannot be refined, whose kept state is off
  // the balance B = E + W_lost - W_motor by more than max(rk4_energy_tol, 1) (m g R + T(x0))
  // has blown up; it is made non-finite, so the trial ends diverged instead of going on.
  // Reached as a user could set it: `original` with the ideal torque source (no back-EMF: no
  // stiffness limit), the block spinning in flight, RK4 at the coarsest step allowed (0.1 s:
  // the finest level is 1.56 ms) and no rotation limit (infinity). RK4 follows the block's
  // rotation only while Omega h is small: at 5000 rad/s (Omega h = 7.8 at the finest level)
  // every level's step makes more than the whole scale; at 1000 rad/s (1.6) the coarser
  // levels' steps break the balance but the finest one is sound.
  constexpr double kFinestBound = 1.0;  // max(rk4_energy_tol, 1) of the scale for any tol <= 1
  constexpr int kLevels = 6;            // rk4_step / 64
  Design d = preset_design("original");
  d.no_load_speed.reset();
  const Model m(d);
  HybridOptions o = rk4_hybrid(0.1);
  o.rk4_rotation_limit = std::numeric_limits<double>::infinity();
  REQUIRE(o.IsValid());
  auto flying = [&](double phidot) {
    StateVector x = StateVector::Zero();
    x[kQw] = 1.0;
    x[kWx] = 0.3;
    x[kWy] = -1.2;
    x[kPhidot] = phidot;
    HybridVector h = hybrid_from_rolling(m, x);
    h[kZ] = d.R + 0.5;  // 0.5 m up, rising at 1 m/s: no touchdown within the 0.1 s tick
    h[kVz] = 1.0;
    return h;
  };
  auto balance = [&](const HybridVector& x) { return hybrid_energy(m, x) + x[kWorkLost] - x[kWorkMotor]; };
  // The balance error of one RK4 flight step of h from x (motor on), in units of the scale:
  // the classical RK4 formula on hybrid_derivative, independent of the integrator's code.
  auto step_error = [&](const HybridVector& x, double h) {
    const Vec2 hint = Vec2::UnitX();
    HybridVector k1, k2, k3, k4;
    hybrid_derivative(m, x, 1.0, ContactMode::kFlight, hint, k1);
    hybrid_derivative(m, x + 0.5 * h * k1, 1.0, ContactMode::kFlight, hint, k2);
    hybrid_derivative(m, x + 0.5 * h * k2, 1.0, ContactMode::kFlight, hint, k3);
    hybrid_derivative(m, x + h * k3, 1.0, ContactMode::kFlight, hint, k4);
    HybridVector x1 = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    x1.segment<4>(kQw).normalize();
    const double scale = m.m_total() * d.g * d.R + hybrid_kinetic_energy(m, x);
    return std::abs(balance(x1) - balance(x)) / scale;
  };
  struct Tick {
    HybridVector x;
    double t;
    ContactEvents events;
    long rhs;
  };
  auto tick = [&](const HybridVector& x0, const HybridOptions& opt) {
    HybridIntegrator sim(m, opt);
    sim.set_control(1.0, 0.0);
    sim.reset_hybrid(x0, ContactMode::kFlight);
    sim.set_control(1.0, 0.1);
    sim.advance(0.1);
    return Tick{sim.hybrid_state(), sim.time(), sim.contact_events(), sim.rhs_evaluations()};
  };

  // The blow-up: the coarser levels' steps are refused by rk4_energy_tol, the finest one
  // is finite (so only the energy test can refuse it) and makes more than the whole scale.
  const HybridVector fast = flying(5000.0);
  for (int level = 0; level < kLevels; ++level) {
    INFO("level " << level);
    CHECK_FALSE(step_error(fast, std::ldexp(0.1, -level)) <= o.rk4_energy_tol);
  }
  const double fast_finest = step_error(fast, std::ldexp(0.1, -kLevels));
  INFO("finest step off by " << fast_finest << " of the scale");
  REQUIRE(std::isfinite(fast_finest));
  REQUIRE(fast_finest > kFinestBound);
  // The bound is max(tol, 1): a tighter tol does not tighten it, and the trial ends the same.
  for (const double tol : {o.rk4_energy_tol, 1e-3}) {
    HybridOptions ot = o;
    ot.rk4_energy_tol = tol;
    const Tick t = tick(fast, ot);
    INFO("tol " << tol);
    CHECK(t.t == 0.1);  // the advance completes; the trial's state is the diverged one
    CHECK_FALSE(t.x.allFinite());
    // The guard's mark: the whole state is NaN, the dissipated work too, which no flight
    // step changes (its derivative is 0 there, finite or not), and the ball never left the
    // flight it was in. Without the test (checked with its bound raised to 1e300, on 3626f31) the blown-up
    // state went on: it touched down twice within 7.8 ms and went non-finite in contact.
    CHECK(std::isnan(t.x[kWorkLost]));
    CHECK(t.events.impacts == 0);
    CHECK(t.events.time_flight == Approx(0.1));
  }
  // ... and a trial that has diverged stays so: the next tick is carried without a step.
  {
    HybridIntegrator sim(m, o);
    sim.set_control(1.0, 0.0);
    sim.reset_hybrid(fast, ContactMode::kFlight);
    sim.set_control(1.0, 0.1);
    sim.advance(0.1);
    const long rhs = sim.rhs_evaluations();
    sim.set_control(1.0, 0.2);
    sim.advance(0.2);
    CHECK_FALSE(sim.hybrid_state().allFinite());
    CHECK(sim.time() == 0.2);
    CHECK(sim.rhs_evaluations() == rhs);
  }

  // A sound finest step is kept: at 1000 rad/s every coarser level's step breaks the balance
  // (so the span is refined to the finest level) and the finest one is within rk4_energy_tol.
  const HybridVector slow = flying(1000.0);
  for (int level = 0; level < kLevels; ++level) {
    INFO("level " << level);
    CHECK_FALSE(step_error(slow, std::ldexp(0.1, -level)) <= o.rk4_energy_tol);
  }
  const double slow_finest = step_error(slow, std::ldexp(0.1, -kLevels));
  INFO("finest step off by " << slow_finest << " of the scale");
  REQUIRE(slow_finest < o.rk4_energy_tol);
  const Tick kept = tick(slow, o);
  INFO("balance " << balance(kept.x) - balance(slow) << " of E(0) " << hybrid_energy(m, slow));
  CHECK(kept.t == 0.1);
  CHECK(kept.x.allFinite());
  CHECK(kept.x[kWorkLost] == 0.0);  // flight: nothing dissipated, nothing marked
  CHECK(kept.events.impacts == 0);
}
