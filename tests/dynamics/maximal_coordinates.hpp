#pragma once
// An independent second formulation of the Fizzy ball, written only for the tests.
//
// Maximal coordinates with explicit constraint forces, sharing nothing with
// dynamics/rolling_ball.cpp but the state layout:
//  - body S = shell + axle, one rigid body, Newton-Euler about its centre O (not its COM):
//      m_S (a_O + w_dot x p_OG + w x (w x p_OG)) = F_C - f_h + m_S g
//      I_O w_dot + w x I_O w + m_S p_OG x a_O   = (-R e_z) x F_C - p_OP x f_h + p_OG x m_S g
//    where the hinge acts on S as -f_h through P: the massless arm carries f_h from the
//    axle at D to the block, and the bearing moment plus the motor's reaction torque sum
//    to -(p_OD + rho) x f_h about O;
//  - the block, a free point mass: m_b a_P = f_h + m_b g;
//  - the arm transmits the motor torque: f_h . t = tau (or phi_ddot = 0 when braked);
//  - rolling at acceleration level: a_O = w_dot x R e_z;
//  - the block rides the arm:
//      a_P = a_O + w_dot x p_OP + w x (w x p_OP) + phi_ddot t + 2 phidot w x t - phidot^2 rho.
// Unknowns z = [w_dot(3), a_O(3), a_P(3), F_C(3), f_h(3), phi_ddot] : one 16x16 solve.
//
// The same matrix with impulses in place of forces gives the touchdown: an impulse J_C at
// the contact and a hinge impulse J_h with no component along t (the motor torque is
// finite), landing in a rolling state.
#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "dynamics/design.hpp"
#include "dynamics/rolling_ball.hpp"

namespace fizzy::test {

using Mat16 = Eigen::Matrix<double, 16, 16>;
using Vec16 = Eigen::Matrix<double, 16, 1>;

inline Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

// Geometry of one configuration, from scratch.
struct MaxGeometry {
  Vec3 e1, e2, e3, p_OA, p_OP, rho, t, p_OG;  // p_OG: COM of shell+axle from O
  Mat3 I_O;                                   // shell+axle inertia about O, world
  Mat3 I_rod;                                 // axle inertia about its centre, world
  double m_S;
};

inline MaxGeometry max_geometry(const Design& d, const StateVector& x) {
  MaxGeometry g;
  const Mat3 Rm = Eigen::Quaterniond(x[kQw], x[kQx], x[kQy], x[kQz]).normalized().toRotationMatrix();
  g.e1 = Rm.col(0);
  g.e2 = Rm.col(1);
  g.e3 = Rm.col(2);
  const double phi = x[kPhi];
  g.p_OA = d.b * g.e2;
  g.rho = d.r * std::cos(phi) * g.e2 + d.r * std::sin(phi) * g.e3;
  g.t = g.e1.cross(g.rho);
  g.p_OP = d.a * g.e1 + g.p_OA + g.rho;
  g.m_S = d.m_s + d.m_a;
  g.p_OG = (d.m_a / g.m_S) * g.p_OA;
  const double k = d.shell_inertia == ShellInertia::kThin ? 2.0 / 3.0 : 2.0 / 5.0;
  const double L = 2.0 * std::sqrt(d.R * d.R - d.b * d.b);
  const double I_perp = d.m_a * L * L / 12.0;
  g.I_rod = I_perp * (g.e2 * g.e2.transpose() + g.e3 * g.e3.transpose());
  g.I_O = k * d.m_s * d.R * d.R * Mat3::Identity() + g.I_rod +
          d.m_a * (g.p_OA.squaredNorm() * Mat3::Identity() - g.p_OA * g.p_OA.transpose());
  return g;
}

// Left-hand side shared by the force and the impulse problems.
inline Mat16 max_matrix(const Design& d, const MaxGeometry& g, bool braked) {
  const Vec3 Rez(0, 0, d.R);
  Mat16 A = Mat16::Zero();
  // Linear momentum of S (rows 0-2).
  A.block<3, 3>(0, 0) = -g.m_S * skew(g.p_OG);
  A.block<3, 3>(0, 3) = g.m_S * Mat3::Identity();
  A.block<3, 3>(0, 9) = -Mat3::Identity();
  A.block<3, 3>(0, 12) = Mat3::Identity();
  // Angular momentum of S about O (rows 3-5).
  A.block<3, 3>(3, 0) = g.I_O;
  A.block<3, 3>(3, 3) = g.m_S * skew(g.p_OG);
  A.block<3, 3>(3, 9) = skew(Rez);
  A.block<3, 3>(3, 12) = skew(g.p_OP);
  // Block (rows 6-8).
  A.block<3, 3>(6, 6) = d.m_b * Mat3::Identity();
  A.block<3, 3>(6, 12) = -Mat3::Identity();
  // Arm (row 9).
  if (braked) {
    A(9, 15) = 1.0;
  } else {
    A.block<1, 3>(9, 12) = g.t.transpose();
  }
  // Rolling (rows 10-12): a_O - w_dot x R e_z = a_O + (R e_z) x w_dot = 0.
  A.block<3, 3>(10, 3) = Mat3::Identity();
  A.block<3, 3>(10, 0) = skew(Rez);
  // Block on the arm (rows 13-15): a_P - a_O - w_dot x p_OP - phi_ddot t = beta.
  A.block<3, 3>(13, 6) = Mat3::Identity();
  A.block<3, 3>(13, 3) = -Mat3::Identity();
  A.block<3, 3>(13, 0) = skew(g.p_OP);
  A.block<3, 1>(13, 15) = -g.t;
  return A;
}

struct MaxSolution {
  Vec3 w_dot, a_O, a_P, F_C, f_h;
  double phi_ddot;
};

// The unknowns z = (w_dot, a_O, a_P, F_C, f_h, phi_ddot) of max_matrix, named.
inline MaxSolution max_solution(const Vec16& z) {
  return {z.segment<3>(0), z.segment<3>(3), z.segment<3>(6), z.segment<3>(9), z.segment<3>(12),
          z[15]};
}

// Right-hand side of the equations of max_matrix at state x with motor torque tau: gravity
// and the velocity terms, which do not involve v_O (the same for every contact mode).
inline Vec16 max_rhs(const Design& d, const MaxGeometry& g, const StateVector& x, double tau) {
  const Vec3 w = x.segment<3>(kWx);
  const double phidot = x[kPhidot];
  const Vec3 gvec(0, 0, -d.g);
  Vec16 rhs = Vec16::Zero();
  rhs.segment<3>(0) = g.m_S * gvec - g.m_S * w.cross(w.cross(g.p_OG));
  rhs.segment<3>(3) = g.p_OG.cross(g.m_S * gvec) - w.cross(g.I_O * w);
  rhs.segment<3>(6) = d.m_b * gvec;
  rhs[9] = d.motor_locked ? 0.0 : tau;
  rhs.segment<3>(13) = w.cross(w.cross(g.p_OP)) + 2.0 * phidot * w.cross(g.t) -
                       phidot * phidot * g.rho;
  return rhs;
}

// Accelerations and constraint forces at state x with motor torque tau on the block.
inline MaxSolution max_accelerations(const Design& d, const StateVector& x, double tau) {
  const MaxGeometry g = max_geometry(d, x);
  const Vec16 rhs = max_rhs(d, g, x, tau);
  return max_solution(max_matrix(d, g, d.motor_locked).fullPivLu().solve(rhs));
}

struct MaxImpulse {
  Vec3 w_plus, v_O_plus, v_P_plus, J_C, J_h;
  double phidot_plus;
};

// Frictional touchdown from (v_O, w, phidot) that need not satisfy rolling.
inline MaxImpulse max_touchdown(const Design& d, const StateVector& x_pose, const Vec3& v_O,
                                const Vec3& w, double phidot) {
  const MaxGeometry g = max_geometry(d, x_pose);
  const Vec3 v_P = v_O + w.cross(g.p_OP) + phidot * g.t;
  Vec16 rhs = Vec16::Zero();
  rhs.segment<3>(0) = g.m_S * (v_O + w.cross(g.p_OG));
  rhs.segment<3>(3) = g.I_O * w + g.m_S * g.p_OG.cross(v_O);
  rhs.segment<3>(6) = d.m_b * v_P;
  const Vec16 z = max_matrix(d, g, d.motor_locked).fullPivLu().solve(rhs);
  return {z.segment<3>(0), z.segment<3>(3), z.segment<3>(6), z.segment<3>(9), z.segment<3>(12),
          z[15]};
}

// Point-mass velocities of a rolling state.
struct MaxVelocities {
  Vec3 v_O, v_A, v_P;
};
inline MaxVelocities max_velocities(const Design& d, const StateVector& x) {
  const MaxGeometry g = max_geometry(d, x);
  const Vec3 w = x.segment<3>(kWx);
  MaxVelocities v;
  v.v_O = w.cross(Vec3(0, 0, d.R));
  v.v_A = v.v_O + w.cross(g.p_OA);
  v.v_P = v.v_O + w.cross(g.p_OP) + x[kPhidot] * g.t;
  return v;
}

// Energy from point-mass sums: 1/2 m v^2 + 1/2 w^T I w + potential (floor at zero).
inline double max_energy(const Design& d, const StateVector& x) {
  const MaxGeometry g = max_geometry(d, x);
  const MaxVelocities v = max_velocities(d, x);
  const Vec3 w = x.segment<3>(kWx);
  const double k = d.shell_inertia == ShellInertia::kThin ? 2.0 / 3.0 : 2.0 / 5.0;
  const double T = 0.5 * d.m_s * v.v_O.squaredNorm() + 0.5 * k * d.m_s * d.R * d.R * w.squaredNorm() +
                   0.5 * d.m_a * v.v_A.squaredNorm() + 0.5 * w.dot(g.I_rod * w) +
                   0.5 * d.m_b * v.v_P.squaredNorm();
  const double V = d.g * (d.m_s * d.R + d.m_a * (d.R + g.p_OA.z()) + d.m_b * (d.R + g.p_OP.z()));
  return T + V;
}

// Angular momentum of the whole ball about the contact point C, world.
inline Vec3 max_momentum_about_contact(const Design& d, const StateVector& x) {
  const MaxGeometry g = max_geometry(d, x);
  const MaxVelocities v = max_velocities(d, x);
  const Vec3 w = x.segment<3>(kWx);
  const Vec3 Rez(0, 0, d.R);
  const double k = d.shell_inertia == ShellInertia::kThin ? 2.0 / 3.0 : 2.0 / 5.0;
  return d.m_s * Rez.cross(v.v_O) + k * d.m_s * d.R * d.R * w +
         d.m_a * (Rez + g.p_OA).cross(v.v_A) + g.I_rod * w + d.m_b * (Rez + g.p_OP).cross(v.v_P);
}

// The unilateral, frictional contact (hybrid model, dynamics/hybrid_ball.hpp) in the same
// maximal coordinates: a_O is free, and rows 10-12 (rolling) are replaced by
//   sliding: a_O,z = 0 and Coulomb F_t = -mu F_z d  (F_x + mu d_x F_z = 0, same for y);
//   flight:  F_C = 0.
// The velocity-dependent terms do not involve v_O (O is the shell's reference point), so
// the right-hand side is the rolling one. mode: 0 rolling, 1 sliding, 2 flight.
inline MaxSolution max_accelerations_mode(const Design& d, const StateVector& x, double tau,
                                          int mode, const Vec2& slip_dir) {
  const MaxGeometry g = max_geometry(d, x);
  const Vec16 rhs = max_rhs(d, g, x, tau);
  Mat16 A = max_matrix(d, g, d.motor_locked);
  if (mode != 0) {
    A.block<3, 16>(10, 0).setZero();
    if (mode == 1) {
      A(10, 5) = 1.0;                 // a_O,z = 0
      A(11, 9) = 1.0;                 // F_x + mu d_x F_z = 0
      A(11, 11) = d.mu * slip_dir.x();
      A(12, 10) = 1.0;                // F_y + mu d_y F_z = 0
      A(12, 11) = d.mu * slip_dir.y();
    } else {
      A.block<3, 3>(10, 9).setIdentity();  // F_C = 0
    }
  }
  return max_solution(A.fullPivLu().solve(rhs));
}

// Motor torque law of SPEC §2, restated for the comparison.
inline double spec_motor_torque(const Design& d, double u, double phidot) {
  const double uc = std::clamp(u, -1.0, 1.0);
  double tau = d.tau_max * uc;
  if (d.no_load_speed) {
    tau = std::clamp(d.tau_max * (uc - phidot / *d.no_load_speed), -d.tau_max, d.tau_max);
  }
  return tau - d.motor_damping * phidot;
}

}  // namespace fizzy::test
