// The N_Vector operations of dynamics/cvode_vector_ops.hpp built for AVX2 (this file is
// compiled with -mavx2 -ffp-contract=off and without -mfma, dynamics/CMakeLists.txt), for
// the fixed lengths 11 and 17. Called only after a run-time check that the CPU has AVX2
// (cvode_handle.cpp).
#include "dynamics/cvode_vector_ops.hpp"

namespace fizzy::detail {

using cvode_ops::install;

bool install_cvode_ops_avx2(N_Vector v, sunindextype n) {
  if (n == 11) {
    install<11>(v);
    return true;
  }
  if (n == 17) {
    install<17>(v);
    return true;
  }
  return false;
}

}  // namespace fizzy::detail
