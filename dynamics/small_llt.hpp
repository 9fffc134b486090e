#pragma once
// Cholesky factorization and solves of the hybrid model's 7 x 7 free-body mass matrix
// (dynamics/hybrid_ball.hpp), written out by hand with the arithmetic, in the same order,
// of Eigen 3.4's Eigen::LLT<Matrix<double, 7, 7>> as it is compiled here (SSE2, no FMA):
// the same bits, so that replacing one by the other changes no result (checked against
// Eigen on random SPD matrices and on the model's own matrices by
// tests/dynamics/small_llt_test.cpp, which also catches a different Eigen).
//
// Why not Eigen itself: LLT::solve with a 7 x 3 right-hand side (the Delassus matrix of
// every sliding right-hand side) runs Eigen's general blocked triangular solver (packing
// and a GEBP kernel), ~3000 instructions for ~150 flops; compute() also takes the matrix's
// L1 norm, which the model never reads.
//
// The orders, for M = L L^T (L lower):
//   factor (llt_inplace::unblocked, Crout):  L_kk = sqrt(M_kk - (((L_k0^2 + L_k1^2) + ...)),
//     L_ik = (M_ik - (((L_i0 L_k0 + L_i1 L_k1) + ...)) / L_kk;
//   vector solve (fixed size, unrolled): L y = f with the row sums as a pairwise tree
//     (redux_novec_unroller) and a division by L_ii; L^T x = y with the row sums of L^T
//     (contiguous) in SSE2 packets of two (redux_vec_unroller) and a division;
//   7 x 3 solve (triangular_solve_matrix, panels of 4 rows): each column on its own, the
//     diagonal applied as a product with 1/L_ii, within a panel column by column, the rows
//     below (above, for L^T) a panel updated by one sequential dot product over it.
#include <cmath>

#include <Eigen/Core>

namespace fizzy {

class Llt7 {
 public:
  using Mat7 = Eigen::Matrix<double, 7, 7>;
  using Vec7 = Eigen::Matrix<double, 7, 1>;
  using Mat73 = Eigen::Matrix<double, 7, 3>;

  // Factorizes M (its lower triangle). False if M is not positive definite (the caller
  // falls back to Eigen, which then reports the same).
  // (The loops are unrolled: fixed trip counts, the same operations in the same order.)
  bool compute(const Mat7& M) {
#pragma GCC unroll 8
    for (int k = 0; k < 7; ++k) {
      double x = M(k, k);
      if (k > 0) {
        double s = l_[0][k] * l_[0][k];
#pragma GCC unroll 8
        for (int j = 1; j < k; ++j) s = s + l_[j][k] * l_[j][k];
        x -= s;
      }
      if (!(x > 0.0)) return false;
      x = std::sqrt(x);
      l_[k][k] = x;
#pragma GCC unroll 8
      for (int i = k + 1; i < 7; ++i) {
        double v = M(i, k);
        if (k > 0) {
          double c = l_[0][i] * l_[0][k];
#pragma GCC unroll 8
          for (int j = 1; j < k; ++j) c = c + l_[j][i] * l_[j][k];
          v = v - c;
        }
        l_[k][i] = v / x;
      }
    }
#pragma GCC unroll 8
    for (int i = 0; i < 7; ++i) inv_diag_[i] = 1.0 / l_[i][i];
    return true;
  }

  // x = M^-1 f as Eigen's llt.solve(f) (fixed-size vector).
  void solve(const Vec7& f, Vec7& x) const {
    double y[7];
    for (int i = 0; i < 7; ++i) y[i] = f[i];
    auto p = [&](int i, int j) { return l_[j][i] * y[j]; };  // L_ij y_j
    y[0] = y[0] / l_[0][0];
    y[1] = (y[1] - p(1, 0)) / l_[1][1];
    y[2] = (y[2] - (p(2, 0) + p(2, 1))) / l_[2][2];
    y[3] = (y[3] - (p(3, 0) + (p(3, 1) + p(3, 2)))) / l_[3][3];
    y[4] = (y[4] - ((p(4, 0) + p(4, 1)) + (p(4, 2) + p(4, 3)))) / l_[4][4];
    y[5] = (y[5] - ((p(5, 0) + p(5, 1)) + (p(5, 2) + (p(5, 3) + p(5, 4))))) / l_[5][5];
    y[6] = (y[6] - ((p(6, 0) + (p(6, 1) + p(6, 2))) + (p(6, 3) + (p(6, 4) + p(6, 5))))) /
           l_[6][6];
#pragma GCC unroll 8
    for (int i = 6; i >= 0; --i) {
      const int s = i + 1;
      auto q = [&](int m) { return l_[i][s + m] * y[s + m]; };  // (L^T)_i,s+m x_s+m
      switch (6 - i) {
        case 0: break;
        case 1: y[i] -= q(0); break;
        case 2: y[i] -= q(0) + q(1); break;
        case 3: y[i] -= (q(0) + q(1)) + q(2); break;
        case 4: y[i] -= (q(0) + q(2)) + (q(1) + q(3)); break;
        case 5: y[i] -= ((q(0) + q(2)) + (q(1) + q(3))) + q(4); break;
        default: y[i] -= (q(0) + (q(2) + q(4))) + (q(1) + (q(3) + q(5))); break;
      }
      y[i] /= l_[i][i];
    }
    for (int i = 0; i < 7; ++i) x[i] = y[i];
  }

  // X = M^-1 B as Eigen's llt.solve(B) for a 7 x 3 B. The three columns are independent
  // and see the same operations; columns 0 and 1 go as one pair of doubles (SSE2 packed
  // +, -, *: each half rounds as the scalar operation), column 2 alongside, so that their
  // dependency chains overlap.
  void solve(const Mat73& B, Mat73& X) const {
    using V2 = double __attribute__((vector_size(16)));
    const double* a = inv_diag_;
    V2 p[7];      // columns 0 and 1 of row i
    double q[7];  // column 2
    for (int i = 0; i < 7; ++i) {
      p[i] = V2{B(i, 0), B(i, 1)};
      q[i] = B(i, 2);
    }
    // L: panel rows 0-3, then rows 4-6 less the panel's contribution, then panel 4-6.
#pragma GCC unroll 8
    for (int i = 0; i < 4; ++i) {
      p[i] *= a[i];
      q[i] *= a[i];
#pragma GCC unroll 8
      for (int r = i + 1; r < 4; ++r) {
        p[r] -= p[i] * l_[i][r];
        q[r] -= q[i] * l_[i][r];
      }
    }
#pragma GCC unroll 8
    for (int r = 4; r < 7; ++r) {
      V2 c = l_[0][r] * p[0];
      double cq = l_[0][r] * q[0];
#pragma GCC unroll 8
      for (int k = 1; k < 4; ++k) {
        c = l_[k][r] * p[k] + c;
        cq = l_[k][r] * q[k] + cq;
      }
      p[r] = p[r] + c * -1.0;
      q[r] = q[r] + cq * -1.0;
    }
#pragma GCC unroll 8
    for (int i = 4; i < 7; ++i) {
      p[i] *= a[i];
      q[i] *= a[i];
#pragma GCC unroll 8
      for (int r = i + 1; r < 7; ++r) {
        p[r] -= p[i] * l_[i][r];
        q[r] -= q[i] * l_[i][r];
      }
    }
    // L^T: panel rows 6-3, then rows 0-2 less the panel's contribution, then panel 2-0.
#pragma GCC unroll 8
    for (int k = 0; k < 4; ++k) {
      const int i = 6 - k, s = i + 1;
      V2 b = {0.0, 0.0};
      double bq = 0.0;
#pragma GCC unroll 8
      for (int m = 0; m < k; ++m) {
        b += l_[i][s + m] * p[s + m];
        bq += l_[i][s + m] * q[s + m];
      }
      p[i] = (p[i] - b) * a[i];
      q[i] = (q[i] - bq) * a[i];
    }
#pragma GCC unroll 8
    for (int r = 0; r < 3; ++r) {
      V2 c = l_[r][3] * p[3];
      double cq = l_[r][3] * q[3];
#pragma GCC unroll 8
      for (int m = 4; m < 7; ++m) {
        c = l_[r][m] * p[m] + c;
        cq = l_[r][m] * q[m] + cq;
      }
      p[r] = p[r] + c * -1.0;
      q[r] = q[r] + cq * -1.0;
    }
#pragma GCC unroll 8
    for (int k = 0; k < 3; ++k) {
      const int i = 2 - k, s = i + 1;
      V2 b = {0.0, 0.0};
      double bq = 0.0;
#pragma GCC unroll 8
      for (int m = 0; m < k; ++m) {
        b += l_[i][s + m] * p[s + m];
        bq += l_[i][s + m] * q[s + m];
      }
      p[i] = (p[i] - b) * a[i];
      q[i] = (q[i] - bq) * a[i];
    }
    for (int i = 0; i < 7; ++i) {
      X(i, 0) = p[i][0];
      X(i, 1) = p[i][1];
      X(i, 2) = q[i];
    }
  }

  // L_ij for i >= j.
  const double& matrixL(int i, int j) const { return l_[j][i]; }

 private:
  double l_[7][7] = {};  // l_[column][row]: L_row,column, lower triangle
  double inv_diag_[7] = {};
};

}  // namespace fizzy
