#pragma once
// The right-hand side of dynamics/rolling_ball.hpp written once, as a template over the
// number type T: `double` for the scalar path (rolling_ball.cpp) and a pack of W doubles
// for the SIMD lanes (lanes_avx2.cpp). Internal to the dynamics library.
//
// Why one template: the lanes must reproduce the scalar trajectories bit for bit (trial
// results, success rates and arrival times may not depend on which lane or path ran a
// trial). IEEE +, -, *, /, sqrt are exact-rounded in both SSE2 scalar and AVX2 packed form,
// so the same sequence of operations gives the same bits, provided that
//  - the operation order is the same (one source: this file), written in the exact order
//    the former Eigen expressions evaluated (left to right; 3-vector reductions
//    (x + y) + z), so the scalar results are also the same as before the template;
//  - nothing is contracted into FMAs: the scalar build targets baseline x86-64 (no FMA),
//    and the lanes TU is compiled with -mavx2 -ffp-contract=off and without -mfma;
//  - cos/sin go lane by lane through the same libm calls (lane_map below).
// Everything here has internal linkage (unnamed namespace), so the double instantiation of
// the AVX2 TU can never be picked by the linker for the scalar path.
#include <cmath>

#include "dynamics/model.hpp"

namespace fizzy::kernel {
namespace {

// std::clamp's semantics; the pack type supplies its own overload (found by ADL).
inline double clamp_value(double v, double lo, double hi) { return v < lo ? lo : hi < v ? hi : v; }

template <class T>
struct V3 {
  T x, y, z;
};

template <class T>
inline V3<T> operator+(const V3<T>& a, const V3<T>& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
template <class T>
inline V3<T> operator-(const V3<T>& a, const V3<T>& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
template <class T, class S>
inline V3<T> scale(const S& s, const V3<T>& a) { return {s * a.x, s * a.y, s * a.z}; }
template <class T>
inline T dot(const V3<T>& a, const V3<T>& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
template <class T>
inline T squared_norm(const V3<T>& a) { return a.x * a.x + a.y * a.y + a.z * a.z; }
// Eigen's cross() component order.
template <class T>
inline V3<T> cross(const V3<T>& a, const V3<T>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

// The design constants the right-hand side reads, per lane (T) for the packs.
template <class T>
struct Consts {
  T R, a, b, r, m_s, m_a, m_b, g;
  T I_shell, I_axle, msR2, mbr2;     // k m_s R^2, m_a L^2/12, m_s R R, m_b r r
  T m_total;
  T tau_max, inv_w0, damping;        // motor: tau_max, 1/no_load_speed (0: ideal), c_damp
};

// The scalar constants of one model (the lanes gather them per lane).
inline Consts<double> constants_of(const Model& m) {
  const Design& d = m.design();
  Consts<double> c;
  c.R = d.R;
  c.a = d.a;
  c.b = d.b;
  c.r = d.r;
  c.m_s = d.m_s;
  c.m_a = d.m_a;
  c.m_b = d.m_b;
  c.g = d.g;
  c.I_shell = m.shell_inertia();
  c.I_axle = m.axle_inertia();
  c.msR2 = d.m_s * d.R * d.R;
  c.mbr2 = d.m_b * d.r * d.r;
  c.m_total = m.m_total();
  c.tau_max = d.tau_max;
  c.inv_w0 = m.inv_no_load_speed();
  c.damping = d.motor_damping;
  return c;
}

// Per-state kinematics (rolling_ball.hpp, Kinematics): e1..e3 are the columns of R_WB.
template <class T>
struct Kin {
  V3<T> e1, e2, e3, p_OA, p_OP, rho, t, c_A, c_P, w;
  T phidot;
};

// x: the 11 state entries (rolling_ball.hpp, StateIndex); c, s: cos and sin of x[6].
template <class T>
inline Kin<T> kinematics(const Consts<T>& m, const T* x, const T& c, const T& s) {
  Kin<T> k;
  // Rotation of the normalized quaternion without the square root: with s2 = 2/|q|^2,
  // R = 1 - s2 [(y^2+z^2), ...] is exact for any non-zero q.
  const T qw = x[2], qx = x[3], qy = x[4], qz = x[5];
  const T s2 = T(2.0) / (qw * qw + qx * qx + qy * qy + qz * qz);
  const T xx = s2 * qx * qx, yy = s2 * qy * qy, zz = s2 * qz * qz;
  const T xy = s2 * qx * qy, xz = s2 * qx * qz, yz = s2 * qy * qz;
  const T wx = s2 * qw * qx, wy = s2 * qw * qy, wz = s2 * qw * qz;
  const T one(1.0);
  k.e1 = {one - yy - zz, xy + wz, xz - wy};
  k.e2 = {xy - wz, one - xx - zz, yz + wx};
  k.e3 = {xz + wy, yz - wx, one - xx - yy};
  k.p_OA = scale(m.b, k.e2);
  k.rho = scale(m.r, scale(c, k.e2) + scale(s, k.e3));
  k.t = scale(m.r, scale(c, k.e3) - scale(s, k.e2));
  k.p_OP = k.p_OA + scale(m.a, k.e1) + k.rho;
  k.c_A = k.p_OA;
  k.c_A.z = k.c_A.z + m.R;
  k.c_P = k.p_OP;
  k.c_P.z = k.c_P.z + m.R;
  k.w = {x[7], x[8], x[9]};
  k.phidot = x[10];
  return k;
}

// Velocity-product accelerations (D4), with w x (w x p) = w (w.p) - p |w|^2.
template <class T>
inline void beta_terms(const Kin<T>& k, V3<T>& beta_A, V3<T>& beta_P) {
  const T ww = squared_norm(k.w);
  beta_A = scale(dot(k.w, k.p_OA), k.w) - scale(ww, k.p_OA);
  beta_P = scale(dot(k.w, k.p_OP), k.w) - scale(ww, k.p_OP) +
           scale(T(2.0) * k.phidot, cross(k.w, k.t)) - scale(k.phidot * k.phidot, k.rho);
}

// The ten distinct entries of the symmetric M (D2), row-major upper triangle.
template <class T>
struct Sym4 {
  T m00, m01, m02, m03, m11, m12, m13, m22, m23, m33;
};

// (D2) and (D3) without the motor torque, entry by entry.
template <class T>
inline void assemble(const Consts<T>& m, const Kin<T>& k, Sym4<T>& M, T* f) {
  const V3<T>& e1 = k.e1;
  const V3<T>& cA = k.c_A;
  const V3<T>& cP = k.c_P;
  const T Iax = m.I_axle, ma = m.m_a, mb = m.m_b;
  // I_s 1 + I_ax (1 - e1 e1^T) + m_s R^2 (1 - ez ez^T) + sum m_i (|c_i|^2 1 - c_i c_i^T)
  const T diag = m.I_shell + Iax + ma * squared_norm(cA) + mb * squared_norm(cP);
  M.m00 = diag + m.msR2 - Iax * e1.x * e1.x - ma * cA.x * cA.x - mb * cP.x * cP.x;
  M.m11 = diag + m.msR2 - Iax * e1.y * e1.y - ma * cA.y * cA.y - mb * cP.y * cP.y;
  M.m22 = diag - Iax * e1.z * e1.z - ma * cA.z * cA.z - mb * cP.z * cP.z;
  M.m01 = -Iax * e1.x * e1.y - ma * cA.x * cA.y - mb * cP.x * cP.y;
  M.m02 = -Iax * e1.x * e1.z - ma * cA.x * cA.z - mb * cP.x * cP.z;
  M.m12 = -Iax * e1.y * e1.z - ma * cA.y * cA.z - mb * cP.y * cP.z;
  const V3<T> Mwp = scale(mb, cross(cP, k.t));
  M.m03 = Mwp.x;
  M.m13 = Mwp.y;
  M.m23 = Mwp.z;
  M.m33 = m.mbr2;
  // (D3); -w x (I_ax (1 - e1 e1^T) w) = I_ax (e1.w) (w x e1).
  V3<T> beta_A, beta_P;
  beta_terms(k, beta_A, beta_P);
  beta_A.z = beta_A.z + m.g;  // now g e_z + beta_i
  beta_P.z = beta_P.z + m.g;
  const V3<T> fw = scale(-ma, cross(cA, beta_A)) - scale(mb, cross(cP, beta_P)) +
                   scale(Iax * dot(e1, k.w), cross(k.w, e1));
  f[0] = fw.x;
  f[1] = fw.y;
  f[2] = fw.z;
  f[3] = -mb * dot(k.t, beta_P);
}

// In-place LDL^T solve of M x = b (4 x 4, SPD); the last pivot d3 into *last_pivot if given
// (ldlt_last_pivot4's value: the same operations).
template <class T>
inline void ldlt_solve4(const Sym4<T>& M, T* b, T* last_pivot = nullptr) {
  const T d0 = M.m00;
  const T l10 = M.m01 / d0, l20 = M.m02 / d0, l30 = M.m03 / d0;
  const T d1 = M.m11 - l10 * M.m01;
  const T l21 = (M.m12 - l20 * M.m01) / d1;
  const T d2 = M.m22 - l20 * M.m02 - l21 * l21 * d1;
  b[1] = b[1] - l10 * b[0];
  b[2] = b[2] - (l20 * b[0] + l21 * b[1]);
  const T l31 = (M.m13 - l30 * M.m01) / d1;
  const T l32 = (M.m23 - l30 * M.m02 - l31 * l21 * d1) / d2;
  const T d3 = M.m33 - l30 * M.m03 - l31 * l31 * d1 - l32 * l32 * d2;
  if (last_pivot) *last_pivot = d3;
  b[3] = b[3] - (l30 * b[0] + l31 * b[1] + l32 * b[2]);
  b[3] = b[3] / d3;
  b[2] = b[2] / d2 - l32 * b[3];
  b[1] = b[1] / d1 - l21 * b[2] - l31 * b[3];
  b[0] = b[0] / d0 - l10 * b[1] - l20 * b[2] - l30 * b[3];
}

// The last pivot d3 of ldlt_solve4's factorization ((M^-1)_33 = 1 / d3).
template <class T>
inline T ldlt_last_pivot4(const Sym4<T>& M) {
  const T d0 = M.m00;
  const T l10 = M.m01 / d0, l20 = M.m02 / d0, l30 = M.m03 / d0;
  const T d1 = M.m11 - l10 * M.m01;
  const T l21 = (M.m12 - l20 * M.m01) / d1;
  const T d2 = M.m22 - l20 * M.m02 - l21 * l21 * d1;
  const T l31 = (M.m13 - l30 * M.m01) / d1;
  const T l32 = (M.m23 - l30 * M.m02 - l31 * l21 * d1) / d2;
  return M.m33 - l30 * M.m03 - l31 * l31 * d1 - l32 * l32 * d2;
}

// Same for the leading 3 x 3 block (braked motor).
template <class T>
inline void ldlt_solve3(const Sym4<T>& M, T* b) {
  const T d0 = M.m00;
  const T l10 = M.m01 / d0, l20 = M.m02 / d0;
  const T d1 = M.m11 - l10 * M.m01;
  const T l21 = (M.m12 - l20 * M.m01) / d1;
  const T d2 = M.m22 - l20 * M.m02 - l21 * l21 * d1;
  b[1] = b[1] - l10 * b[0];
  b[2] = b[2] - (l20 * b[0] + l21 * b[1]);
  b[2] = b[2] / d2;
  b[1] = b[1] / d1 - l21 * b[2];
  b[0] = b[0] / d0 - l10 * b[1] - l20 * b[2];
}

// Motor torque (SPEC §2) for the clipped command uc in [-1, 1]: the driver's current
// limit clamps a DC motor; for the ideal source (inv_w0 = 0) |tau_max uc| <= tau_max
// already, so the clamp is exact there too and every lane can take it.
template <class T>
inline T motor_torque(const Consts<T>& m, const T& uc, const T& phidot) {
  T tau = m.tau_max * (uc - phidot * m.inv_w0);
  tau = clamp_value(tau, -m.tau_max, m.tau_max);
  return tau - m.damping * phidot;
}

// Accelerations of an unbraked ball: w_dot (3), phi_ddot; uc is the clipped command. With
// last_pivot: M's last LDL^T pivot there (the stiffness estimate's, ldlt_last_pivot4).
template <class T>
inline void accelerations(const Consts<T>& m, const Kin<T>& k, const T& uc, T* acc,
                          T* last_pivot = nullptr) {
  Sym4<T> M;
  assemble(m, k, M, acc);
  acc[3] = acc[3] + motor_torque(m, uc, k.phidot);
  ldlt_solve4(M, acc, last_pivot);
}

// x_dot from the state and the accelerations.
template <class T>
inline void state_rates(const Consts<T>& m, const Kin<T>& k, const T* x, const T* acc, T* xd) {
  xd[0] = m.R * k.w.y;
  xd[1] = -m.R * k.w.x;
  // q_dot = 1/2 (0, w) (x) q  (w in world: left multiplication)
  const T qw = x[2], qx = x[3], qy = x[4], qz = x[5];
  const T wx = k.w.x, wy = k.w.y, wz = k.w.z;
  const T half(0.5);
  xd[2] = half * (-wx * qx - wy * qy - wz * qz);
  xd[3] = half * (wx * qw + wy * qz - wz * qy);
  xd[4] = half * (-wx * qz + wy * qw + wz * qx);
  xd[5] = half * (wx * qy - wy * qx + wz * qw);
  xd[6] = k.phidot;
  xd[7] = acc[0];
  xd[8] = acc[1];
  xd[9] = acc[2];
  xd[10] = acc[3];
}

// (D5): total floor force F_C from the accelerations solved at this state.
template <class T>
inline V3<T> contact_force(const Consts<T>& m, const Kin<T>& k, const T* acc) {
  V3<T> beta_A, beta_P;
  beta_terms(k, beta_A, beta_P);
  const V3<T> w_dot{acc[0], acc[1], acc[2]};
  const V3<T> a_O{acc[1] * m.R, -acc[0] * m.R, T(0.0)};  // w_dot x (R e_z)
  const V3<T> a_A = cross(w_dot, k.c_A) + beta_A;
  const V3<T> a_P = cross(w_dot, k.c_P) + scale(acc[3], k.t) + beta_P;
  V3<T> F = scale(m.m_s, a_O) + scale(m.m_a, a_A) + scale(m.m_b, a_P);
  F.z = F.z + m.m_total * m.g;
  return F;
}

}  // namespace
}  // namespace fizzy::kernel
