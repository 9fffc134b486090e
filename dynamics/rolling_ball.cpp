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
  // Rotation of the normalized quaternion without the square root: with s = 2/|q|^2,
  // R = 1 - s [(y^2+z^2), ...] is exact for any non-zero q.
  const double qw = x[kQw], qx = x[kQx], qy = x[kQy], qz = x[kQz];
  const double s2 = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz);
  const double xx = s2 * qx * qx, yy = s2 * qy * qy, zz = s2 * qz * qz;
  const double xy = s2 * qx * qy, xz = s2 * qx * qz, yz = s2 * qy * qz;
  const double wx = s2 * qw * qx, wy = s2 * qw * qy, wz = s2 * qw * qz;
  k.R_WB << 1.0 - yy - zz, xy - wz, xz + wy,
            xy + wz, 1.0 - xx - zz, yz - wx,
            xz - wy, yz + wx, 1.0 - xx - yy;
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
// Velocity-product accelerations (D4), with w x (w x p) = w (w.p) - p |w|^2.
inline void beta_terms(const Kinematics& k, Vec3& beta_A, Vec3& beta_P) {
  const double ww = k.w.squaredNorm();
  beta_A = k.w * k.w.dot(k.p_OA) - ww * k.p_OA;
  beta_P = k.w * k.w.dot(k.p_OP) - ww * k.p_OP + (2.0 * k.phidot) * k.w.cross(k.t) -
           (k.phidot * k.phidot) * k.rho;
}

// The ten distinct entries of the symmetric M (D2), row-major upper triangle.
struct SymMat4 {
  double m00, m01, m02, m03, m11, m12, m13, m22, m23, m33;
};

// (D2) and (D3) without the motor torque. Built entry by entry: the RHS budget is
// ~100 ns, and the Eigen expression with outer products costs twice that.
inline void assemble(const Model& m, const Kinematics& k, SymMat4& M, Vec4& f) {
  const Design& d = m.design();
  const Vec3& e1 = k.e1;
  const Vec3& cA = k.c_A;
  const Vec3& cP = k.c_P;
  const double Iax = m.axle_inertia(), ma = d.m_a, mb = d.m_b;
  // I_s 1 + I_ax (1 - e1 e1^T) + m_s R^2 (1 - ez ez^T) + sum m_i (|c_i|^2 1 - c_i c_i^T)
  const double msR2 = d.m_s * d.R * d.R;
  const double diag = m.shell_inertia() + Iax + ma * cA.squaredNorm() + mb * cP.squaredNorm();
  M.m00 = diag + msR2 - Iax * e1.x() * e1.x() - ma * cA.x() * cA.x() - mb * cP.x() * cP.x();
  M.m11 = diag + msR2 - Iax * e1.y() * e1.y() - ma * cA.y() * cA.y() - mb * cP.y() * cP.y();
  M.m22 = diag - Iax * e1.z() * e1.z() - ma * cA.z() * cA.z() - mb * cP.z() * cP.z();
  M.m01 = -Iax * e1.x() * e1.y() - ma * cA.x() * cA.y() - mb * cP.x() * cP.y();
  M.m02 = -Iax * e1.x() * e1.z() - ma * cA.x() * cA.z() - mb * cP.x() * cP.z();
  M.m12 = -Iax * e1.y() * e1.z() - ma * cA.y() * cA.z() - mb * cP.y() * cP.z();
  const Vec3 Mwp = mb * cP.cross(k.t);
  M.m03 = Mwp.x();
  M.m13 = Mwp.y();
  M.m23 = Mwp.z();
  M.m33 = mb * d.r * d.r;
  // (D3); -w x (I_ax (1 - e1 e1^T) w) = I_ax (e1.w) (w x e1).
  Vec3 beta_A, beta_P;
  beta_terms(k, beta_A, beta_P);
  beta_A.z() += d.g;  // now g e_z + beta_i
  beta_P.z() += d.g;
  f.head<3>() = -ma * cA.cross(beta_A) - mb * cP.cross(beta_P) +
                (Iax * e1.dot(k.w)) * k.w.cross(e1);
  f[3] = -mb * k.t.dot(beta_P);
}

// In-place LDL^T solve of M x = b for the leading n x n block (n = 3 or 4); M is SPD.
inline void ldlt_solve(const SymMat4& M, double* b, int n) {
  const double d0 = M.m00;
  const double l10 = M.m01 / d0, l20 = M.m02 / d0, l30 = M.m03 / d0;
  const double d1 = M.m11 - l10 * M.m01;
  const double l21 = (M.m12 - l20 * M.m01) / d1;
  const double d2 = M.m22 - l20 * M.m02 - l21 * l21 * d1;
  // forward substitution L y = b
  b[1] -= l10 * b[0];
  b[2] -= l20 * b[0] + l21 * b[1];
  if (n == 4) {
    const double l31 = (M.m13 - l30 * M.m01) / d1;
    const double l32 = (M.m23 - l30 * M.m02 - l31 * l21 * d1) / d2;
    const double d3 = M.m33 - l30 * M.m03 - l31 * l31 * d1 - l32 * l32 * d2;
    b[3] -= l30 * b[0] + l31 * b[1] + l32 * b[2];
    b[3] /= d3;
    b[2] = b[2] / d2 - l32 * b[3];
    b[1] = b[1] / d1 - l21 * b[2] - l31 * b[3];
    b[0] = b[0] / d0 - l10 * b[1] - l20 * b[2] - l30 * b[3];
  } else {
    b[2] /= d2;
    b[1] = b[1] / d1 - l21 * b[2];
    b[0] = b[0] / d0 - l10 * b[1] - l20 * b[2];
  }
}
}  // namespace

void mass_matrix_and_force(const Model& m, const Kinematics& k, Mat4& M, Vec4& f) {
  SymMat4 S;
  assemble(m, k, S, f);
  M << S.m00, S.m01, S.m02, S.m03,
       S.m01, S.m11, S.m12, S.m13,
       S.m02, S.m12, S.m22, S.m23,
       S.m03, S.m13, S.m23, S.m33;
}

namespace {
Accelerations solve_accelerations(const Model& m, const Kinematics& k, double u) {
  SymMat4 M;
  Vec4 f;
  assemble(m, k, M, f);
  Accelerations acc;
  if (m.design().motor_locked) {
    // Braked motor: phi_ddot = 0, the first three rows of (D1) alone.
    Vec3 w_dot = f.head<3>();
    ldlt_solve(M, w_dot.data(), 3);
    acc.w_dot = w_dot;
    acc.phi_ddot = 0.0;
    acc.tau = M.m03 * w_dot.x() + M.m13 * w_dot.y() + M.m23 * w_dot.z() - f[3];  // brake torque
    return acc;
  }
  acc.tau = motor_torque(m, u, k.phidot);
  f[3] += acc.tau;
  ldlt_solve(M, f.data(), 4);
  acc.w_dot = f.head<3>();
  acc.phi_ddot = f[3];
  return acc;
}
}  // namespace

Accelerations accelerations(const Model& m, const StateVector& x, double u) {
  return solve_accelerations(m, kinematics(m, x), u);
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
  const Accelerations acc = solve_accelerations(m, k, u);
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

double motor_rate_stiffness(const Model& m, const StateVector& x) {
  const Design& d = m.design();
  const double c = d.tau_max * m.inv_no_load_speed() + d.motor_damping;
  if (c <= 0.0 || d.motor_locked) return 0.0;
  const Kinematics k = kinematics(m, x);
  Mat4 M;
  Vec4 f;
  mass_matrix_and_force(m, k, M, f);
  return c * M.llt().solve(Vec4::UnitW())[3];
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
  const Accelerations acc = solve_accelerations(m, k, u);
  Vec3 beta_A, beta_P;
  beta_terms(k, beta_A, beta_P);
  return acc.w_dot.cross(k.c_P) + acc.phi_ddot * k.t + beta_P;
}

ContactForce contact_force(const Model& m, const StateVector& x, double u) {
  const Kinematics k = kinematics(m, x);
  return contact_from(m, k, solve_accelerations(m, k, u));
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
