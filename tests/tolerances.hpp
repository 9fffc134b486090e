#pragma once
// Named tolerances for the physics tests (MuJoCo's MjTol, Ceres' kTolerance), with the
// reason each is what it is. Compare quaternions up to sign with near_quaternion().
#include <Eigen/Geometry>

namespace fizzy::test {

// Two formulations of the same algebra (reduced vs maximal coordinates) in double
// precision: a 4x4 vs a 16x16 dense solve, condition numbers ~1e3.
inline constexpr double kFormulationRel = 1e-10;
// Energy drift over 20 s with CVODE at rtol 1e-12 / atol 1e-14.
inline constexpr double kEnergyDriftRel = 1e-9;
// Work-energy balance E(t) - E(0) = int tau phidot dt at the same tolerances.
inline constexpr double kWorkEnergyRel = 1e-8;
// Hybrid contact (tests/dynamics/hybrid_ball_test.cpp): momenta, the COM parabola and the
// energy balance over 1 s at rtol 1e-12 through mode switches and impacts. The invariants
// are nonlinear combinations of the integrated speeds, each restart costs a first-order
// step, and event states are interpolated: observed ~1e-9, relative to the scale.
inline constexpr double kHybridInvariantRel = 1e-8;
// Unit-quaternion drift after long integration.
inline constexpr double kQuatNorm = 1e-12;

// Two routes to the same algebraic quantity (1/2 nu^T M nu vs point-mass sums, M nu vs
// sum r x m v): only rounding separates them.
inline constexpr double kRoundoffRel = 1e-12;
// Central differences with h = 1e-5 s of a trajectory integrated at rtol 1e-12:
// truncation h^2/6 |w|^2 ~ 3e-8 at block rates ~40 rad/s, plus interpolation error
// 1e-12/h ~ 1e-7, relative to rates ~1.
inline constexpr double kFiniteDiffRel = 1e-6;
// Small-rocking period: the amplitude 1e-3 rad gives a nonlinear correction ~1e-7 and the
// zero-crossing interpolation ~1e-8; 1e-5 still tells I_G from I_C or R from R - l.
inline constexpr double kRockingPeriodRel = 1e-5;
// RK4 observed convergence order from step halving (theory: 4).
inline constexpr double kRk4OrderMin = 3.6;
inline constexpr double kRk4OrderMax = 4.4;
// RK4 stop-event time at h = 5 ms against CVODE at rtol 1e-12: the RK4 state error
// (~1e-9 m) over the speed of the crossing (~0.1 m/s), with a factor 100 margin.
inline constexpr double kEventTimeRk4 = 1e-6;

inline bool near_quaternion(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b,
                            double tol) {
  return std::min((a.coeffs() - b.coeffs()).norm(), (a.coeffs() + b.coeffs()).norm()) <= tol;
}

}  // namespace fizzy::test
