#pragma once
// The N_Vector operations of dynamics/cvode_handle.hpp, as templates over the vector length
// N (0: read from the vector). Included by cvode_handle.cpp (baseline x86-64) and
// cvode_vector_avx2.cpp (-mavx2, chosen at run time); everything has internal linkage so
// the two builds never mix. Internal to the dynamics library.
#include <cmath>

#include <nvector/nvector_serial.h>

namespace fizzy::cvode_ops {
namespace {
// The operations of SUNDIALS 6.4.1's nvector_serial.c that CVODE calls at every step,
// branch for branch and with the same expression in each loop (names in comments), so
// that each entry is computed by the same IEEE operations in the same order. Both files
// including this are built with -ffp-contract=off and without -mfma
// (dynamics/CMakeLists.txt): no a*x + y becomes an FMA.
// Element-wise loops may be vectorized by the compiler (packed IEEE ops round like scalar
// ones); the norm's sum is a sequential reduction, which the compiler may not reorder.
inline double* data(N_Vector v) { return NV_DATA_S(v); }
// The length: N when fixed at compile time (the loops then unroll), else the vector's.
template <int N>
inline sunindextype len(N_Vector v) {
  if constexpr (N > 0) {
    return N;
  } else {
    return NV_LENGTH_S(v);
  }
}

// Vaxpy_Serial: y <- a x + y.
template <int N>
void axpy(double a, N_Vector x, N_Vector y) {
  const sunindextype n = len<N>(x);
  const double* xd = data(x);
  double* yd = data(y);
  if (a == 1.0) {
    for (sunindextype i = 0; i < n; ++i) yd[i] += xd[i];
    return;
  }
  if (a == -1.0) {
    for (sunindextype i = 0; i < n; ++i) yd[i] -= xd[i];
    return;
  }
  for (sunindextype i = 0; i < n; ++i) yd[i] += a * xd[i];
}

// N_VLinearSum_Serial: z = a x + b y through the library's special cases.
template <int N>
void linear_sum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  // nvector_serial tests (b == 1, z == y) first; when both this and (a == 1, z == x)
  // hold, x = y = z and a = b = 1, and both give x + x. CVODE's predictor calls the
  // second case most, so it is tested first.
  if (a == 1.0 && z == x) return axpy<N>(b, y, x);
  if (b == 1.0 && z == y) return axpy<N>(a, x, y);
  const sunindextype n = len<N>(x);
  double* zd = data(z);
  if (a == 1.0 && b == 1.0) {  // VSum
    const double *xd = data(x), *yd = data(y);
    for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + yd[i];
    return;
  }
  bool test;
  if ((test = (a == 1.0 && b == -1.0)) || (a == -1.0 && b == 1.0)) {  // VDiff(v2, v1)
    const double* v1 = data(test ? y : x);
    const double* v2 = data(test ? x : y);
    for (sunindextype i = 0; i < n; ++i) zd[i] = v2[i] - v1[i];
    return;
  }
  if ((test = (a == 1.0)) || b == 1.0) {  // VLin1(c, v1, v2)
    const double c = test ? b : a;
    const double* v1 = data(test ? y : x);
    const double* v2 = data(test ? x : y);
    for (sunindextype i = 0; i < n; ++i) zd[i] = (c * v1[i]) + v2[i];
    return;
  }
  if ((test = (a == -1.0)) || b == -1.0) {  // VLin2(c, v1, v2)
    const double c = test ? b : a;
    const double* v1 = data(test ? y : x);
    const double* v2 = data(test ? x : y);
    for (sunindextype i = 0; i < n; ++i) zd[i] = (c * v1[i]) - v2[i];
    return;
  }
  const double *xd = data(x), *yd = data(y);
  if (a == b) {  // VScaleSum
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] + yd[i]);
    return;
  }
  if (a == -b) {  // VScaleDiff
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] - yd[i]);
    return;
  }
  for (sunindextype i = 0; i < n; ++i) zd[i] = (a * xd[i]) + (b * yd[i]);
}

// N_VConst_Serial.
template <int N>
void constant(realtype c, N_Vector z) {
  const sunindextype n = len<N>(z);
  double* zd = data(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c;
}

// N_VScale_Serial (VScaleBy, VCopy, VNeg or the product).
template <int N>
void scale(realtype c, N_Vector x, N_Vector z) {
  const sunindextype n = len<N>(x);
  double* xd = data(x);
  if (z == x) {
    for (sunindextype i = 0; i < n; ++i) xd[i] *= c;
    return;
  }
  double* zd = data(z);
  if (c == 1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i];
  } else if (c == -1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = -xd[i];
  } else {
    for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
  }
}

// N_VWSqrSumLocal_Serial: sum of (x_i w_i)^2, in index order.
template <int N>
realtype wsqr_sum(N_Vector x, N_Vector w) {
  const sunindextype n = len<N>(x);
  const double *xd = data(x), *wd = data(w);
  double sum = 0.0;
  for (sunindextype i = 0; i < n; ++i) {
    const double p = xd[i] * wd[i];
    sum += p * p;
  }
  return sum;
}

// N_VWrmsNorm_Serial: SUNRsqrt(sum / N).
template <int N>
realtype wrms_norm(N_Vector x, N_Vector w) {
  const double m = wsqr_sum<N>(x, w) / static_cast<double>(len<N>(x));
  return m <= 0.0 ? 0.0 : std::sqrt(m);
}

// N_VLinearCombination_Serial.
template <int N>
int linear_combination(int nvec, realtype* c, N_Vector* X, N_Vector z) {
  if (nvec < 1) return -1;
  if (nvec == 1) {
    scale<N>(c[0], X[0], z);
    return 0;
  }
  if (nvec == 2) {
    linear_sum<N>(c[0], X[0], c[1], X[1], z);
    return 0;
  }
  const sunindextype n = len<N>(z);
  double* zd = data(z);
  if (X[0] == z && c[0] == 1.0) {
    for (int i = 1; i < nvec; ++i) {
      const double* xd = data(X[i]);
      for (sunindextype j = 0; j < n; ++j) zd[j] += c[i] * xd[j];
    }
    return 0;
  }
  if (X[0] == z) {
    for (sunindextype j = 0; j < n; ++j) zd[j] *= c[0];
    for (int i = 1; i < nvec; ++i) {
      const double* xd = data(X[i]);
      for (sunindextype j = 0; j < n; ++j) zd[j] += c[i] * xd[j];
    }
    return 0;
  }
  const double* x0 = data(X[0]);
  for (sunindextype j = 0; j < n; ++j) zd[j] = c[0] * x0[j];
  for (int i = 1; i < nvec; ++i) {
    const double* xd = data(X[i]);
    for (sunindextype j = 0; j < n; ++j) zd[j] += c[i] * xd[j];
  }
  return 0;
}

// N_VScaleAddMulti_Serial.
template <int N>
int scale_add_multi(int nvec, realtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  if (nvec < 1) return -1;
  if (nvec == 1) {
    linear_sum<N>(a[0], x, 1.0, Y[0], Z[0]);
    return 0;
  }
  const sunindextype n = len<N>(x);
  const double* xd = data(x);
  if (Y == Z) {
    for (int i = 0; i < nvec; ++i) {
      double* yd = data(Y[i]);
      for (sunindextype j = 0; j < n; ++j) yd[j] += a[i] * xd[j];
    }
    return 0;
  }
  for (int i = 0; i < nvec; ++i) {
    const double* yd = data(Y[i]);
    double* zd = data(Z[i]);
    for (sunindextype j = 0; j < n; ++j) zd[j] = a[i] * xd[j] + yd[j];
  }
  return 0;
}

// N_VScaleVectorArray_Serial (CVODE's rescaling of the Nordsieck array).
template <int N>
int scale_vector_array(int nvec, realtype* c, N_Vector* X, N_Vector* Z) {
  if (nvec < 1) return -1;
  if (nvec == 1) {
    scale<N>(c[0], X[0], Z[0]);
    return 0;
  }
  const sunindextype n = len<N>(Z[0]);
  if (X == Z) {
    for (int i = 0; i < nvec; ++i) {
      double* xd = data(X[i]);
      for (sunindextype j = 0; j < n; ++j) xd[j] *= c[i];
    }
    return 0;
  }
  for (int i = 0; i < nvec; ++i) {
    const double* xd = data(X[i]);
    double* zd = data(Z[i]);
    for (sunindextype j = 0; j < n; ++j) zd[j] = c[i] * xd[j];
  }
  return 0;
}

// Points v's hot operations at this translation unit's copies for length N (0: any).
// In the unnamed namespace like the operations, so the AVX2 file's copy calls its own
// AVX2-compiled operations.
template <int N>
void install(N_Vector v) {
  v->ops->nvlinearsum = linear_sum<N>;
  v->ops->nvconst = constant<N>;
  v->ops->nvscale = scale<N>;
  v->ops->nvwrmsnorm = wrms_norm<N>;
  v->ops->nvwsqrsumlocal = wsqr_sum<N>;
  v->ops->nvlinearcombination = linear_combination<N>;
  v->ops->nvscaleaddmulti = scale_add_multi<N>;
  v->ops->nvscalevectorarray = scale_vector_array<N>;
}

}  // namespace
}  // namespace fizzy::cvode_ops
