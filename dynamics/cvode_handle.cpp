#include "dynamics/cvode_handle.hpp"

#include <stdexcept>
#include <string>

#include "dynamics/cvode_vector_ops.hpp"

namespace fizzy {


namespace detail {
// cvode_vector_avx2.cpp: the same operations built for AVX2 (false: no fixed length for n).
bool install_cvode_ops_avx2(N_Vector v, sunindextype n);
}  // namespace detail

namespace {
using cvode_ops::install;

bool cpu_has_avx2() {
#if defined(__x86_64__) || defined(__i386__)
  static const bool yes = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
  }();
  return yes;
#else
  return false;
#endif
}
}  // namespace

N_Vector new_cvode_vector(sunindextype n, SUNContext ctx, bool allow_avx2) {
  N_Vector v = N_VNew_Serial(n, ctx);
  if (!v) return nullptr;
  N_VEnableFusedOps_Serial(v, SUNTRUE);
  // The two state sizes of the toolkit get loops of fixed length, in AVX2 where the CPU
  // has it (packed IEEE operations round like scalar ones: the same bits).
  if (allow_avx2 && cpu_has_avx2() && detail::install_cvode_ops_avx2(v, n)) return v;
  if (n == 11) {
    install<11>(v);
  } else if (n == 17) {
    install<17>(v);
  } else {
    install<0>(v);
  }
  return v;
}

CvodeHandle::CvodeHandle(int n_, bool adams_) : n(n_), adams(adams_) {
  if (SUNContext_Create(nullptr, &ctx) < 0) ctx = nullptr;
  if (ctx) y = new_cvode_vector(n, ctx);
  if (ctx) mem = CVodeCreate(adams ? CV_ADAMS : CV_BDF, ctx);
  if (!ctx || !y || !mem) {
    release();
    throw std::runtime_error("CVODE allocation failed");
  }
  // CVODE prints its own multi-line messages on stderr; the flag returned by CVode carries
  // the same information, turned into one line by check_cvode_step.
  CVodeSetErrHandlerFn(mem, [](int, const char*, const char*, char*, void*) {}, nullptr);
}

void check_cvode_call(int flag, const char* what) {
  if (flag < 0) throw std::runtime_error(std::string("CVODE failed in ") + what + " (flag " + std::to_string(flag) + ")");
}

void check_cvode_step(int flag, double t) {
  if (flag >= 0) return;
  std::string why;
  switch (flag) {
    case CV_TOO_MUCH_WORK: why = "too many internal steps (the state is too fast or stiff for these tolerances)"; break;
    case CV_TOO_MUCH_ACC: why = "the tolerances cannot be met in double precision"; break;
    case CV_ERR_FAILURE:
    case CV_CONV_FAILURE: why = "repeated error-test or convergence failures (the motion is too violent)"; break;
    default: why = "CVODE flag " + std::to_string(flag); break;
  }
  throw std::runtime_error("the integrator could not advance past t = " + std::to_string(t) + " s: " + why +
                           "; use smaller initial speeds, a looser --rtol/--atol, or --method bdf");
}

CvodeHandle::~CvodeHandle() { release(); }

void CvodeHandle::release() {
  if (mem) CVodeFree(&mem);
  if (nls) SUNNonlinSolFree(nls);
  if (ls) SUNLinSolFree(ls);
  if (A) SUNMatDestroy(A);
  if (y) N_VDestroy(y);
  if (ctx) SUNContext_Free(&ctx);
  ctx = nullptr;
  mem = nullptr;
  nls = nullptr;
  ls = nullptr;
  A = nullptr;
  y = nullptr;
}

int CvodeHandle::attach_solver() {
  if (adams) {
    nls = SUNNonlinSol_FixedPoint(y, 0, ctx);
    if (!nls) return -1;
    return CVodeSetNonlinearSolver(mem, nls);
  }
  A = SUNDenseMatrix(n, n, ctx);
  if (!A) return -1;
  ls = SUNLinSol_Dense(y, A, ctx);
  if (!ls) return -1;
  return CVodeSetLinearSolver(mem, ls, A);
}

}  // namespace fizzy
