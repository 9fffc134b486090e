// The hand-written 7 x 7 Cholesky of dynamics/small_llt.hpp against Eigen's LLT, bit for
// bit: the hybrid model's results must not change by the substitution. On random SPD
// matrices over twelve decades of scale, with exact and signed zeros on the right-hand
// side (the contact Jacobian's), and on the free-body mass matrices of random designs and
// states (braked motors included).
#include <catch2/catch.hpp>

#include <cstring>

#include <Eigen/Cholesky>

#include "dynamics/hybrid_ball.hpp"
#include "dynamics/small_llt.hpp"
#include "tests/dynamics/dynamics_fixtures.hpp"

using namespace fizzy;

namespace {
bool same_bits(const double* a, const double* b, int n) {
  return std::memcmp(a, b, static_cast<std::size_t>(n) * sizeof(double)) == 0;
}

// Both solves of both factorizations; counts the cases that differ in any bit.
int compare(const Mat7& M, const Vec7& f, const Mat73& B) {
  const Eigen::LLT<Mat7> eigen(M);
  Llt7 hand;
  REQUIRE(hand.compute(M));
  int bad = 0;
  for (int j = 0; j < 7; ++j) {
    for (int i = j; i < 7; ++i) bad += !same_bits(&eigen.matrixLLT()(i, j), &hand.matrixL(i, j), 1);
  }
  Vec7 x;
  hand.solve(f, x);
  const Vec7 xe = eigen.solve(f);
  Mat73 X;
  hand.solve(B, X);
  const Mat73 Xe = eigen.solve(B);
  bad += !same_bits(x.data(), xe.data(), 7);
  bad += !same_bits(X.data(), Xe.data(), 21);
  return bad;
}
}  // namespace

TEST_CASE("small LLT: Eigen's bits on random SPD matrices", "[hybrid][llt]") {
  Rng rng(77);
  auto scaled = [&] { return rng.normal() * std::pow(10.0, rng.uniform(-3.0, 3.0)); };
  int bad = 0;
  for (int t = 0; t < 20000; ++t) {
    Mat7 A;
    for (int i = 0; i < 49; ++i) A.data()[i] = scaled();
    Mat7 M = A * A.transpose();
    for (int i = 0; i < 7; ++i) M(i, i) += std::pow(10.0, rng.uniform(-3.0, 3.0));
    Vec7 f;
    for (int i = 0; i < 7; ++i) f[i] = t % 3 == 0 && i == t % 7 ? 0.0 : scaled();
    Mat73 B;
    for (int i = 0; i < 21; ++i) B.data()[i] = i % 4 == 0 ? (i % 8 == 0 ? -0.0 : 0.0) : scaled();
    bad += compare(M, f, B);
  }
  CHECK(bad == 0);
  // Not positive definite: refused (the model then falls back to Eigen).
  Llt7 h;
  CHECK_FALSE(h.compute(-Mat7::Identity()));
}

TEST_CASE("small LLT: Eigen's bits on the free-body mass matrices", "[hybrid][llt]") {
  Rng rng(78);
  int bad = 0;
  for (int t = 0; t < 2000; ++t) {
    Design d = test::random_design(rng, t % 2 == 1);
    d.motor_locked = t % 5 == 0;
    const Model m(d);
    HybridVector x = hybrid_from_rolling(m, test::random_state(rng));
    for (int i = kVx; i <= kVz; ++i) x[i] = rng.normal();
    Mat7 M;
    Vec7 f;
    free_mass_matrix_and_force(m, x, rng.uniform(-1.0, 1.0), M, f);
    // J^T as the Delassus matrix is built (with the signed zeros of -R [e_z]x).
    Mat73 JT = Mat73::Zero();
    JT.topRows<3>().setIdentity();
    Mat3 ez_cross;
    ez_cross << 0, -1, 0, 1, 0, 0, 0, 0, 0;
    JT.middleRows<3>(3) = -d.R * ez_cross;
    bad += compare(M, f, JT);
  }
  CHECK(bad == 0);
}
