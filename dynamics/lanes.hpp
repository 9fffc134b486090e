#pragma once
// SIMD lanes: the right-hand sides of several states (one model per lane allowed)
// evaluated together, kLaneWidth doubles at a time (AVX2 where the CPU has it, chosen at
// run time; otherwise the scalar right-hand side lane by lane), and RK4 integrators
// advanced side by side through the lane protocol of dynamics/integrator.hpp.
//
// Every lane's result is bit-for-bit the scalar state_derivative() / Integrator::advance()
// (dynamics/rhs_kernel.hpp says why that holds), so a trial gives the same result in any
// lane, on either path and for any thread count.
#include <span>

#include "dynamics/integrator.hpp"
#include "dynamics/simulator.hpp"

namespace fizzy {

inline constexpr int kLaneWidth = 4;  // doubles per AVX2 register

// "avx2" or "scalar": the kernel state_derivative_lanes() runs on this CPU (the
// FIZZY_LANES environment variable set to "scalar" forces the scalar one).
const char* lane_kernel();

// x_dot[i] = state_derivative(*models[i], *x[i], u[i]) for i < n <= kLaneWidth, and the
// contact force into *cf[i] where cf[i] is not null. With pivots (n entries): the last LDL^T
// pivot of the mass matrix at x[i] (ldlt_last_pivot4's bits) where the kernel ran (the
// function returns true), else the array is untouched and it returns false (one state, a
// braked motor or no AVX2: the scalar path, which does not factor that way).
bool state_derivative_lanes(int n, const Model* const* models, const StateVector* const* x,
                            const double* u, StateVector* const* x_dot,
                            ContactForce* const* cf, double* pivots = nullptr);

// *out[i] = imu(*models[i], *x[i], u[i]) for i < n <= kLaneWidth: the block acceleration
// and the kinematics from the kernel, kLaneWidth states at a time (same bits).
void imu_lanes(int n, const Model* const* models, const StateVector* const* x, const double* u,
               ImuReading* const* out);

// Completes the advances begun on every integrator (Integrator::begin_advance, RK4),
// evaluating the pending stages of up to kLaneWidth of them per kernel call. Integrators
// finishing early drop out; the others go on.
void run_lanes(std::span<Integrator* const> lanes);
// The same for hybrid contact simulators (HybridIntegrator::begin_advance): their rolling
// stages go through the kernel, the rest runs inside each simulator.
void run_lanes(std::span<HybridIntegrator* const> lanes);
// lanes[i]->begin_advance(t_target[i], stop[i]) for every i, with the rolling derivative and
// contact force at each rolling lane's restart state (the tick's start) evaluated
// kLaneWidth at a time and offered first (HybridIntegrator::offer_rolling_stage): the same
// bits as begin_advance alone.
void begin_lanes(std::span<HybridIntegrator* const> lanes, std::span<const double> t_target,
                 std::span<const StopFunction* const> stop);

}  // namespace fizzy
