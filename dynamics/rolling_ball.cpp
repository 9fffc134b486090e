#include "dynamics/rolling_ball.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

namespace fizzy {

StateVector to_vector(const BallState& s) {
  StateVector x;
  x << s.p_WO.x(), s.p_WO.y(), s.q_WB.w(), s.q_WB.x(), s.q_WB.y(), s.q_WB.z(), s.phi,
      s.w_WB_W.x(), s.w_WB_W.y(), s.w_WB_W.z(), s.phidot;
  return x;
}

BallState from_vector(const StateVector& x) {
  BallState s;
  s.p_WO = Vec2(x[kX], x[kY]);
  s.q_WB = Eigen::Quaterniond(x[kQw], x[kQx], x[kQy], x[kQz]);
  s.phi = x[kPhi];
  s.w_WB_W = Vec3(x[kWx], x[kWy], x[kWz]);
  s.phidot = x[kPhidot];
  return s;
}

void normalize_quaternion(StateVector& x) { x.segment<4>(kQw).normalize(); }

Kinematics kinematics(const Model& m, const StateVector& x) {
  const Design& d = m.design();
  Kinematics k;
  k.R_WB = Eigen::Quaterniond(x[kQw], x[kQx], x[kQy], x[kQz]).normalized().toRotationMatrix();
  const double c = std::cos(x[kPhi]), s = std::sin(x[kPhi]);
  const auto e2 = k.R_WB.col(1), e3 = k.R_WB.col(2);
  k.e1 = k.R_WB.col(0);
  k.p_OA = d.b * e2;
  k.rho = d.r * (c * e2 + s * e3);
  k.t = d.r * (c * e3 - s * e2);
  k.p_OP = k.p_OA + d.a * k.e1 + k.rho;
  k.c_A = k.p_OA;
  k.c_A.z() += d.R;
  k.c_P = k.p_OP;
  k.c_P.z() += d.R;
  k.w = x.segment<3>(kWx);
  k.phidot = x[kPhidot];
  return k;
}

double motor_torque(const Model& m, double u, double phidot) {
  const Design& d = m.design();
  const double uc = std::clamp(u, -1.0, 1.0);
  double tau = d.tau_max * (uc - phidot * m.inv_no_load_speed());
  if (m.dc_motor()) tau = std::clamp(tau, -d.tau_max, d.tau_max);  // driver current limit
  return tau - d.motor_damping * phidot;
}

namespace {
// |c|^2 1 - c c^T: the point-mass inertia about the contact point, per unit mass.
inline Mat3 point_inertia(const Vec3& c) {
  Mat3 J = -c * c.transpose();
  J.diagonal().array() += c.squaredNorm();
  return J;
}

// Velocity-product accelerations (D4).
inline void beta_terms(const Kinematics& k, Vec3& beta_A, Vec3& beta_P) {
  beta_A = k.w.cross(k.w.cross(k.p_OA));
  beta_P = k.w.cross(k.w.cross(k.p_OP)) + 2.0 * k.phidot * k.w.cross(k.t) -
           k.phidot * k.phidot * k.rho;
}
}  // namespace

void mass_matrix_and_force(const Model& m, const Kinematics& k, Mat4& M, Vec4& f) {
  const Design& d = m.design();
  // (D2)
  Mat3 Mww = m.axle_inertia() * (Mat3::Identity() - k.e1 * k.e1.transpose());
  Mww.diagonal().array() += m.shell_inertia();
  // Shell centre O: c_O = R e_z -> m_s R^2 (1 - e_z e_z^T).
  Mww(0, 0) += d.m_s * d.R * d.R;
  Mww(1, 1) += d.m_s * d.R * d.R;
  Mww += d.m_a * point_inertia(k.c_A) + d.m_b * point_inertia(k.c_P);
  M.topLeftCorner<3, 3>() = Mww;
  const Vec3 Mwp = d.m_b * k.c_P.cross(k.t);
  M.block<3, 1>(0, 3) = Mwp;
  M.block<1, 3>(3, 0) = Mwp.transpose();
  M(3, 3) = d.m_b * d.r * d.r;

  // (D3)
  Vec3 beta_A, beta_P;
  beta_terms(k, beta_A, beta_P);
  const Vec3 gz(0.0, 0.0, d.g);
  const Vec3 Iax_w = m.axle_inertia() * (k.w - k.e1 * k.e1.dot(k.w));
  f.head<3>() = -d.m_a * k.c_A.cross(gz + beta_A) - d.m_b * k.c_P.cross(gz + beta_P) -
                k.w.cross(Iax_w);
  f[3] = -d.m_b * k.t.dot(gz + beta_P);
}

namespace {
Accelerations solve_accelerations(const Model& m, const Kinematics& k, double u, Mat4& M,
                                  Vec4& f) {
  mass_matrix_and_force(m, k, M, f);
  Accelerations acc;
  if (m.design().motor_locked) {
    // Braked motor: phi_ddot = 0, the first three rows of (D1) alone.
    acc.w_dot = M.topLeftCorner<3, 3>().llt().solve(f.head<3>());
    acc.phi_ddot = 0.0;
    acc.tau = (M.block<1, 3>(3, 0) * acc.w_dot)(0) - f[3];  // torque the brake supplies
    return acc;
  }
  acc.tau = motor_torque(m, u, k.phidot);
  f[3] += acc.tau;
  const Vec4 nu_dot = M.llt().solve(f);
  acc.w_dot = nu_dot.head<3>();
  acc.phi_ddot = nu_dot[3];
  return acc;
}
}  // namespace

Accelerations accelerations(const Model& m, const StateVector& x, double u) {
  const Kinematics k = kinematics(m, x);
  Mat4 M;
  Vec4 f;
  return solve_accelerations(m, k, u, M, f);
}

namespace {
// (D5) from the accelerations already solved at this state.
ContactForce contact_from(const Model& m, const Kinematics& k, const Accelerations& acc) {
  const Design& d = m.design();
  Vec3 beta_A, beta_P;
  beta_terms(k, beta_A, beta_P);
  const Vec3 a_O(acc.w_dot.y() * d.R, -acc.w_dot.x() * d.R, 0.0);  // w_dot x (R e_z)
  const Vec3 a_A = acc.w_dot.cross(k.c_A) + beta_A;
  const Vec3 a_P = acc.w_dot.cross(k.c_P) + acc.phi_ddot * k.t + beta_P;
  ContactForce cf;
  cf.F_C = d.m_s * a_O + d.m_a * a_A + d.m_b * a_P;
  cf.F_C.z() += m.m_total() * d.g;
  cf.normal = cf.F_C.z();
  cf.tangential = cf.F_C.head<2>().norm();
  cf.friction_ratio = cf.normal > 0.0 ? cf.tangential / (d.mu * cf.normal)
                                      : std::numeric_limits<double>::infinity();
  return cf;
}
}  // namespace

void state_derivative(const Model& m, const StateVector& x, double u, StateVector& x_dot,
                      ContactForce* cf) {
  const Kinematics k = kinematics(m, x);
  Mat4 M;
  Vec4 f;
  const Accelerations acc = solve_accelerations(m, k, u, M, f);
  const double R = m.design().R;
  x_dot[kX] = R * k.w.y();
  x_dot[kY] = -R * k.w.x();
  // q_dot = 1/2 (0, w) (x) q  (w in world: left multiplication)
  const double qw = x[kQw], qx = x[kQx], qy = x[kQy], qz = x[kQz];
  const double wx = k.w.x(), wy = k.w.y(), wz = k.w.z();
  x_dot[kQw] = 0.5 * (-wx * qx - wy * qy - wz * qz);
  x_dot[kQx] = 0.5 * (wx * qw + wy * qz - wz * qy);
  x_dot[kQy] = 0.5 * (-wx * qz + wy * qw + wz * qx);
  x_dot[kQz] = 0.5 * (wx * qy - wy * qx + wz * qw);
  x_dot[kPhi] = k.phidot;
  x_dot.segment<3>(kWx) = acc.w_dot;
  x_dot[kPhidot] = acc.phi_ddot;
  if (cf) *cf = contact_from(m, k, acc);
}

double kinetic_energy(const Model& m, const StateVector& x) {
  const Kinematics k = kinematics(m, x);
  Mat4 M;
  Vec4 f;
  mass_matrix_and_force(m, k, M, f);
  const Vec4 nu = x.segment<4>(kWx);
  return 0.5 * nu.dot(M * nu);
}

double energy(const Model& m, const StateVector& x) {
  const Design& d = m.design();
  const Kinematics k = kinematics(m, x);
  const double V = d.g * (d.m_s * d.R + d.m_a * k.c_A.z() + d.m_b * k.c_P.z());
  return kinetic_energy(m, x) + V;
}

Vec4 generalized_momentum(const Model& m, const StateVector& x) {
  const Kinematics k = kinematics(m, x);
  Mat4 M;
  Vec4 f;
  mass_matrix_and_force(m, k, M, f);
  return M * x.segment<4>(kWx);
}

Vec3 block_acceleration(const Model& m, const StateVector& x, double u) {
  const Kinematics k = kinematics(m, x);
  Mat4 M;
  Vec4 f;
  const Accelerations acc = solve_accelerations(m, k, u, M, f);
  Vec3 beta_A, beta_P;
  beta_terms(k, beta_A, beta_P);
  return acc.w_dot.cross(k.c_P) + acc.phi_ddot * k.t + beta_P;
}

ContactForce contact_force(const Model& m, const StateVector& x, double u) {
  const Kinematics k = kinematics(m, x);
  Mat4 M;
  Vec4 f;
  return contact_from(m, k, solve_accelerations(m, k, u, M, f));
}

ImuReading imu(const Model& m, const StateVector& x, double u) {
  const Design& d = m.design();
  const Kinematics k = kinematics(m, x);
  const Eigen::Quaterniond q_WB =
      Eigen::Quaterniond(x[kQw], x[kQx], x[kQy], x[kQz]).normalized();
  const Eigen::Quaterniond q_BI(Eigen::AngleAxisd(x[kPhi], Vec3::UnitX()));
  ImuReading out;
  out.q_WI = q_WB * q_BI;
  const Mat3 R_IW = out.q_WI.toRotationMatrix().transpose();
  Vec3 a_P = block_acceleration(m, x, u);
  a_P.z() += d.g;  // specific force: a - g_vec with g_vec = -g e_z
  out.accel = R_IW * a_P;
  out.gyro = R_IW * (k.w + k.phidot * k.e1);
  return out;
}

StateVector touchdown(const Model& m, const Vec2& p_WO, const Eigen::Quaterniond& q_WB,
                      double phi, const Vec3& v_WO, const Vec3& w_WB_W, double phidot) {
  const Design& d = m.design();
  BallState s;
  s.p_WO = p_WO;
  s.q_WB = q_WB.normalized();
  s.phi = phi;
  s.w_WB_W = w_WB_W;
  s.phidot = d.motor_locked ? 0.0 : phidot;
  StateVector x = to_vector(s);
  const Kinematics k = kinematics(m, x);
  // Pre-impact velocities of the three mass points.
  const Vec3 v_A = v_WO + w_WB_W.cross(k.p_OA);
  const Vec3 v_P = v_WO + w_WB_W.cross(k.p_OP) + s.phidot * k.t;
  const Vec3 cO(0.0, 0.0, d.R);
  Vec4 p;
  p.head<3>() = d.m_s * cO.cross(v_WO) + d.m_a * k.c_A.cross(v_A) + d.m_b * k.c_P.cross(v_P) +
                m.shell_inertia() * w_WB_W +
                m.axle_inertia() * (w_WB_W - k.e1 * k.e1.dot(w_WB_W));
  p[3] = d.m_b * k.t.dot(v_P);
  Mat4 M;
  Vec4 f;
  mass_matrix_and_force(m, k, M, f);
  if (d.motor_locked) {
    x.segment<3>(kWx) = M.topLeftCorner<3, 3>().llt().solve(p.head<3>());
    x[kPhidot] = 0.0;
  } else {
    x.segment<4>(kWx) = M.llt().solve(p);
  }
  return x;
}

}  // namespace fizzy
