#pragma once
// Soft Actor-Critic (Haarnoja et al. 2018, with automatic entropy tuning), as
// stable-baselines3 implements it: tanh-squashed Gaussian actor, twin Q critics with
// Polyak-averaged targets, entropy coefficient α tuned toward the target entropy −dim(A),
// uniform replay, `gradient_steps` updates per vector-env step.
//
// Actor: (μ, s) = f(obs), s clamped to [−20, 2], σ = e^s; u = μ + σ ε, ε ~ N(0, I);
// y = tanh u ∈ (−1, 1) (the env gets low + (y + 1)/2 (high − low)). Log-density of y with
// the change-of-variables correction, written stably:
//   log π(y|s) = Σ_j [−½ ε_j² − s_j − ½ log 2π − log(1 − tanh² u_j)],
//   log(1 − tanh² u) = 2 (log 2 − u − softplus(−2u)).
// Losses on a batch of B transitions (d = 1 only for true termination, not truncation):
//   y_Q   = r + γ (1 − d) (min_k Q'_k(s', y') − α log π(y'|s')),  y' ~ π(·|s')
//   L_Q   = ½ Σ_k mean (Q_k(s, a) − y_Q)²
//   L_π   = mean (α log π(y|s) − min_k Q_k(s, y)),  y ~ π(·|s) reparameterized
//   L_α   = −mean log α · (log π(y|s) + H_target)
//   θ'_k ← (1 − τ) θ'_k + τ θ_k
#include <cstdint>
#include <limits>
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

// Defaults: the paper's Fizzy settings (SPEC §5) and SB3 defaults for the rest.
// gradient_steps counts updates per vector-env step (SB3's train_freq = 1 step of all
// envs, gradient_steps = 2).
struct SacOptions {
  double learning_rate = 3e-4;
  int buffer_size = 1000000;
  int batch_size = 256;
  double tau = 0.005;
  double gamma = 0.995;
  int learning_starts = 100;  // env steps of uniform random actions before learning
  int gradient_steps = 2;
  double init_entropy_coef = 1.0;
  bool auto_entropy = true;  // false: α stays init_entropy_coef
  double target_entropy = std::numeric_limits<double>::quiet_NaN();  // NaN: −dim(A)
  bool normalize_obs = true;
  bool normalize_reward = true;
  ArchitectureOptions network;

  // rl-baselines3-zoo's Pendulum-v1 settings: lr 1e-3, γ 0.99, 1 update per step, no
  // normalization; MLP (64, 64) ReLU (SB3's default is (256, 256): 16x the compute).
  static SacOptions Pendulum();
  bool IsValid(std::string* why = nullptr) const;
  // The JSON fields, once (common/field_list.hpp); target_entropy NaN is null.
  static constexpr auto Fields() {
    using F = SacOptions;
    using json_fields::field;
    return std::tuple{field("learning_rate", &F::learning_rate), field("buffer_size", &F::buffer_size),
                      field("batch_size", &F::batch_size), field("tau", &F::tau), field("gamma", &F::gamma),
                      field("learning_starts", &F::learning_starts),
                      field("gradient_steps", &F::gradient_steps),
                      field("init_entropy_coef", &F::init_entropy_coef),
                      field("auto_entropy", &F::auto_entropy),
                      json_fields::nullable_number("target_entropy", &F::target_entropy),
                      field("normalize_obs", &F::normalize_obs),
                      field("normalize_reward", &F::normalize_reward), field("network", &F::network)};
  }
  nlohmann::json ToJson() const;
  static SacOptions FromJson(const nlohmann::json& j, SacOptions base);
};

// Squashed-Gaussian sample of a batch (act_dim x B each).
struct SquashedSample {
  Matrix log_std;  // clamped s
  Matrix u, y;     // pre-squash and squashed actions
  Vector log_prob; // log π(y|s) per column
};
inline constexpr double kLogStdMin = -20.0, kLogStdMax = 2.0;
// actor_out: (2 act_dim) x B, rows [μ; s]. eps: act_dim x B standard normals.
void squashed_sample(const Matrix& actor_out, const Matrix& eps, SquashedSample& out);
// Given dL/dy (act_dim x B) and dL/dlogπ (B), the gradient wrt the actor output [μ; s]
// (zero for s where the clamp is active).
void squashed_backward(const Matrix& actor_out, const Matrix& eps, const SquashedSample& s,
                       const Matrix& grad_y, const Vector& grad_log_prob, Matrix& grad_out);

// y_Q = r + γ (1 − d) (min(q1', q2') − α log π') for one transition.
inline double sac_critic_target(double reward, bool terminated, double q1_next, double q2_next,
                                double log_prob_next, double alpha, double gamma) {
  const double soft_value = (q1_next < q2_next ? q1_next : q2_next) - alpha * log_prob_next;
  return reward + (terminated ? 0.0 : gamma * soft_value);
}
// dL_α/d log α = −mean(log π + H_target).
inline double sac_log_alpha_gradient(const Vector& log_prob, double target_entropy) {
  return -(log_prob.array() + target_entropy).mean();
}

class ReplayBuffer {
 public:
  ReplayBuffer(int capacity, int obs_dim, int act_dim);
  void add(const Eigen::Ref<const Vector>& obs, const Eigen::Ref<const Vector>& action,
           double reward, const Eigen::Ref<const Vector>& next_obs, bool terminated);
  int size() const { return size_; }
  int capacity() const { return capacity_; }
  Matrix obs, next_obs, actions;  // raw observations, actions in [−1, 1]
  Vector rewards, terminated;     // raw rewards; 1 = true termination

 private:
  int capacity_ = 0, size_ = 0, pos_ = 0;
};

class SacTrainer {
 public:
  SacTrainer(const SacOptions& options, VecEnv& env, std::uint64_t seed);

  // One vector-env step (N transitions) and, after learning_starts, gradient_steps updates.
  void iterate();
  // One gradient update on a sampled batch (public for tests).
  void gradient_update();

  std::int64_t steps() const { return steps_; }
  const SacOptions& options() const { return options_; }
  const TrainerTimes& times() const { return times_; }
  double entropy_coef() const { return std::exp(log_alpha_[0]); }
  double last_critic_loss() const { return critic_loss_; }
  double last_actor_loss() const { return actor_loss_; }
  std::vector<EpisodeRecord> take_episodes();
  const ReplayBuffer& buffer() const { return buffer_; }

  Policy policy(const std::string& env_name) const;
  // The replay buffer is not saved: after a resume it refills (SB3 default too).
  nlohmann::json SaveState() const;
  void LoadState(const nlohmann::json& j);

 private:
  void reseed(std::uint64_t seed);
  void fill_normal(Matrix& m);

  SacOptions options_;
  VecEnv& env_;
  std::uint64_t seed_;
  double target_entropy_;
  Network actor_, q1_, q2_, q1_target_, q2_target_;
  Adam adam_actor_, adam_q1_, adam_q2_, adam_alpha_;
  Vector log_alpha_;
  ObsNormalizer obs_norm_;
  RewardNormalizer reward_norm_;
  ReplayBuffer buffer_;
  Rng noise_rng_, sample_rng_;
  std::int64_t steps_ = 0;
  bool started_ = false;
  TrainerTimes times_;
  double critic_loss_ = 0.0, actor_loss_ = 0.0;
  std::vector<EpisodeRecord> episodes_;

  // Scratch, allocated once per batch size.
  Matrix prev_obs_, cur_norm_, y_, env_act_, eps_;
  Matrix b_obs_, b_next_, b_act_, q_in_, q_in_next_, grad_out_, grad_x1_, grad_x2_, grad_y_;
  Vector b_rew_, b_term_, target_;
  Matrix eps_roll_, eps_next_;
  SquashedSample sample_, sample_next_, sample_roll_;
  NetworkWorkspace ws_roll_, ws_actor_, ws_actor_next_, ws_q1_, ws_q2_, ws_q1t_, ws_q2t_;
  Vector g_actor_, g_q1_, g_q2_;
};

}  // namespace fizzy::learning
