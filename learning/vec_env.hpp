#pragma once
// N environments stepped in parallel with automatic reset (SB3 VecEnv semantics).
// Determinism: environment i draws its episode seeds from its own stream
// Rng(derive_seed(seed, i)), and a tick writes only env i's columns, so the results are
// the same for any thread count.
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>

#include "common/random.hpp"
#include "learning/env.hpp"
#include "learning/fizzy_env.hpp"
#include "learning/thread_pool.hpp"

namespace fizzy::learning {

// What step() throws when an environment's simulation diverged (a non-finite observation
// or reward): a run stops rather than train on NaN. Its own type so that a caller that
// scores a design can tell a blown-up simulator from a failing run (experiments/jobs.cpp).
class EnvDiverged : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct EpisodeRecord {
  double ret = 0.0;  // undiscounted, unnormalized return
  int length = 0;
  bool success = false;
};

class VecEnv {
 public:
  // `pool` must outlive the VecEnv.
  VecEnv(std::vector<std::unique_ptr<Env>> envs, std::uint64_t seed, ThreadPool& pool);

  int num_envs() const { return static_cast<int>(envs_.size()); }
  int obs_dim() const { return obs_dim_; }
  int act_dim() const { return act_dim_; }
  const Eigen::VectorXd& action_low() const { return low_; }
  const Eigen::VectorXd& action_high() const { return high_; }

  // Starts a fresh episode in every env.
  void reset();
  // Steps env i with actions.col(i) (env-space action, clipped by the env). After the
  // call: obs() is the next observation (the first of a new episode where one ended),
  // final_obs().col(i) the last observation of an episode that ended.
  void step(const Eigen::MatrixXd& actions);

  const Eigen::MatrixXd& obs() const { return obs_; }              // obs_dim x N
  const Eigen::MatrixXd& final_obs() const { return final_obs_; }  // valid where done
  const Eigen::VectorXd& rewards() const { return rewards_; }
  const std::vector<char>& terminated() const { return terminated_; }
  const std::vector<char>& truncated() const { return truncated_; }
  const std::vector<char>& dones() const { return dones_; }  // terminated or truncated
  // Episodes that ended in the last step(), in env order.
  const std::vector<EpisodeRecord>& finished() const { return finished_; }

  // SIMD lanes for FizzyEnvs (on by default); off: one env at a time. Same results.
  void set_lanes(bool on) { lanes_ = on; }
  bool lanes() const { return lanes_ && !lane_tasks_.empty(); }

  // The pool the environments step on; learners run independent network passes on it
  // (actor beside critic, Q1 beside Q2) between steps.
  ThreadPool& pool() { return pool_; }

 private:
  std::vector<std::unique_ptr<Env>> envs_;
  ThreadPool& pool_;
  std::vector<Rng> seeds_;
  int obs_dim_ = 0, act_dim_ = 0;
  Eigen::VectorXd low_, high_;
  Eigen::MatrixXd obs_, final_obs_;
  Eigen::VectorXd rewards_;
  std::vector<char> terminated_, truncated_, dones_, success_;
  std::vector<double> ep_return_;
  std::vector<int> ep_length_;
  std::vector<EpisodeRecord> finished_;
  // The envs' lane_task()s when every env has one on the RK4 integrator: step()
  // advances them kLaneWidth at a time in SIMD lanes (same results as one by one, each
  // result mapped by FizzyEnv::info). Empty otherwise.
  std::vector<GoalTask*> lane_tasks_;
  bool lanes_ = true;
  void after_step(int i, const EnvStepInfo& info);
};

}  // namespace fizzy::learning
