#pragma once
// Reduced-coordinate equations of motion of the Fizzy ball (derivation: docs/dynamics.md).
//
// Notation (monogram, as Drake): p_OP_W is the position of P from O expressed in world W;
// w_WB_W the shell's angular velocity in W. C is the contact point, O the shell centre,
// A the axle's centre, P the block, D the foot of P on the axle, e1 the axle direction.
//
// State x (11): [x, y, qw, qx, qy, qz, phi, wx, wy, wz, phidot], q maps body to world,
// w = w_WB_W. Generalized speeds nu = (w, phidot) in R^4. Rolling: v_O = w x (R e_z).
//
// Kinematics (R_WB from q; rho_B = (0, r cos phi, r sin phi), t_B = d rho_B / d phi):
//   p_OA = R_WB (0, b, 0),   p_OP = R_WB (a, b + r cos phi, r sin phi) = p_OA + a e1 + rho
//   c_i  = R e_z + p_Oi       (position of body point i from the contact point C)
//   v_i  = w x c_i (+ phidot t for the block)   -> partial velocities V_i = [-[c_i]x | t]
//
// Kane's equations sum_i V_i^T (m_i a_i - f_i) + rotational terms = 0 give
//   M(q) nu_dot = f(q, nu) + [0, 0, 0, tau]^T                                      (D1)
// with the 4x4 SPD mass matrix
//   M_ww = I_s 1 + I_ax (1 - e1 e1^T) + sum_i m_i (|c_i|^2 1 - c_i c_i^T),  i in {O, A, P}
//   M_wp = m_b c_P x t,   M_pp = m_b r^2                                          (D2)
// and the passive generalized force (gravity moment about C minus velocity products)
//   f_w = sum_i c_i x (-m_i g e_z) - sum_i m_i c_i x beta_i - w x (I_ax (1 - e1 e1^T) w)
//   f_p = -m_b g t_z - m_b t . beta_P                                            (D3)
// where beta_i are the velocity-product accelerations (a_i = nu_dot-part + beta_i):
//   beta_O = 0,  beta_A = w x (w x p_OA),
//   beta_P = w x (w x p_OP) + 2 phidot w x t - phidot^2 rho.                      (D4)
// Contact force (momentum balance of the whole system):
//   F_C = sum_i m_i a_i + m_total g e_z,  N = F_C,z,  F_t = (F_C,x, F_C,y).       (D5)
// Kinematic equations: x_dot = R w_y, y_dot = -R w_x, q_dot = 1/2 (0, w) (x) q.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "dynamics/model.hpp"

namespace fizzy {

using StateVector = Eigen::Matrix<double, 11, 1>;
using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;

// Indices into StateVector.
enum StateIndex : int {
  kX = 0, kY = 1, kQw = 2, kQx = 3, kQy = 4, kQz = 5, kPhi = 6,
  kWx = 7, kWy = 8, kWz = 9, kPhidot = 10
};

// Readable view of a state, for input/output (the integrators use StateVector).
struct BallState {
  Vec2 p_WO = Vec2::Zero();                         // position of O in the floor plane, m
  Eigen::Quaterniond q_WB = Eigen::Quaterniond::Identity();  // shell frame -> world
  double phi = 0.0;                                 // block angle about +e1, rad
  Vec3 w_WB_W = Vec3::Zero();                       // shell angular velocity, world, rad/s
  double phidot = 0.0;                              // block rate relative to shell, rad/s
};
StateVector to_vector(const BallState& s);
BallState from_vector(const StateVector& x);

// Per-state kinematic quantities shared by the functions below (all in world).
struct Kinematics {
  Mat3 R_WB;   // rotation body -> world (from the normalized quaternion)
  Vec3 e1;     // axle direction
  Vec3 p_OA;   // axle centre from O
  Vec3 p_OP;   // block from O
  Vec3 rho;    // block from the axle foot D (r_{P/D})
  Vec3 t;      // d p_OP / d phi = e1 x rho
  Vec3 c_A;    // axle centre from the contact point
  Vec3 c_P;    // block from the contact point
  Vec3 w;      // shell angular velocity
  double phidot;
};
Kinematics kinematics(const Model& m, const StateVector& x);

// Motor torque on the block about +e1 for command u (clipped to [-1, 1]), SPEC §2.
double motor_torque(const Model& m, double u, double phidot);

// Mass matrix (D2) and passive generalized force (D3).
void mass_matrix_and_force(const Model& m, const Kinematics& k, Mat4& M, Vec4& f);

// Generalized accelerations (w_dot, phi_ddot) and the torque used.
struct Accelerations {
  Vec3 w_dot = Vec3::Zero();
  double phi_ddot = 0.0;
  double tau = 0.0;
};
Accelerations accelerations(const Model& m, const StateVector& x, double u);

struct ContactForce;
// x_dot for the integrators. Allocation-free. With `cf`, also the contact force at x
// (nearly free: it reuses the accelerations).
void state_derivative(const Model& m, const StateVector& x, double u, StateVector& x_dot,
                      ContactForce* cf = nullptr);

// Decay rate of phidot under the DC motor's back-EMF (plus viscous damping) while the
// driver is not current-limited: lambda = (tau_max / no_load_speed + c_damp) (M^-1)_44,
// the one stiff eigenvalue of the reduced system (1/s). Explicit integrators must keep
// lambda h small; for light blocks (small m_b r^2) it reaches thousands per second.
double motor_rate_stiffness(const Model& m, const StateVector& x);
// The same lambda from the right-hand side's own LDL^T (c / d_44, (M^-1)_44 being 1 / d_44):
// equal to motor_rate_stiffness up to rounding (tested: 1e-9 relative), at a third of the
// cost (no Eigen Kinematics, no LLT), for a screen that needs no exact bits.
double motor_rate_stiffness_estimate(const Model& m, const StateVector& x);
// The RK4 step allowed at x: h when lambda h <= limit, limit / lambda otherwise, lambda =
// motor_rate_stiffness (its bits fix the step count, so they are kept). Where the estimate
// says lambda h is below the limit by far more than rounding, lambda is not computed.
double stiffness_limited_step(const Model& m, const StateVector& x, double h, double limit);
// The same step with the estimate's last LDL^T pivot d_44 given: the right-hand side at x
// computes that pivot with the estimate's operations (rhs_kernel.hpp, ldlt_solve4), so the
// SIMD lanes take it from their first stage instead of assembling M again (same bits).
double stiffness_limited_step_from_pivot(const Model& m, const StateVector& x, double h,
                                         double limit, double pivot);

// Total energy: kinetic (1/2 nu^T M nu) plus potential with the floor at zero height.
double energy(const Model& m, const StateVector& x);
double kinetic_energy(const Model& m, const StateVector& x);

// Generalized momentum M nu: its first three entries are the angular momentum of the
// whole ball about the contact point (world); the last is conjugate to phidot.
Vec4 generalized_momentum(const Model& m, const StateVector& x);

// Contact force the rolling constraint needs (D5), and the two monitor quantities.
struct ContactForce {
  Vec3 F_C = Vec3::Zero();  // total force of the floor on the ball, world, N
  double normal = 0.0;      // N = F_C,z
  double tangential = 0.0;  // |F_t|
  // |F_t| / (mu N): > 1 means more friction than the floor can give; +inf when N <= 0.
  double friction_ratio = 0.0;
};
ContactForce contact_force(const Model& m, const StateVector& x, double u);
// The same from given state rates x_dot (their w_dot and phi_ddot entries), without the
// solve: for the CVODE root function, which has the rates of its interpolant.
ContactForce contact_force_from_rates(const Model& m, const StateVector& x,
                                      const StateVector& x_dot);

// The monitor quantities from a total floor force F_C.
ContactForce contact_from_force(const Model& m, const Vec3& F_C);

// Accelerations of the block and the ball's centre (world) at this state and command.
Vec3 block_acceleration(const Model& m, const StateVector& x, double u);

// IMU on the block (SPEC §3). IMU frame I = shell frame rotated by phi about e1.
struct ImuReading {
  Vec3 accel;                 // specific force a_P - g in I, m/s^2 (+g up at rest)
  Vec3 gyro;                  // block angular velocity (w + phidot e1) in I, rad/s
  Eigen::Quaterniond q_WI;    // IMU frame -> world
};
ImuReading imu(const Model& m, const StateVector& x, double u);
// imu() from the parts the right-hand side's kernel computes: e1 = R_WB e_x and
// a_P = block_acceleration(m, x, u) at x (the SIMD lanes' imu_lanes, same bits).
ImuReading imu_from_block_acceleration(const Model& m, const StateVector& x, const Vec3& e1,
                                       Vec3 a_P);

// Touchdown projection (SPEC §4). Given an arbitrary sampled velocity state (centre
// velocity v_WO, which need not satisfy rolling, shell w and phidot) at a pose, return the
// rolling state reached through an impulsive frictional contact at C: the impulse acts at
// C only, so the generalized momentum M nu about C is unchanged:
//   M(q) nu+ = sum_i V_i^T m_i v_i-  + [(I_s + I_ax(1 - e1 e1^T)) w-; 0].
StateVector touchdown(const Model& m, const Vec2& p_WO, const Eigen::Quaterniond& q_WB,
                      double phi, const Vec3& v_WO, const Vec3& w_WB_W, double phidot);

// Normalizes the quaternion part of x in place (used at integration restarts).
void normalize_quaternion(StateVector& x);

}  // namespace fizzy
