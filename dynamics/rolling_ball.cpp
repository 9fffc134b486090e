#include "dynamics/rolling_ball.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

#include "dynamics/rhs_kernel.hpp"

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

namespace {
using KinD = kernel::Kin<double>;

inline Vec3 to_vec(const kernel::V3<double>& v) { return Vec3(v.x, v.y, v.z); }
inline kernel::V3<double> from_vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

// All the kernel needs from x: cos and sin of phi are taken here, once per state.
inline KinD kin_of(const kernel::Consts<double>& c, const StateVector& x) {
  const double phi = x[kPhi];
  return kernel::kinematics(c, x.data(), std::cos(phi), std::sin(phi));
}

inline KinD from_kinematics(const Kinematics& k) {
  KinD o;
  o.e1 = from_vec(k.R_WB.col(0));
  o.e2 = from_vec(k.R_WB.col(1));
  o.e3 = from_vec(k.R_WB.col(2));
  o.p_OA = from_vec(k.p_OA);
  o.p_OP = from_vec(k.p_OP);
  o.rho = from_vec(k.rho);
  o.t = from_vec(k.t);
  o.c_A = from_vec(k.c_A);
  o.c_P = from_vec(k.c_P);
  o.w = from_vec(k.w);
  o.phidot = k.phidot;
  return o;
}

// acc = (w_dot, phi_ddot); returns the motor (or, braked, the brake) torque.
inline double solve(const Model& m, const kernel::Consts<double>& c, const KinD& k, double u,
                    double* acc) {
  if (m.design().motor_locked) {
    // Braked motor: phi_ddot = 0, the first three rows of (D1) alone.
    kernel::Sym4<double> M;
    double f[4];
    kernel::assemble(c, k, M, f);
    acc[0] = f[0];
    acc[1] = f[1];
    acc[2] = f[2];
    kernel::ldlt_solve3(M, acc);
    acc[3] = 0.0;
    return M.m03 * acc[0] + M.m13 * acc[1] + M.m23 * acc[2] - f[3];  // brake torque
  }
  const double uc = std::clamp(u, -1.0, 1.0);
  kernel::accelerations(c, k, uc, acc);
  return kernel::motor_torque(c, uc, k.phidot);
}

inline ContactForce contact_of(const Model& m, const kernel::Consts<double>& c, const KinD& k,
                               const double* acc) {
  return contact_from_force(m, to_vec(kernel::contact_force(c, k, acc)));
}
}  // namespace

Kinematics kinematics(const Model& m, const StateVector& x) {
  const KinD k = kin_of(kernel::constants_of(m), x);
  Kinematics o;
  o.R_WB.col(0) = to_vec(k.e1);
  o.R_WB.col(1) = to_vec(k.e2);
  o.R_WB.col(2) = to_vec(k.e3);
  o.e1 = to_vec(k.e1);
  o.p_OA = to_vec(k.p_OA);
  o.rho = to_vec(k.rho);
  o.t = to_vec(k.t);
  o.p_OP = to_vec(k.p_OP);
  o.c_A = to_vec(k.c_A);
  o.c_P = to_vec(k.c_P);
  o.w = to_vec(k.w);
  o.phidot = k.phidot;
  return o;
}

double motor_torque(const Model& m, double u, double phidot) {
  return kernel::motor_torque(kernel::constants_of(m), std::clamp(u, -1.0, 1.0), phidot);
}

void mass_matrix_and_force(const Model& m, const Kinematics& k, Mat4& M, Vec4& f) {
  kernel::Sym4<double> S;
  kernel::assemble(kernel::constants_of(m), from_kinematics(k), S, f.data());
  M << S.m00, S.m01, S.m02, S.m03,
       S.m01, S.m11, S.m12, S.m13,
       S.m02, S.m12, S.m22, S.m23,
       S.m03, S.m13, S.m23, S.m33;
}

Accelerations accelerations(const Model& m, const StateVector& x, double u) {
  const kernel::Consts<double> c = kernel::constants_of(m);
  double acc[4];
  Accelerations out;
  out.tau = solve(m, c, kin_of(c, x), u, acc);
  out.w_dot = Vec3(acc[0], acc[1], acc[2]);
  out.phi_ddot = acc[3];
  return out;
}

ContactForce contact_from_force(const Model& m, const Vec3& F_C) {
  ContactForce cf;
  cf.F_C = F_C;
  cf.normal = cf.F_C.z();
  cf.tangential = cf.F_C.head<2>().norm();
  cf.friction_ratio = cf.normal > 0.0 ? cf.tangential / (m.design().mu * cf.normal)
                                      : std::numeric_limits<double>::infinity();
  return cf;
}

void state_derivative(const Model& m, const StateVector& x, double u, StateVector& x_dot,
                      ContactForce* cf) {
  const kernel::Consts<double> c = kernel::constants_of(m);
  const KinD k = kin_of(c, x);
  double acc[4];
  solve(m, c, k, u, acc);
  kernel::state_rates(c, k, x.data(), acc, x_dot.data());
  if (cf) *cf = contact_of(m, c, k, acc);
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

namespace {
// c of lambda = c (M^-1)_44, or 0 where no back-EMF or damping acts (or the motor is braked).
double motor_rate_coefficient(const Model& m) {
  const Design& d = m.design();
  const double c = d.tau_max * m.inv_no_load_speed() + d.motor_damping;
  return c <= 0.0 || d.motor_locked ? 0.0 : c;
}

// The two lambdas differ by rounding only (~1e-15 relative for these well-conditioned
// 4 x 4 matrices; the test bounds it by 1e-9): below (1 - 1e-6) limit the exact one is
// below the limit too, and the step is h either way.
double screened_step(const Model& m, const StateVector& x, double h, double limit, double estimate) {
  constexpr double kScreen = 1.0 - 1e-6;
  if (estimate * h <= kScreen * limit) return h;
  const double lambda = motor_rate_stiffness(m, x);
  return lambda * h > limit ? limit / lambda : h;
}
}  // namespace

double motor_rate_stiffness_estimate(const Model& m, const StateVector& x) {
  const double c = motor_rate_coefficient(m);
  if (c == 0.0) return 0.0;
  const kernel::Consts<double> k = kernel::constants_of(m);
  kernel::Sym4<double> M;
  double f[4];
  kernel::assemble(k, kin_of(k, x), M, f);
  return c / kernel::ldlt_last_pivot4(M);
}

double stiffness_limited_step(const Model& m, const StateVector& x, double h, double limit) {
  return screened_step(m, x, h, limit, motor_rate_stiffness_estimate(m, x));
}

double stiffness_limited_step_from_pivot(const Model& m, const StateVector& x, double h,
                                         double limit, double pivot) {
  const double c = motor_rate_coefficient(m);
  return screened_step(m, x, h, limit, c == 0.0 ? 0.0 : c / pivot);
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

namespace {
// a_P = w_dot x c_P + phi_ddot t + beta_P at the kinematics k of x.
Vec3 block_acceleration_at(const Model& m, const kernel::Consts<double>& c, const KinD& k, double u) {
  double acc[4];
  solve(m, c, k, u, acc);
  kernel::V3<double> beta_A, beta_P;
  kernel::beta_terms(k, beta_A, beta_P);
  const kernel::V3<double> w_dot{acc[0], acc[1], acc[2]};
  return to_vec(kernel::cross(w_dot, k.c_P) + kernel::scale(acc[3], k.t) + beta_P);
}
}  // namespace

Vec3 block_acceleration(const Model& m, const StateVector& x, double u) {
  const kernel::Consts<double> c = kernel::constants_of(m);
  return block_acceleration_at(m, c, kin_of(c, x), u);
}

ContactForce contact_force(const Model& m, const StateVector& x, double u) {
  const kernel::Consts<double> c = kernel::constants_of(m);
  const KinD k = kin_of(c, x);
  double acc[4];
  solve(m, c, k, u, acc);
  return contact_of(m, c, k, acc);
}

ContactForce contact_force_from_rates(const Model& m, const StateVector& x,
                                      const StateVector& x_dot) {
  const kernel::Consts<double> c = kernel::constants_of(m);
  const double acc[4] = {x_dot[kWx], x_dot[kWy], x_dot[kWz], x_dot[kPhidot]};
  return contact_of(m, c, kin_of(c, x), acc);
}

ImuReading imu(const Model& m, const StateVector& x, double u) {
  // The kinematics once, for e1 and for a_P (kinematics(m, x).e1 is this k.e1, bit for bit).
  const kernel::Consts<double> c = kernel::constants_of(m);
  const KinD k = kin_of(c, x);
  return imu_from_block_acceleration(m, x, to_vec(k.e1), block_acceleration_at(m, c, k, u));
}

ImuReading imu_from_block_acceleration(const Model& m, const StateVector& x, const Vec3& e1,
                                       Vec3 a_P) {
  const Design& d = m.design();
  const Eigen::Quaterniond q_WB =
      Eigen::Quaterniond(x[kQw], x[kQx], x[kQy], x[kQz]).normalized();
  const Eigen::Quaterniond q_BI(Eigen::AngleAxisd(x[kPhi], Vec3::UnitX()));
  ImuReading out;
  out.q_WI = q_WB * q_BI;
  const Mat3 R_IW = out.q_WI.toRotationMatrix().transpose();
  a_P.z() += d.g;  // specific force: a - g_vec with g_vec = -g e_z
  out.accel = R_IW * a_P;
  const Vec3 w(x[kWx], x[kWy], x[kWz]);  // Kinematics::w
  out.gyro = R_IW * (w + x[kPhidot] * e1);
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
