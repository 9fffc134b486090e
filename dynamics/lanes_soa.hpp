#pragma once
// Internal to the dynamics library: four RK4 integrators held in structure-of-arrays form
// (entry j of lane i at [j][i]), stepped together by the AVX2 kernel (lanes_avx2.cpp) and
// driven by run_lanes (lanes.cpp).

namespace fizzy::detail {

struct Rk4Soa {
  alignas(32) double c[16][4];   // each lane's kernel::Consts<double>, field by field
  alignas(32) double uc[4];      // each lane's clipped command, held over the advance
  alignas(32) double h[4];       // each lane's RK4 step, s
  alignas(32) double x[11][4];   // the state: the step's start, then its end (normalized)
  alignas(32) double k1[11][4];  // the step's first-stage derivative, at its start
  alignas(32) double F[3][4];    // the contact force at the step's start (want_force)
  int live = 0;                  // bit i: lane i is stepped; the others keep x
};

// One RK4 step of every live lane: x <- the step's end, k1 and (want_force) F at its start.
// Each live lane's x, k1 and F are the bits of Integrator::feed_stage's step on it.
void rk4_step_lanes_avx2(Rk4Soa& s, bool want_force);

}  // namespace fizzy::detail
