// The lanes' right-hand side on AVX2: dynamics/rhs_kernel.hpp instantiated with a pack of
// four doubles. Compiled with -mavx2 -ffp-contract=off and without -mfma (see
// dynamics/CMakeLists.txt): packed IEEE +, -, *, /, sqrt round exactly like the scalar
// SSE2 ones, and no FMA contraction changes a lane's bits against the scalar path. Called
// only after a run-time check that the CPU has AVX2 (dynamics/lanes.cpp).
#include <immintrin.h>

#include <cmath>
#include <type_traits>

namespace fizzy::kernel {
namespace {
struct P4 {
  __m256d v;
  P4() = default;
  explicit P4(double d) : v(_mm256_set1_pd(d)) {}
  P4(__m256d x) : v(x) {}  // NOLINT: implicit from the register type
};
inline P4 operator+(P4 a, P4 b) { return _mm256_add_pd(a.v, b.v); }
inline P4 operator-(P4 a, P4 b) { return _mm256_sub_pd(a.v, b.v); }
inline P4 operator*(P4 a, P4 b) { return _mm256_mul_pd(a.v, b.v); }
inline P4 operator/(P4 a, P4 b) { return _mm256_div_pd(a.v, b.v); }
// Negation flips the sign bit, exactly as the scalar unary minus.
inline P4 operator-(P4 a) { return _mm256_xor_pd(a.v, _mm256_set1_pd(-0.0)); }
// std::clamp(v, lo, hi) = v < lo ? lo : hi < v ? hi : v, lane by lane.
inline P4 clamp_value(P4 v, P4 lo, P4 hi) {
  const __m256d below = _mm256_cmp_pd(v.v, lo.v, _CMP_LT_OQ);
  const __m256d above = _mm256_cmp_pd(hi.v, v.v, _CMP_LT_OQ);
  __m256d r = _mm256_blendv_pd(v.v, hi.v, above);
  return _mm256_blendv_pd(r, lo.v, below);
}
}  // namespace
}  // namespace fizzy::kernel

#include "dynamics/lanes_soa.hpp"
#include "dynamics/rhs_kernel.hpp"

namespace fizzy::detail {

using kernel::P4;

void rhs_lanes_avx2(const double* const* consts, const double* const* x, const double* uc,
                    double* const* x_dot, double* F, double* pivot) {
  // Structure of arrays: entry j of the four lanes in one register.
  kernel::Consts<P4> c;
  P4* cv = reinterpret_cast<P4*>(&c);
  for (int j = 0; j < 16; ++j) {
    cv[j] = _mm256_set_pd(consts[3][j], consts[2][j], consts[1][j], consts[0][j]);
  }
  P4 X[11];
  for (int j = 0; j < 11; ++j) X[j] = _mm256_set_pd(x[3][j], x[2][j], x[1][j], x[0][j]);
  // cos and sin lane by lane through the same libm calls as the scalar path.
  alignas(32) double cs[4], sn[4];
  for (int i = 0; i < 4; ++i) {
    const double phi = x[i][6];
    cs[i] = std::cos(phi);
    sn[i] = std::sin(phi);
  }
  const kernel::Kin<P4> k = kernel::kinematics(c, X, P4(_mm256_load_pd(cs)), P4(_mm256_load_pd(sn)));
  P4 acc[4], d3;
  kernel::accelerations(c, k, P4(_mm256_loadu_pd(uc)), acc, &d3);
  if (pivot) _mm256_storeu_pd(pivot, d3.v);
  P4 XD[11];
  kernel::state_rates(c, k, X, acc, XD);
  alignas(32) double out[4];
  for (int j = 0; j < 11; ++j) {
    _mm256_store_pd(out, XD[j].v);
    for (int i = 0; i < 4; ++i) x_dot[i][j] = out[i];
  }
  if (F) {
    const kernel::V3<P4> f = kernel::contact_force(c, k, acc);
    const P4* fc[3] = {&f.x, &f.y, &f.z};
    for (int j = 0; j < 3; ++j) {
      _mm256_store_pd(out, fc[j]->v);
      for (int i = 0; i < 4; ++i) F[3 * i + j] = out[i];
    }
  }
}

namespace {
inline P4 load(const double* p) { return _mm256_load_pd(p); }
inline void store(double* p, P4 v) { _mm256_store_pd(p, v.v); }

// cos and sin of phi lane by lane through libm, as the scalar path takes them, for the live
// lanes only (the others get 1 and 0; their results are not used).
__attribute__((always_inline)) inline void cos_sin_of_live(P4 phi, int live, P4& cs_out, P4& sn_out) {
  alignas(32) double ph[4], cs[4] = {1.0, 1.0, 1.0, 1.0}, sn[4] = {0.0, 0.0, 0.0, 0.0};
  store(ph, phi);
  for (int i = 0; i < 4; ++i) {
    if (live & (1 << i)) {
      cs[i] = std::cos(ph[i]);
      sn[i] = std::sin(ph[i]);
    }
  }
  cs_out = load(cs);
  sn_out = load(sn);
}

// The kernel's kinematics of the four lanes at X (cos_sin_of_live of X[6]).
__attribute__((always_inline)) inline kernel::Kin<P4> kinematics_of_live(const kernel::Consts<P4>& c, const P4* X,
                                                                        int live) {
  P4 cs, sn;
  cos_sin_of_live(X[6], live, cs, sn);
  return kernel::kinematics(c, X, cs, sn);
}

// One right-hand side of the four lanes at X (the stage state): the derivative into K and,
// with F, the contact force (kinematics_of_live: libm for the live lanes only). With pivot:
// the mass matrix's last LDL^T pivot there (the RK4 stiffness screen's).
__attribute__((always_inline)) inline void stage(const kernel::Consts<P4>& c, P4 uc, const P4* X, int live, P4* K,
                  kernel::V3<P4>* F, P4* pivot = nullptr) {
  const kernel::Kin<P4> k = kinematics_of_live(c, X, live);
  P4 acc[4];
  kernel::accelerations(c, k, uc, acc, pivot);
  kernel::state_rates(c, k, X, acc, K);
  if (F) *F = kernel::contact_force(c, k, acc);
}

// One stage at X, whose cos and sin of X[6] are cs, sn: the derivative into K, with F the
// contact force, with pivot the last LDL^T pivot. Before the stage's accelerations (whose
// LDL^T solve, eight dependent divisions, is the long dependency chain), cs and sn become
// those of the next stage's angle next_angle(X), so that libm's work overlaps the solve.
// The next stage state's entry 6 is x6 + a k[6] with k[6] = X[10] (state_rates copies
// phidot): it does not wait for the accelerations.
struct NoNextStage {
  P4 operator()(const P4*) const { return P4(0.0); }
};
template <class NextAngle>
__attribute__((always_inline)) inline void stage_then_next_angle(const kernel::Consts<P4>& c, P4 uc, const P4* X,
                                                                 int live, P4& cs, P4& sn, P4* K,
                                                                 kernel::V3<P4>* F, P4* pivot,
                                                                 NextAngle next_angle) {
  const kernel::Kin<P4> k = kernel::kinematics(c, X, cs, sn);
  if constexpr (!std::is_same_v<NextAngle, NoNextStage>) cos_sin_of_live(next_angle(X), live, cs, sn);
  P4 acc[4];
  kernel::accelerations(c, k, uc, acc, pivot);
  kernel::state_rates(c, k, X, acc, K);
  if (F) *F = kernel::contact_force(c, k, acc);
}

// The four lanes' kernel constants, and rows of the state, read in place from their
// structure-of-arrays columns as packs. Why not copies: the kernel's accelerations is not
// inlined and takes its arguments by reference, so a local Consts<P4> (or state) is a
// 512-byte (352-byte) memory copy per call, ~4 % of the proxy's CPU time. __m256d is a
// may_alias vector type, so reading and writing the doubles through it is valid.
static_assert(sizeof(kernel::Consts<P4>) == sizeof(double[16][4]) && alignof(P4) == 32);
inline const kernel::Consts<P4>& consts_in_place(const double (&cols)[16][4]) {
  return *reinterpret_cast<const kernel::Consts<P4>*>(&cols[0][0]);
}
template <int N>
inline P4* packs_in_place(double (&rows)[N][4]) {
  return reinterpret_cast<P4*>(&rows[0][0]);
}

// normalize_quaternion on X[2..5] as Eigen's SSE2 reduction computes it, in both
// integrators: (qw^2 + qy^2) + (qx^2 + qz^2), each entry divided by the square root, only
// where that sum is > 0.
inline void normalize_quaternion(P4* X) {
  const P4 z = (X[2] * X[2] + X[4] * X[4]) + (X[3] * X[3] + X[5] * X[5]);
  const __m256d pos = _mm256_cmp_pd(z.v, _mm256_setzero_pd(), _CMP_GT_OQ);
  const P4 norm = _mm256_sqrt_pd(z.v);
  for (int j = 2; j < 6; ++j) X[j] = _mm256_blendv_pd(X[j].v, (X[j] / norm).v, pos);
}

// All ones in the lanes whose bit is set in `live`, for blendv.
inline __m256d live_mask(int live) {
  return _mm256_castsi256_pd(_mm256_set_epi64x((live & 8) ? -1 : 0, (live & 4) ? -1 : 0,
                                               (live & 2) ? -1 : 0, (live & 1) ? -1 : 0));
}
}  // namespace

namespace {
// The step's first stage at X into s.k1 (in place) and (want_force) s.F, with pivot: the
// pivot.
__attribute__((always_inline)) inline void first_stage(Rk4Soa& s, const kernel::Consts<P4>& c, P4 uc, const P4* X,
                                                       bool want_force, P4* pivot = nullptr) {
  kernel::V3<P4> F;
  stage(c, uc, X, s.live, packs_in_place(s.k1), want_force ? &F : nullptr, pivot);
  if (want_force) {
    store(s.F[0], F.x);
    store(s.F[1], F.y);
    store(s.F[2], F.z);
  }
}
}  // namespace

void rk4_first_stage_lanes_avx2(Rk4Soa& s, bool want_force) {
  P4 pivot;
  first_stage(s, consts_in_place(s.c), load(s.uc), packs_in_place(s.x), want_force, &pivot);
  store(s.d3, pivot);
}

void rk4_step_lanes_avx2(Rk4Soa& s, bool want_force, bool k1_given) {
  // The constants, the step's start x and k1 are read where they are (no copies).
  const kernel::Consts<P4>& c = consts_in_place(s.c);
  const P4* X = packs_in_place(s.x);
  P4* K1 = packs_in_place(s.k1);
  const P4 uc = load(s.uc), h = load(s.h);
  // Integrator::feed_stage's Eigen expressions entry by entry, in their order:
  // x_s = x + (0.5 h) k, and x_new = x + (h / 6) (((k1 + 2 k2) + 2 k3) + k4).
  const P4 half_h = P4(0.5) * h, sixth_h = h / P4(6.0), two(2.0);
  P4 XS[11], K[11], sum[11], cs, sn;
  // The next stage's angle: x6 + (h/2) k[6] for stages 2 and 3, x6 + h k[6] for stage 4.
  const auto half_step_angle = [&](const P4* xs) { return X[6] + half_h * xs[10]; };
  const auto full_step_angle = [&](const P4* xs) { return X[6] + h * xs[10]; };
  kernel::V3<P4> F;
  if (!k1_given) {
    cos_sin_of_live(X[6], s.live, cs, sn);
    stage_then_next_angle(c, uc, X, s.live, cs, sn, K1, want_force ? &F : nullptr, nullptr, half_step_angle);
    if (want_force) {
      store(s.F[0], F.x);
      store(s.F[1], F.y);
      store(s.F[2], F.z);
    }
  } else {
    cos_sin_of_live(X[6] + half_h * K1[6], s.live, cs, sn);
  }
  for (int j = 0; j < 11; ++j) XS[j] = X[j] + half_h * K1[j];
  stage_then_next_angle(c, uc, XS, s.live, cs, sn, K, nullptr, nullptr, half_step_angle);
  for (int j = 0; j < 11; ++j) {
    sum[j] = K1[j] + two * K[j];
    XS[j] = X[j] + half_h * K[j];
  }
  stage_then_next_angle(c, uc, XS, s.live, cs, sn, K, nullptr, nullptr, full_step_angle);
  for (int j = 0; j < 11; ++j) {
    sum[j] = sum[j] + two * K[j];
    XS[j] = X[j] + h * K[j];
  }
  stage_then_next_angle(c, uc, XS, s.live, cs, sn, K, nullptr, nullptr, NoNextStage{});
  for (int j = 0; j < 11; ++j) XS[j] = X[j] + sixth_h * (sum[j] + K[j]);
  normalize_quaternion(XS);
  // The live lanes move to the step's end; the others keep their (finite) state. Entry j
  // of x is read (X[j]) before it is overwritten.
  const __m256d live = live_mask(s.live);
  for (int j = 0; j < 11; ++j) store(s.x[j], _mm256_blendv_pd(X[j].v, XS[j].v, live));
}

void block_acceleration_lanes_avx2(BlockAccelerationSoa& s) {
  // block_acceleration's expressions (rolling_ball.cpp) on the kernel's accelerations.
  const kernel::Consts<P4>& c = consts_in_place(s.c);
  P4 X[11];
  for (int j = 0; j < 11; ++j) X[j] = load(s.x[j]);
  const kernel::Kin<P4> k = kinematics_of_live(c, X, s.live);
  P4 acc[4];
  kernel::accelerations(c, k, load(s.uc), acc);
  kernel::V3<P4> beta_A, beta_P;
  kernel::beta_terms(k, beta_A, beta_P);
  const kernel::V3<P4> w_dot{acc[0], acc[1], acc[2]};
  const kernel::V3<P4> a_P = kernel::cross(w_dot, k.c_P) + kernel::scale(acc[3], k.t) + beta_P;
  store(s.a_P[0], a_P.x);
  store(s.a_P[1], a_P.y);
  store(s.a_P[2], a_P.z);
  store(s.e1[0], k.e1.x);
  store(s.e1[1], k.e1.y);
  store(s.e1[2], k.e1.z);
}

namespace {
// The hybrid rolling derivative's three extra entries from the reduced one at the stage
// state X (rolling_extension, feed_stage): a_O = w_dot x R e_z, and the motor power
// tau phidot with tau the kernel's motor torque (the scalar motor_torque's bits).
inline void rolling_extra(const kernel::Consts<P4>& c, P4 uc, const P4* X, P4* K, P4* tau = nullptr) {
  K[11] = c.R * K[8];
  K[12] = -c.R * K[7];
  const P4 t = kernel::motor_torque(c, uc, X[10]);
  K[13] = t * X[10];
  if (tau) *tau = t;
}
}  // namespace

void hybrid_rk4_step_lanes_avx2(HybridRk4Soa& s) {
  const kernel::Consts<P4>& c = consts_in_place(s.c);
  const P4 uc = load(s.uc), h = load(s.h);
  // HybridIntegrator's expressions entry by entry, in their order: the stage states
  // x + (0.5 h) k1, x + (0.5 h) k2, x + h k3 on the reduced entries (rk4_begin_step,
  // feed_stage), and x_new = x + (h / 6) (((k1 + 2 k2) + 2 k3) + k4) on all fourteen.
  // The step's start x and its first stage k1 are read in place (no copies).
  const P4 half_h = P4(0.5) * h, sixth_h = h / P4(6.0), two(2.0);
  const P4* X = packs_in_place(s.x);
  const P4* K1 = packs_in_place(s.k1);
  P4 XS[14], K[14], sum[14];
  // Each stage takes the next one's cos/sin before its solve (stage_then_next_angle); the
  // step end's angle is x6 + (h/6) (sum[6] + k4[6]) with k4[6] = phidot of stage 4.
  P4 cs, sn;
  const auto half_step_angle = [&](const P4* xs) { return X[6] + half_h * xs[10]; };
  const auto full_step_angle = [&](const P4* xs) { return X[6] + h * xs[10]; };
  const auto end_angle = [&](const P4* xs) { return X[6] + sixth_h * (sum[6] + xs[10]); };
  cos_sin_of_live(X[6] + half_h * K1[6], s.live, cs, sn);
  for (int j = 0; j < 11; ++j) XS[j] = X[j] + half_h * K1[j];
  stage_then_next_angle(c, uc, XS, s.live, cs, sn, K, nullptr, nullptr, half_step_angle);
  rolling_extra(c, uc, XS, K);
  for (int j = 0; j < 14; ++j) sum[j] = K1[j] + two * K[j];
  for (int j = 0; j < 11; ++j) XS[j] = X[j] + half_h * K[j];
  stage_then_next_angle(c, uc, XS, s.live, cs, sn, K, nullptr, nullptr, full_step_angle);
  rolling_extra(c, uc, XS, K);
  for (int j = 0; j < 14; ++j) sum[j] = sum[j] + two * K[j];
  for (int j = 0; j < 11; ++j) XS[j] = X[j] + h * K[j];
  stage_then_next_angle(c, uc, XS, s.live, cs, sn, K, nullptr, nullptr, end_angle);
  rolling_extra(c, uc, XS, K);
  for (int j = 0; j < 14; ++j) XS[j] = X[j] + sixth_h * (sum[j] + K[j]);
  normalize_quaternion(XS);  // Eigen's normalize() on the 17-entry vector's segment
  // The live lanes move to the step's end, in place in s.x (entry j of the start is read
  // before it is overwritten); the others keep their x.
  const __m256d live = live_mask(s.live);
  P4* X_end = packs_in_place(s.x);
  for (int j = 0; j < 14; ++j) X_end[j] = _mm256_blendv_pd(X[j].v, XS[j].v, live);
  // The step end's derivative (the next step's first stage) with the contact force; its
  // cos/sin are end_angle's (a dead lane's are not taken: it keeps x and k1).
  kernel::V3<P4> F;
  P4 tau;
  stage_then_next_angle(c, uc, X_end, s.live, cs, sn, K, &F, nullptr, NoNextStage{});
  rolling_extra(c, uc, X_end, K, &tau);
  const P4 zero(0.0);
  P4 fin = zero;
  for (int j = 0; j < 14; ++j) {
    store(s.k1[j], _mm256_blendv_pd(load(s.k1[j]).v, K[j].v, live));
    fin = fin + (X_end[j] * zero + K[j] * zero);
  }
  store(s.zero, fin);
  store(s.tau, tau);
  store(s.F[0], F.x);
  store(s.F[1], F.y);
  store(s.F[2], F.z);
}

}  // namespace fizzy::detail
