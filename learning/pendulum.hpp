#pragma once
// Gymnasium's Pendulum-v1, reimplemented exactly (gymnasium/envs/classic_control/
// pendulum.py, with the 200-step TimeLimit wrapper):
//
//   u = clip(u, −2, 2)
//   cost = θ_n² + 0.1 θ̇² + 0.001 u²,   θ_n = ((θ + π) mod 2π) − π   (reward = −cost)
//   θ̇' = clip(θ̇ + (3 g / (2 l) sin θ + 3 / (m l²) u) dt, −8, 8),   θ' = θ + θ̇' dt
//
// with g = 10, m = 1, l = 1, dt = 0.05; the cost uses the state before the step. Reset:
// θ ~ U(−π, π), θ̇ ~ U(−1, 1). Observation (cos θ, sin θ, θ̇). Never terminates; truncated
// after 200 steps.
#include "common/random.hpp"
#include "learning/env.hpp"

namespace fizzy::learning {

struct PendulumParams {
  double max_speed = 8.0;   // rad/s
  double max_torque = 2.0;  // N m
  double dt = 0.05;         // s
  double g = 10.0;          // m/s²
  double m = 1.0;           // kg
  double l = 1.0;           // m
  int max_episode_steps = 200;
};

class PendulumEnv final : public Env {
 public:
  explicit PendulumEnv(const PendulumParams& params = {}) : p_(params) {}
  int obs_dim() const override { return 3; }
  int act_dim() const override { return 1; }
  Eigen::VectorXd action_low() const override { return Eigen::VectorXd::Constant(1, -p_.max_torque); }
  Eigen::VectorXd action_high() const override { return Eigen::VectorXd::Constant(1, p_.max_torque); }
  std::string name() const override { return "pendulum"; }
  void reset(std::uint64_t seed, Eigen::Ref<Eigen::VectorXd> obs) override;
  EnvStepInfo step(const Eigen::Ref<const Eigen::VectorXd>& action,
                   Eigen::Ref<Eigen::VectorXd> obs) override;

  // State access for tests.
  double theta() const { return theta_; }
  double theta_dot() const { return theta_dot_; }
  void set_state(double theta, double theta_dot) {
    theta_ = theta;
    theta_dot_ = theta_dot;
    steps_ = 0;
  }

 private:
  void observe(Eigen::Ref<Eigen::VectorXd> obs) const;
  PendulumParams p_;
  double theta_ = 0.0, theta_dot_ = 0.0;
  int steps_ = 0;
};

// Python's ((x + π) % 2π) − π, with floor-mod semantics for negative x.
double angle_normalize(double x);

}  // namespace fizzy::learning
