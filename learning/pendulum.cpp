#include "learning/pendulum.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace fizzy::learning {

double angle_normalize(double x) {
  constexpr double two_pi = 2.0 * std::numbers::pi;
  const double y = x + std::numbers::pi;
  return y - two_pi * std::floor(y / two_pi) - std::numbers::pi;
}

void PendulumEnv::observe(Eigen::Ref<Eigen::VectorXd> obs) const {
  obs[0] = std::cos(theta_);
  obs[1] = std::sin(theta_);
  obs[2] = theta_dot_;
}

void PendulumEnv::reset(std::uint64_t seed, Eigen::Ref<Eigen::VectorXd> obs) {
  Rng rng(seed);
  theta_ = rng.uniform(-std::numbers::pi, std::numbers::pi);
  theta_dot_ = rng.uniform(-1.0, 1.0);
  steps_ = 0;
  observe(obs);
}

EnvStepInfo PendulumEnv::step(const Eigen::Ref<const Eigen::VectorXd>& action,
                              Eigen::Ref<Eigen::VectorXd> obs) {
  const double u = std::clamp(action[0], -p_.max_torque, p_.max_torque);
  const double th_n = angle_normalize(theta_);
  const double cost = th_n * th_n + 0.1 * theta_dot_ * theta_dot_ + 0.001 * u * u;
  double new_theta_dot = theta_dot_ + (3.0 * p_.g / (2.0 * p_.l) * std::sin(theta_) +
                                       3.0 / (p_.m * p_.l * p_.l) * u) * p_.dt;
  new_theta_dot = std::clamp(new_theta_dot, -p_.max_speed, p_.max_speed);
  theta_ = theta_ + new_theta_dot * p_.dt;
  theta_dot_ = new_theta_dot;
  ++steps_;
  observe(obs);
  EnvStepInfo info;
  info.reward = -cost;
  info.truncated = steps_ >= p_.max_episode_steps;
  return info;
}

}  // namespace fizzy::learning
