#pragma once
// Proximal Policy Optimization (Schulman et al. 2017), clip variant, as stable-baselines3
// implements it: Gaussian policy with a state-independent log-std, separate actor and
// critic networks, one Adam over both, GAE, clipped surrogate, value loss, entropy bonus,
// advantages normalized per minibatch, global-norm gradient clipping, and time-limit
// truncation handled by bootstrapping the reward with γ V(s_final).
//
// Losses on a minibatch of M samples (r_i = exp(log π(a_i|s_i) − log π_old(a_i|s_i)),
// Â_i the advantages normalized to zero mean, unit (unbiased) std):
//   L_clip = −mean_i min(r_i Â_i, clip(r_i, 1 − ε, 1 + ε) Â_i)
//   L_V    = mean_i (R_i − V(s_i))²
//   L_H    = −mean_i H[π(·|s_i)],  H = Σ_j (½ + ½ log 2π + log σ_j)
//   L      = L_clip + c_V L_V + c_H L_H
// GAE (Schulman et al. 2016), with d_t = 1 if the episode ended after step t:
//   δ_t = r_t + γ (1 − d_t) V(s_{t+1}) − V(s_t),   A_t = δ_t + γ λ (1 − d_t) A_{t+1},
//   R_t = A_t + V(s_t).
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "common/field_list.hpp"
#include "learning/network.hpp"
#include "learning/normalizer.hpp"
#include "learning/optim.hpp"
#include "learning/policy.hpp"
#include "learning/trainer_times.hpp"
#include "learning/vec_env.hpp"

namespace fizzy::learning {

// Defaults: the paper's Fizzy settings (SPEC §5, Appendix A-2) and SB3 defaults for the
// rest (c_V 0.5, c_H 0, max grad norm 0.5, log σ_0 = 0, Adam ε 1e-5).
struct PpoOptions {
  int n_steps = 256;            // rollout length per environment
  int batch_size = 256;         // minibatch size
  int n_epochs = 3;
  double learning_rate = 3e-4;
  // "constant", or "linear": lr · (1 − steps/horizon) with the horizon the run's step
  // budget (rl-baselines3-zoo's lin_ schedules), so the last updates are small.
  std::string lr_schedule = "constant";
  double gamma = 0.995;
  double gae_lambda = 0.95;
  double clip_range = 0.2;
  double ent_coef = 0.0;
  double vf_coef = 0.5;
  double max_grad_norm = 0.5;
  double log_std_init = 0.0;
  double adam_epsilon = 1e-5;
  bool normalize_advantage = true;
  bool normalize_obs = true;
  bool normalize_reward = true;
  ArchitectureOptions network;

  // rl-baselines3-zoo's Pendulum-v1 settings without gSDE (4 envs, 1024 steps, γ 0.9,
  // 10 epochs, batch 64), lr 3e-4 instead of 1e-3, MLP 64-64 tanh.
  static PpoOptions Pendulum();
  bool IsValid(std::string* why = nullptr) const;
  // The JSON fields, once (common/field_list.hpp): ToJson writes them, FromJson reads them.
  static constexpr auto Fields() {
    using F = PpoOptions;
    using json_fields::field;
    return std::tuple{field("n_steps", &F::n_steps), field("batch_size", &F::batch_size),
                      field("n_epochs", &F::n_epochs), field("learning_rate", &F::learning_rate),
                      field("lr_schedule", &F::lr_schedule), field("gamma", &F::gamma),
                      field("gae_lambda", &F::gae_lambda), field("clip_range", &F::clip_range),
                      field("ent_coef", &F::ent_coef), field("vf_coef", &F::vf_coef),
                      field("max_grad_norm", &F::max_grad_norm), field("log_std_init", &F::log_std_init),
                      field("adam_epsilon", &F::adam_epsilon),
                      field("normalize_advantage", &F::normalize_advantage),
                      field("normalize_obs", &F::normalize_obs),
                      field("normalize_reward", &F::normalize_reward), field("network", &F::network)};
  }
  nlohmann::json ToJson() const;
  // Fields of `j` override `base`; unknown fields are InputErrors.
  static PpoOptions FromJson(const nlohmann::json& j, PpoOptions base);
};

// GAE over T steps of N envs (T x N matrices). dones(t, n) = 1 if env n's episode ended
// after step t (terminated or truncated; a truncation's bootstrap is already in the reward).
void compute_gae(const Matrix& rewards, const Matrix& values, const Matrix& dones,
                 const Vector& last_values, double gamma, double lambda, Matrix& advantages,
                 Matrix& returns);

// Diagonal-Gaussian log-density per column: Σ_j −½((a−μ)/σ)² − log σ_j − ½ log 2π.
Vector gaussian_log_prob(const Matrix& actions, const Matrix& mean, const Vector& log_std);

struct PpoLoss {
  double policy_loss = 0.0, value_loss = 0.0, entropy_loss = 0.0, total = 0.0;
  double clip_fraction = 0.0, approx_kl = 0.0;
  Matrix grad_mean;    // dL/dμ (act_dim x M)
  Vector grad_log_std; // dL/dlog σ (act_dim)
  Vector grad_value;   // dL/dV (M)
};

// The loss and its gradients on one minibatch (columns are samples).
PpoLoss ppo_loss(const Matrix& actions, const Matrix& mean, const Vector& log_std,
                 const Vector& old_log_prob, const Vector& advantages, const Vector& returns,
                 const Vector& values, const PpoOptions& options);

class PpoTrainer {
 public:
  // The trainer keeps a reference to `env`, which must outlive it.
  PpoTrainer(const PpoOptions& options, VecEnv& env, std::uint64_t seed);

  // One rollout of n_steps x N transitions, then n_epochs of minibatch updates.
  void iterate();

  std::int64_t steps() const { return steps_; }
  // The step count at which a linear learning-rate schedule reaches 0 (the run's budget).
  void set_schedule_horizon(std::int64_t steps) { horizon_ = steps; }
  double current_learning_rate() const;
  const PpoOptions& options() const { return options_; }
  const TrainerTimes& times() const { return times_; }
  const PpoLoss& last_loss() const { return last_loss_; }
  const Vector& log_std() const { return log_std_; }
  // Episodes finished since the last call.
  std::vector<EpisodeRecord> take_episodes();

  Policy policy(const std::string& env_name) const;
  nlohmann::json SaveState() const;
  // Restores networks, optimizer, normalizers and the step count; the random streams
  // are re-derived from (seed, steps) and the environments start new episodes.
  void LoadState(const nlohmann::json& j);

 private:
  void collect_rollout();
  void update();
  void reseed(std::uint64_t seed);

  PpoOptions options_;
  VecEnv& env_;
  std::uint64_t seed_;
  Network actor_, critic_;
  Vector log_std_;
  Adam adam_actor_, adam_log_std_, adam_critic_;
  ObsNormalizer obs_norm_;
  RewardNormalizer reward_norm_;
  Rng noise_rng_, shuffle_rng_;
  std::int64_t steps_ = 0;
  std::int64_t horizon_ = 0;
  bool started_ = false;
  TrainerTimes times_;
  PpoLoss last_loss_;
  std::vector<EpisodeRecord> episodes_;

  // Rollout storage (column t * N + n) and scratch, allocated once.
  Matrix cur_obs_;                 // normalized current observation (obs_dim x N)
  Matrix buf_obs_, buf_act_;       // obs_dim x TN, act_dim x TN
  Vector buf_logp_;
  Matrix buf_rewards_, buf_values_, buf_dones_, adv_, ret_;  // T x N
  Matrix act_, env_act_, final_norm_;
  NetworkWorkspace ws_actor_, ws_critic_;
  Matrix mb_obs_, mb_act_;
  Vector mb_logp_, mb_adv_, mb_ret_;
  Vector grad_actor_, grad_critic_, grad_log_std_;
  std::vector<int> perm_;
};

}  // namespace fizzy::learning
