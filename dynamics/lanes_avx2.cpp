// The lanes' right-hand side on AVX2: dynamics/rhs_kernel.hpp instantiated with a pack of
// four doubles. Compiled with -mavx2 -ffp-contract=off and without -mfma (see
// dynamics/CMakeLists.txt): packed IEEE +, -, *, /, sqrt round exactly like the scalar
// SSE2 ones, and no FMA contraction changes a lane's bits against the scalar path. Called
// only after a run-time check that the CPU has AVX2 (dynamics/lanes.cpp).
#include <immintrin.h>

#include <cmath>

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

#include "dynamics/rhs_kernel.hpp"

namespace fizzy::detail {

using kernel::P4;

void rhs_lanes_avx2(const double* const* consts, const double* const* x, const double* uc,
                    double* const* x_dot, double* F) {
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
  P4 acc[4];
  kernel::accelerations(c, k, P4(_mm256_loadu_pd(uc)), acc);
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

}  // namespace fizzy::detail
