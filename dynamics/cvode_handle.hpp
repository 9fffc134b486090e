#pragma once
// The SUNDIALS objects of one CVODE integration, owned together (internal to the dynamics
// library: dynamics/integrator.cpp and dynamics/hybrid_ball.cpp).
//
// The state vector is a serial N_Vector whose hot operations (linear sums, scaling, the
// weighted RMS norm, the fused combinations) are replaced by the ones in
// cvode_handle.cpp. Why: Debian's libsundials-cvode 6.4.1 is compiled without optimization
// (every local spilled to the stack), and on an 11-entry state CVODE's time is mostly these
// vector calls (callgrind, docs/performance.md). The replacements are the same loops as
// nvector_serial.c, case by case and in the same operation order (sums of the norm
// included; dynamics/cvode_vector_ops.hpp), compiled with optimization (AVX2 where the
// CPU has it) and without FMA contraction: every result has the
// same bits as the library's own, so CVODE's step sequence and output do not change.
// Vectors CVODE clones from this one inherit the operations.
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

namespace fizzy {

// A serial N_Vector of length n with the optimized operations above (null on failure):
// the AVX2 build where the CPU has it and allow_avx2 (tests compare both builds).
N_Vector new_cvode_vector(sunindextype n, SUNContext ctx, bool allow_avx2 = true);

// A failed CVode call (flag < 0) becomes one line saying what to change (the input was
// accepted, the integration failed: a runtime failure, exit 1); flag >= 0 passes.
void check_cvode_step(int flag, double t);
// A failed set-up call (CVodeInit, CVodeSet*, CVodeRootInit, ...; flag < 0) is a
// std::runtime_error naming the call `what` and the flag: the integrators' one check.
void check_cvode_call(int flag, const char* what);

struct CvodeHandle {
  // Context, state vector y (length n), CVODE memory for Adams or BDF, CVODE's own error
  // printing silenced (check_cvode_step says it in one line). Throws std::runtime_error
  // when SUNDIALS cannot allocate them.
  CvodeHandle(int n, bool adams);
  ~CvodeHandle();
  CvodeHandle(const CvodeHandle&) = delete;
  CvodeHandle& operator=(const CvodeHandle&) = delete;

  // After CVodeInit: fixed-point iteration (Adams) or Newton with a dense LU (BDF).
  // Returns the first failing SUNDIALS flag (< 0) or 0.
  int attach_solver();

  int n = 0;
  bool adams = true;
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  void* mem = nullptr;
  SUNNonlinearSolver nls = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver ls = nullptr;

 private:
  void release();
};

}  // namespace fizzy
