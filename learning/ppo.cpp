#include "learning/ppo.hpp"

#include <chrono>
#include <cmath>
#include <numbers>

#include "common/error.hpp"
#include "common/json_fields.hpp"
#include "common/run_clock.hpp"

namespace fizzy::learning {

namespace {

// Sub-streams of the trainer seed (derive_seed(seed, k)).
constexpr std::uint64_t kInitStream = 1, kNoiseStream = 2, kShuffleStream = 3;

}  // namespace

PpoOptions PpoOptions::Pendulum() {
  PpoOptions o;
  o.n_steps = 1024;
  o.batch_size = 64;
  o.n_epochs = 10;
  // The zoo's 1e-3 is tuned for gSDE exploration; with a state-independent log-std it
  // shrinks σ before the swing-up is found (seed 1: −600 at 200k); 3e-4 reaches ≈ −190.
  o.learning_rate = 3e-4;
  o.gamma = 0.9;
  o.gae_lambda = 0.95;
  o.clip_range = 0.2;
  o.ent_coef = 0.0;
  o.network.kind = "mlp";
  o.network.hidden = {64, 64};
  o.network.activation = "tanh";
  return o;
}

bool PpoOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (n_steps < 1) return fail("n_steps must be >= 1");
  if (batch_size < 1) return fail("batch_size must be >= 1");
  if (n_epochs < 1) return fail("n_epochs must be >= 1");
  if (!(learning_rate > 0)) return fail("learning_rate must be > 0");
  if (lr_schedule != "constant" && lr_schedule != "linear") {
    return fail("lr_schedule must be constant or linear");
  }
  if (!(gamma > 0 && gamma <= 1)) return fail("gamma must be in (0, 1]");
  if (!(gae_lambda >= 0 && gae_lambda <= 1)) return fail("gae_lambda must be in [0, 1]");
  if (!(clip_range > 0)) return fail("clip_range must be > 0");
  if (!(ent_coef >= 0)) return fail("ent_coef must be >= 0");
  if (!(vf_coef >= 0)) return fail("vf_coef must be >= 0");
  if (!(max_grad_norm > 0)) return fail("max_grad_norm must be > 0");
  if (!std::isfinite(log_std_init)) return fail("log_std_init must be finite");
  if (!(adam_epsilon > 0)) return fail("adam_epsilon must be > 0");
  return network.IsValid(why);
}

nlohmann::json PpoOptions::ToJson() const { return json_fields::fields_to_json(*this); }

PpoOptions PpoOptions::FromJson(const nlohmann::json& j, PpoOptions o) {
  json_fields::fields_from_json(j, "ppo", o);
  std::string why;
  if (!o.IsValid(&why)) throw InputError("ppo options: " + why);
  return o;
}

void compute_gae(const Matrix& rewards, const Matrix& values, const Matrix& dones,
                 const Vector& last_values, double gamma, double lambda, Matrix& advantages,
                 Matrix& returns) {
  const Eigen::Index T = rewards.rows(), N = rewards.cols();
  advantages.resize(T, N);
  for (Eigen::Index n = 0; n < N; ++n) {
    double last_gae = 0.0;
    for (Eigen::Index t = T - 1; t >= 0; --t) {
      const double next_value = t == T - 1 ? last_values[n] : values(t + 1, n);
      const double not_done = 1.0 - dones(t, n);
      const double delta = rewards(t, n) + gamma * not_done * next_value - values(t, n);
      last_gae = delta + gamma * lambda * not_done * last_gae;
      advantages(t, n) = last_gae;
    }
  }
  returns = advantages + values;
}

Vector gaussian_log_prob(const Matrix& actions, const Matrix& mean, const Vector& log_std) {
  const Eigen::ArrayXd inv_std = (-log_std.array()).exp();
  const double c = 0.5 * std::log(2.0 * std::numbers::pi);
  const Matrix z = ((actions - mean).array().colwise() * inv_std).matrix();
  return (-0.5 * z.array().square().colwise().sum()).matrix().transpose().array() -
         log_std.sum() - c * static_cast<double>(log_std.size());
}

PpoLoss ppo_loss(const Matrix& actions, const Matrix& mean, const Vector& log_std,
                 const Vector& old_log_prob, const Vector& advantages, const Vector& returns,
                 const Vector& values, const PpoOptions& options) {
  const Eigen::Index M = actions.cols(), A = actions.rows();
  const double inv_m = 1.0 / static_cast<double>(M);
  PpoLoss out;
  Vector adv = advantages;
  if (options.normalize_advantage && M > 1) {
    const double mu = adv.mean();
    const double sd = std::sqrt((adv.array() - mu).square().sum() / static_cast<double>(M - 1));
    adv = (adv.array() - mu) / (sd + 1e-8);
  }
  const Vector logp = gaussian_log_prob(actions, mean, log_std);
  const Eigen::ArrayXd inv_var = (-2.0 * log_std.array()).exp();
  out.grad_mean.resize(A, M);
  out.grad_log_std = Vector::Zero(A);
  double clipped = 0.0;
  for (Eigen::Index i = 0; i < M; ++i) {
    const double log_ratio = logp[i] - old_log_prob[i];
    const double ratio = std::exp(log_ratio);
    const double ratio_c = std::clamp(ratio, 1.0 - options.clip_range, 1.0 + options.clip_range);
    const double unclipped = ratio * adv[i], clipped_obj = ratio_c * adv[i];
    out.policy_loss -= std::min(unclipped, clipped_obj) * inv_m;
    if (std::abs(ratio - 1.0) > options.clip_range) clipped += 1.0;
    out.approx_kl += ((ratio - 1.0) - log_ratio) * inv_m;
    // d(−min)/d logp: the unclipped branch is active when it is the smaller one.
    const double g_logp = unclipped <= clipped_obj ? -adv[i] * ratio * inv_m : 0.0;
    const Eigen::ArrayXd diff = (actions.col(i) - mean.col(i)).array();
    out.grad_mean.col(i) = (g_logp * diff * inv_var).matrix();
    out.grad_log_std.array() += g_logp * (diff.square() * inv_var - 1.0);
  }
  out.clip_fraction = clipped * inv_m;
  const double entropy =
      (0.5 + 0.5 * std::log(2.0 * std::numbers::pi)) * static_cast<double>(A) + log_std.sum();
  out.entropy_loss = -entropy;
  out.grad_log_std.array() -= options.ent_coef;
  out.value_loss = (returns - values).squaredNorm() * inv_m;
  out.grad_value = options.vf_coef * 2.0 * inv_m * (values - returns);
  out.total = out.policy_loss + options.ent_coef * out.entropy_loss + options.vf_coef * out.value_loss;
  return out;
}

PpoTrainer::PpoTrainer(const PpoOptions& options, VecEnv& env, std::uint64_t seed)
    : options_(options), env_(env), seed_(seed) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("ppo options: " + why);
  const int obs_dim = env.obs_dim(), act_dim = env.act_dim(), N = env.num_envs();
  actor_ = Network(options.network.Spec(obs_dim, 0, act_dim));
  critic_ = Network(options.network.Spec(obs_dim, 0, 1));
  Rng init(derive_seed(seed, kInitStream));
  // SB3: orthogonal init, gain √2 hidden, 0.01 for the policy mean, 1 for the value.
  actor_.init_orthogonal(init, std::sqrt(2.0), 0.01);
  critic_.init_orthogonal(init, std::sqrt(2.0), 1.0);
  log_std_ = Vector::Constant(act_dim, options.log_std_init);
  ws_actor_ = NetworkWorkspace(options.network.pass_precision());
  ws_critic_ = NetworkWorkspace(options.network.pass_precision());
  AdamOptions adam;
  adam.epsilon = options.adam_epsilon;
  adam_actor_ = Adam(actor_.num_params(), adam);
  adam_critic_ = Adam(critic_.num_params(), adam);
  adam_log_std_ = Adam(act_dim, adam);
  obs_norm_ = ObsNormalizer(obs_dim, options.normalize_obs);
  reward_norm_ = RewardNormalizer(N, options.gamma, options.normalize_reward);
  reseed(seed);

  const Eigen::Index T = options.n_steps, TN = T * N;
  cur_obs_.resize(obs_dim, N);
  buf_obs_.resize(obs_dim, TN);
  buf_act_.resize(act_dim, TN);
  buf_logp_.resize(TN);
  buf_rewards_.resize(T, N);
  buf_values_.resize(T, N);
  buf_dones_.resize(T, N);
  act_.resize(act_dim, N);
  env_act_.resize(act_dim, N);
  final_norm_.resize(obs_dim, N);
  grad_actor_.resize(actor_.num_params());
  grad_critic_.resize(critic_.num_params());
  grad_log_std_.resize(act_dim);
  perm_.resize(TN);
}

void PpoTrainer::reseed(std::uint64_t seed) {
  noise_rng_ = Rng(derive_seed(seed, kNoiseStream));
  shuffle_rng_ = Rng(derive_seed(seed, kShuffleStream));
}

std::vector<EpisodeRecord> PpoTrainer::take_episodes() {
  std::vector<EpisodeRecord> out;
  out.swap(episodes_);
  return out;
}

void PpoTrainer::iterate() {
  auto t0 = Clock::now();
  collect_rollout();
  times_.rollout_seconds += seconds_since(t0);
  t0 = Clock::now();
  update();
  times_.update_seconds += seconds_since(t0);
}

void PpoTrainer::collect_rollout() {
  const int N = env_.num_envs(), A = env_.act_dim();
  const Vector& low = env_.action_low();
  const Vector& high = env_.action_high();
  if (!started_) {
    env_.reset();
    obs_norm_.update(env_.obs());
    obs_norm_.normalize(env_.obs(), cur_obs_);
    started_ = true;
  }
  const Eigen::ArrayXd std_dev = log_std_.array().exp();
  for (int t = 0; t < options_.n_steps; ++t) {
    actor_.forward(cur_obs_, ws_actor_);
    critic_.forward(cur_obs_, ws_critic_);
    const Matrix& mean = ws_actor_.output();
    for (int n = 0; n < N; ++n) {
      for (int j = 0; j < A; ++j) act_(j, n) = mean(j, n) + std_dev[j] * noise_rng_.normal();
    }
    const Vector logp = gaussian_log_prob(act_, mean, log_std_);
    const Eigen::Index c0 = static_cast<Eigen::Index>(t) * N;
    buf_obs_.middleCols(c0, N) = cur_obs_;
    buf_act_.middleCols(c0, N) = act_;
    buf_logp_.segment(c0, N) = logp;
    buf_values_.row(t) = ws_critic_.output().row(0);
    // SB3 clips the sampled action to the bounds for the env, and learns from the raw one.
    env_act_ = act_.cwiseMax(low.replicate(1, N)).cwiseMin(high.replicate(1, N));
    env_.step(env_act_);
    steps_ += N;
    for (const auto& e : env_.finished()) episodes_.push_back(e);

    reward_norm_.update(env_.rewards(), env_.dones());
    obs_norm_.update(env_.obs());
    bool any_truncated = false;
    for (int n = 0; n < N; ++n) {
      buf_rewards_(t, n) = reward_norm_.normalize(env_.rewards()[n]);
      buf_dones_(t, n) = env_.dones()[n] ? 1.0 : 0.0;
      any_truncated = any_truncated || env_.truncated()[n];
    }
    if (any_truncated) {
      // Time-limit truncation is not a true end: r_t += γ V(s_final).
      obs_norm_.normalize(env_.final_obs(), final_norm_);
      critic_.forward(final_norm_, ws_critic_);
      for (int n = 0; n < N; ++n) {
        if (env_.truncated()[n]) buf_rewards_(t, n) += options_.gamma * ws_critic_.output()(0, n);
      }
    }
    obs_norm_.normalize(env_.obs(), cur_obs_);
  }
  critic_.forward(cur_obs_, ws_critic_);
  const Vector last_values = ws_critic_.output().row(0).transpose();
  compute_gae(buf_rewards_, buf_values_, buf_dones_, last_values, options_.gamma,
              options_.gae_lambda, adv_, ret_);
}

double PpoTrainer::current_learning_rate() const {
  if (options_.lr_schedule == "constant" || horizon_ <= 0) return options_.learning_rate;
  // SB3: progress_remaining = 1 − steps/total, taken after the rollout.
  const double remaining = 1.0 - static_cast<double>(steps_) / static_cast<double>(horizon_);
  return options_.learning_rate * std::max(0.0, remaining);
}

void PpoTrainer::update() {
  const double lr = current_learning_rate();
  const int N = env_.num_envs();
  const int TN = options_.n_steps * N;
  const int obs_dim = env_.obs_dim(), A = env_.act_dim();
  // Flattened column index t * N + n; the T x N matrices are column-major, so map them
  // through their transposes (N x T, column-major = index n + N t).
  const Matrix adv_t = adv_.transpose(), ret_t = ret_.transpose();
  const Eigen::Map<const Vector> adv_flat(adv_t.data(), TN), ret_flat(ret_t.data(), TN);
  for (int epoch = 0; epoch < options_.n_epochs; ++epoch) {
    for (int i = 0; i < TN; ++i) perm_[i] = i;
    // Fisher-Yates with the trainer's own stream.
    for (int i = TN - 1; i > 0; --i) {
      const int k = static_cast<int>(shuffle_rng_.next() % static_cast<std::uint64_t>(i + 1));
      std::swap(perm_[i], perm_[k]);
    }
    for (int start = 0; start < TN; start += options_.batch_size) {
      const int M = std::min(options_.batch_size, TN - start);
      mb_obs_.resize(obs_dim, M);
      mb_act_.resize(A, M);
      mb_logp_.resize(M);
      mb_adv_.resize(M);
      mb_ret_.resize(M);
      for (int k = 0; k < M; ++k) {
        const int c = perm_[start + k];
        mb_obs_.col(k) = buf_obs_.col(c);
        mb_act_.col(k) = buf_act_.col(c);
        mb_logp_[k] = buf_logp_[c];
        mb_adv_[k] = adv_flat[c];
        mb_ret_[k] = ret_flat[c];
      }
      // Actor and critic are independent networks: their passes and Adam steps run side
      // by side on the environment pool (each writes only its own buffers).
      ThreadPool& pool = env_.pool();
      pool.both([&] { actor_.forward(mb_obs_, ws_actor_); },
                [&] { critic_.forward(mb_obs_, ws_critic_); });
      const Vector values = ws_critic_.output().row(0).transpose();
      last_loss_ = ppo_loss(mb_act_, ws_actor_.output(), log_std_, mb_logp_, mb_adv_, mb_ret_,
                            values, options_);
      pool.both(
          [&] {
            grad_actor_.setZero();
            actor_.backward(last_loss_.grad_mean, ws_actor_, &grad_actor_, nullptr);
          },
          [&] {
            grad_critic_.setZero();
            critic_.backward(last_loss_.grad_value.transpose(), ws_critic_, &grad_critic_, nullptr);
          });
      grad_log_std_ = last_loss_.grad_log_std;
      clip_grad_norm({&grad_actor_, &grad_log_std_, &grad_critic_}, options_.max_grad_norm);
      pool.both(
          [&] {
            adam_actor_.step(actor_.params(), grad_actor_, lr);
            adam_log_std_.step(log_std_, grad_log_std_, lr);
          },
          [&] { adam_critic_.step(critic_.params(), grad_critic_, lr); });
    }
  }
}

Policy PpoTrainer::policy(const std::string& env_name) const {
  return Policy("ppo", env_name, actor_, obs_norm_, env_.action_low(), env_.action_high(), false);
}

nlohmann::json PpoTrainer::SaveState() const {
  return {{"algorithm", "ppo"},
          {"steps", steps_},
          {"seed", seed_},
          {"options", options_.ToJson()},
          {"actor", vector_to_json(actor_.params())},
          {"critic", vector_to_json(critic_.params())},
          {"log_std", vector_to_json(log_std_)},
          {"adam_actor", adam_actor_.ToJson()},
          {"adam_critic", adam_critic_.ToJson()},
          {"adam_log_std", adam_log_std_.ToJson()},
          {"obs_normalizer", obs_norm_.ToJson()},
          {"reward_normalizer", reward_norm_.ToJson()}};
}

void PpoTrainer::LoadState(const nlohmann::json& j) {
  try {
    if (j.at("algorithm").get<std::string>() != "ppo") throw InputError("checkpoint is not a PPO state");
    actor_.set_params(vector_from_json(j.at("actor"), "actor"));
    critic_.set_params(vector_from_json(j.at("critic"), "critic"));
    const Vector ls = vector_from_json(j.at("log_std"), "log_std");
    if (ls.size() != log_std_.size()) throw InputError("checkpoint: log_std has the wrong size");
    log_std_ = ls;
    adam_actor_.LoadJson(j.at("adam_actor"), "adam_actor");
    adam_critic_.LoadJson(j.at("adam_critic"), "adam_critic");
    adam_log_std_.LoadJson(j.at("adam_log_std"), "adam_log_std");
    obs_norm_ = ObsNormalizer::FromJson(j.at("obs_normalizer"), "obs_normalizer");
    reward_norm_.LoadJson(j.at("reward_normalizer"), "reward_normalizer");
    steps_ = j.at("steps").get<std::int64_t>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("checkpoint: ") + e.what());
  }
  reseed(derive_seed(seed_, static_cast<std::uint64_t>(steps_)));
  started_ = false;
}

}  // namespace fizzy::learning
