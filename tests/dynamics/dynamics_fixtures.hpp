#pragma once
// Random designs and states for the dynamics tests, all drawn from a seeded Rng.
#include <cmath>
#include <numbers>

#include "common/random.hpp"
#include "dynamics/design.hpp"
#include "dynamics/rolling_ball.hpp"

namespace fizzy::test {

inline Eigen::Quaterniond random_quaternion(Rng& rng) {
  // Normalized 4-D Gaussian: uniform on SO(3).
  return Eigen::Quaterniond(rng.normal(), rng.normal(), rng.normal(), rng.normal()).normalized();
}

// A valid design inside the paper's Table III box (rejection sampling on the
// block-inside-the-shell rule), with an ideal torque source unless `dc` is set.
inline Design random_design(Rng& rng, bool dc = false) {
  for (;;) {
    DesignParams theta;
    for (int i = 0; i < kNumDesignParams; ++i) {
      theta[i] = rng.uniform(kDesignLower[i], kDesignUpper[i]);
    }
    Design d = with_design_params(Design{}, theta);
    d.shell_inertia = rng.uniform() < 0.5 ? ShellInertia::kSolid : ShellInertia::kThin;
    if (dc) d.no_load_speed = rng.uniform(10.0, 40.0);
    if (block_reach(d) < d.R) return d;
  }
}

// A rolling state with random pose and velocities: |w| ~ w_scale, phidot ~ phidot_scale.
inline StateVector random_state(Rng& rng, double w_scale = 2.0, double phidot_scale = 5.0) {
  BallState s;
  s.p_WO = Vec2(rng.normal(), rng.normal());
  s.q_WB = random_quaternion(rng);
  s.phi = rng.uniform(0.0, 2.0 * std::numbers::pi);
  s.w_WB_W = w_scale * Vec3(rng.normal(), rng.normal(), rng.normal());
  s.phidot = phidot_scale * rng.normal();
  return to_vector(s);
}

}  // namespace fizzy::test
