#include "learning/vec_env.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <algorithm>
#include <span>
#include <stdexcept>

#include "controllers/lanes.hpp"

namespace fizzy::learning {

VecEnv::VecEnv(std::vector<std::unique_ptr<Env>> envs, std::uint64_t seed, ThreadPool& pool)
    : envs_(std::move(envs)), pool_(pool) {
  if (envs_.empty()) throw std::invalid_argument("VecEnv needs at least one environment");
  obs_dim_ = envs_[0]->obs_dim();
  act_dim_ = envs_[0]->act_dim();
  low_ = envs_[0]->action_low();
  high_ = envs_[0]->action_high();
  const int n = num_envs();
  for (int i = 0; i < n; ++i) seeds_.emplace_back(derive_seed(seed, static_cast<std::uint64_t>(i)));
  obs_ = Eigen::MatrixXd::Zero(obs_dim_, n);
  final_obs_ = Eigen::MatrixXd::Zero(obs_dim_, n);
  rewards_ = Eigen::VectorXd::Zero(n);
  terminated_.assign(n, 0);
  truncated_.assign(n, 0);
  dones_.assign(n, 0);
  success_.assign(n, 0);
  ep_return_.assign(n, 0.0);
  ep_length_.assign(n, 0);
  for (auto& e : envs_) {
    GoalTask* task = e->lane_task();
    if (!task || !lane_capable(*task)) {
      lane_tasks_.clear();
      break;
    }
    lane_tasks_.push_back(task);
  }
}

void VecEnv::reset() {
  const int n = num_envs();
  for (int i = 0; i < n; ++i) {
    envs_[i]->reset(seeds_[i].next(), obs_.col(i));
    ep_return_[i] = 0.0;
    ep_length_[i] = 0;
  }
}

void VecEnv::after_step(int i, const EnvStepInfo& info) {
  rewards_[i] = info.reward;
  terminated_[i] = info.terminated;
  truncated_[i] = info.truncated && !info.terminated;
  dones_[i] = info.terminated || info.truncated;
  success_[i] = info.success;
  ep_return_[i] += info.reward;
  ep_length_[i] += 1;
  if (dones_[i]) {
    final_obs_.col(i) = obs_.col(i);
    envs_[i]->reset(seeds_[i].next(), obs_.col(i));
  }
}

void VecEnv::step(const Eigen::MatrixXd& actions) {
  const int n = num_envs();
  if (lanes_ && !lane_tasks_.empty()) {
    // Groups of kLaneWidth consecutive envs, one group per pool task.
    const int groups = (n + kLaneWidth - 1) / kLaneWidth;
    pool_.parallel_for(groups, [&](int g) {
      const int b = g * kLaneWidth, m = std::min(kLaneWidth, n - b);
      double u[kLaneWidth];
      StepResult res[kLaneWidth];
      for (int j = 0; j < m; ++j) u[j] = actions(0, b + j);
      step_lanes(std::span<GoalTask* const>(lane_tasks_.data() + b, m),
                 std::span<const double>(u, m), std::span<StepResult>(res, m));
      for (int j = 0; j < m; ++j) {
        obs_.col(b + j) = res[j].obs;
        after_step(b + j, FizzyEnv::info(res[j]));
      }
    });
  } else {
    pool_.parallel_for(n, [&](int i) {
      after_step(i, envs_[i]->step(actions.col(i), obs_.col(i)));
    });
  }
  // A diverged simulation (RK4 blown up, e.g. an ideal torque source spinning the block
  // without bound) must stop the run, not train the networks on NaN (issue 13).
  for (int i = 0; i < n; ++i) {
    if (std::isfinite(rewards_[i]) && obs_.col(i).allFinite() && (!dones_[i] || final_obs_.col(i).allFinite())) continue;
    throw EnvDiverged("environment " + std::to_string(i) +
                             " diverged (non-finite observation or reward): its simulation blew up; "
                             "for a design without no_load_speed (an ideal torque source) give no_load_speed, "
                             "which bounds the block's speed");
  }
  finished_.clear();
  for (int i = 0; i < num_envs(); ++i) {
    if (!dones_[i]) continue;
    finished_.push_back({ep_return_[i], ep_length_[i], success_[i] != 0});
    ep_return_[i] = 0.0;
    ep_length_[i] = 0;
  }
}

}  // namespace fizzy::learning
