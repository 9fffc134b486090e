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
  alignas(32) double d3[4];      // the mass matrix's last LDL^T pivot at x (first stage only)
  int live = 0;                  // bit i: lane i is stepped; the others keep x
};

// The first stage alone at x: k1, (want_force) F and the pivot d3, which sizes an advance's
// steps (Integrator::size_steps_from_pivot) before its first step can be formed.
void rk4_first_stage_lanes_avx2(Rk4Soa& s, bool want_force);
// One RK4 step of every live lane: x <- the step's end, k1 and (want_force) F at its start
// (with k1_given: k1 and F are rk4_first_stage_lanes_avx2's, at the same x).
// Each live lane's x, k1 and F are the bits of Integrator::feed_stage's step on it.
void rk4_step_lanes_avx2(Rk4Soa& s, bool want_force, bool k1_given = false);

// Four states' IMU inputs (imu_lanes): the block acceleration block_acceleration(m, x, u)
// and e1 = R_WB e_x, from the right-hand side's kernel at x, for the live lanes.
struct BlockAccelerationSoa {
  alignas(32) double c[16][4];
  alignas(32) double uc[4];
  alignas(32) double x[11][4];
  alignas(32) double a_P[3][4];
  alignas(32) double e1[3][4];
  int live = 0;
};
void block_acceleration_lanes_avx2(BlockAccelerationSoa& s);

// Four hybrid integrators' rolling steps (HybridIntegrator::end_lane_step) in the same form,
// FSAL like HybridIntegrator's RK4: the step's first stage is given (the previous step's
// end, or the span's stage 0), and the step's end comes back with its derivative, motor
// torque and contact force, which the hybrid events read and the next step starts from.
// Entries 0-10 are the reduced state, 11-13 v_x, v_y and the motor work
// (HybridIntegrator::kLaneIndex).
struct HybridRk4Soa {
  alignas(32) double c[16][4];
  alignas(32) double uc[4];
  alignas(32) double h[4];
  alignas(32) double x[14][4];   // the step's start, then its end (normalized)
  alignas(32) double k1[14][4];  // the derivative at x: on entry the step's first stage
  alignas(32) double tau[4];     // the motor torque at the step's end
  alignas(32) double F[3][4];    // the contact force at the step's end
  alignas(32) double zero[4];    // the sum of x * 0 and k1 * 0 over the entries: 0 iff all finite
  int live = 0;                  // bit i: lane i is stepped; the others keep x and k1
};

// One RK4 step of every live lane: x <- the step's end, k1 <- the derivative there, with
// tau and F. Each live lane's numbers are the bits of HybridIntegrator::feed_stage's
// stages 1-4 and of rolling_extension at the step's end.
void hybrid_rk4_step_lanes_avx2(HybridRk4Soa& s);

}  // namespace fizzy::detail
