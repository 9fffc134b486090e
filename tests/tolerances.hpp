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
// Unit-quaternion drift after long integration.
inline constexpr double kQuatNorm = 1e-12;

inline bool near_quaternion(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b,
                            double tol) {
  return std::min((a.coeffs() - b.coeffs()).norm(), (a.coeffs() + b.coeffs()).norm()) <= tol;
}

}  // namespace fizzy::test
