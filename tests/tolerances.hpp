#pragma once
// Named tolerances for every test (MuJoCo's MjTol, Ceres' kTolerance), with the reason
// each is what it is, grouped by the module whose tests use them. Compare quaternions up to
// sign with near_quaternion().
#include <algorithm>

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
// Hybrid RK4 at the rollout step against CVODE Adams (rtol 1e-6), 40 paired VMC trials on
// `optimized`: the share of time sliding (measured 0.005 apart; 0.079 before RK4's stick
// rule, ~0.44 before step rejection) and the success rate (measured 0.025 apart: the trials
// that differ are the ones whose hops part; sampling error of a paired difference over 40
// trials ~0.05).
inline constexpr double kHybridModeShareAbs = 0.1;
inline constexpr double kHybridSuccessAbs = 0.125;
// Hybrid RK4 at the rollout step sliding within 1 % (0.1 %) of the Painleve margin on the
// heavy-block design, 0.1 s: |E(t) - E(0) - (motor work - dissipated work)| against
// max(1 J, E(0)). Fixed-step RK4 there is far from converged (N = -b_z/(G n)_z is stiff
// near D = 0): measured worst 0.022 over 160 runs; before a step that met the margin was
// rejected also when its end showed an event, runs went to NaN.
inline constexpr double kHybridRk4NearPainleveBalance = 0.25;
// Hybrid RK4 at the rollout step, a 0.1 s tick of a slip decaying to stick on the found body:
// |E(t) - E(0) - (motor work - dissipated work)| against m g R + T(0). Its sliding steps pass
// the energy test (rk4_energy_tol, 0.1 of the scale per step); measured 0.043 (the slip's
// first step). Before the impulse stick test one finest-level step made 1.2.
inline constexpr double kHybridRk4StickBalance = 0.1;
// Hybrid RK4 at the rollout step, flight with the ideal source's block at 2000 rad/s for
// 0.1 s under rk4_rotation_limit (0.5 rad per step, 400 steps): the COM against its parabola
// (m; RK4's phase error in phi moves the block's 3 cm lever), and H_G and the energy balance
// relative to |H_G(0)| and E(0). Measured 6.8e-3 m, 9.7e-4 and 1.5e-4; without the limit
// 0.83 m, 1.7 and 0.80.
inline constexpr double kHybridRk4FastSpinCom = 0.02;
inline constexpr double kHybridRk4FastSpinRel = 5e-3;
// Hybrid RK4 at the rollout step, 10 VMC trials with the ideal source (20 s, ~90 % in flight,
// ~90 impacts each): |B - B(0)| against the work done (motor work + dissipated), measured at
// most 0.0031; before rk4_rotation_limit 7 of the 10 went non-finite.
inline constexpr double kHybridIdealSourceBalance = 0.02;
// A number written to a CSV with 9 significant digits and read back.
inline constexpr double kCsvRoundTripRel = 1e-8;
// A quantity recomputed from a CSV row's (9-digit) state: the rounding of ~11 inputs,
// amplified by the model's condition (~1e2 for the contact force).
inline constexpr double kCsvRecomputedRel = 1e-6;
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

// ---- Controllers (VMC) -----------------------------------------------------------------

// Singularity index of an axle aligned with a goal 1 km away: the carrot direction is off
// horizontal by ~h/1e3 (h ~ 0.03 m), so |s| differs from 1 at second order (~1e-9);
// 1e-6 leaves margin.
inline constexpr double kVmcAlignedIndexAbs = 1e-6;
// The same VMC law on a mirrored state and goal: the same arithmetic on negated inputs,
// only round-off of O(10) N m sums separates u from -u.
inline constexpr double kVmcMirrorCommandAbs = 1e-9;
// Closed-loop mirror over 30 ticks with CVODE at rtol 1e-11: commands (O(1)) and
// positions (O(1) m) differ by the integration error amplified along the path.
inline constexpr double kVmcMirrorLoopCommandAbs = 1e-6;
inline constexpr double kVmcMirrorLoopPositionAbs = 1e-7;

// ---- Validation statistics ---------------------------------------------------------------

// Closed forms (Wilson bounds, binomial tails) against SciPy's: the same formula evaluated
// in another order, round-off only.
inline constexpr double kStatsClosedFormAbs = 1e-12;
inline constexpr double kStatsClosedFormRel = 1e-10;
// A value computed with another C library's log/cos (Python's, for reference values): each
// is correctly rounded to within an ulp or two, so a few ulps apart at most.
inline constexpr double kLibmRel = 1e-14;
// Wilson bounds with z = 1.96 instead of 1.959963985: |dbound/dz| < 0.25 for n >= 3, so the
// bounds move by < 1e-5.
inline constexpr double kWilsonRoundedZAbs = 1e-5;
// Ends of a 2000-resample percentile bootstrap CI of the median of 401 grid points vs
// SciPy's 20000-resample one: the 2.5 % quantile of 2000 draws has a Monte Carlo standard
// error of ~0.004 here (and the grid step is 0.0025); three of them.
inline constexpr double kBootstrapEndAbs = 0.0125;

// ---- Learning ----------------------------------------------------------------------------

// Central differences with h = 1e-6 on O(1) double-precision network functions: truncation
// error ~h² = 1e-12, round-off ~eps/h = 1e-10; 1e-6 relative leaves ample margin.
inline constexpr double kNetworkFiniteDiffStep = 1e-6;
inline constexpr double kNetworkFiniteDiffRel = 1e-6;
// Closed forms computed in a different order than the implementation (sums of a few
// terms): round-off only.
inline constexpr double kAlgebraAbs = 1e-12;
// Running statistics merged in several batches vs. one batch (Chan's update reorders
// sums over ~1e3 samples).
inline constexpr double kMergeRel = 1e-10;
// The normalizer's prior pseudo-count (1e-4, SB3) shifts the statistics of a 4-sample
// batch by ~1e-4 relative.
inline constexpr double kPriorRel = 1e-3;
// A float32 pass against the float64 one on the paper's network (fan-in ≤ 256, O(1)
// activations): each layer adds ~sqrt(fan-in) * 6e-8 relative error, six layers.
inline constexpr double kFloat32PassRel = 1e-5;
// Design distribution (learning/design_distribution.hpp): the natural-gradient mean step on
// 20,000 samples of a linear return against its exact direction. The Monte-Carlo error of
// mean(A ε) per coordinate is ~1/sqrt(20000) ≈ 0.007 against components of order 0.3, so
// the cosine is 1 − O(1e-3); 0.99 leaves a tenfold margin.
inline constexpr double kLinearStepCosineMin = 0.99;

inline bool near_quaternion(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b,
                            double tol) {
  return std::min((a.coeffs() - b.coeffs()).norm(), (a.coeffs() + b.coeffs()).norm()) <= tol;
}

}  // namespace fizzy::test
