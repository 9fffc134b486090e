#include "learning/sac.hpp"

#include <chrono>
#include <utility>
#include <cmath>
#include <numbers>

#include "common/error.hpp"
#include "common/json_fields.hpp"
#include "common/run_clock.hpp"

namespace fizzy::learning {

namespace {

constexpr std::uint64_t kInitStream = 1, kNoiseStream = 2, kSampleStream = 3;

double softplus(double x) { return std::max(x, 0.0) + std::log1p(std::exp(-std::abs(x))); }

}  // namespace

SacOptions SacOptions::Pendulum() {
  SacOptions o;
  o.learning_rate = 1e-3;
  o.gamma = 0.99;
  o.gradient_steps = 1;
  o.normalize_obs = false;
  o.normalize_reward = false;
  o.network.kind = "mlp";
  // SB3's default is (256, 256); (64, 64) costs 1/16 of the compute per update on this
  // shared 2-core machine and still reaches ≈ −140 at 20k steps (docs/learning.md).
  o.network.hidden = {64, 64};
  o.network.activation = "relu";
  return o;
}

bool SacOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(learning_rate > 0)) return fail("learning_rate must be > 0");
  if (buffer_size < 1) return fail("buffer_size must be >= 1");
  if (batch_size < 1) return fail("batch_size must be >= 1");
  if (!(tau > 0 && tau <= 1)) return fail("tau must be in (0, 1]");
  if (!(gamma > 0 && gamma <= 1)) return fail("gamma must be in (0, 1]");
  if (learning_starts < 0) return fail("learning_starts must be >= 0");
  if (gradient_steps < 0) return fail("gradient_steps must be >= 0");
  if (!(init_entropy_coef > 0)) return fail("init_entropy_coef must be > 0");
  if (std::isinf(target_entropy)) return fail("target_entropy must be finite (or null for -dim(A))");
  return network.IsValid(why);
}

nlohmann::json SacOptions::ToJson() const { return json_fields::fields_to_json(*this); }

SacOptions SacOptions::FromJson(const nlohmann::json& j, SacOptions o) {
  json_fields::fields_from_json(j, "sac", o);
  std::string why;
  if (!o.IsValid(&why)) throw InputError("sac options: " + why);
  return o;
}

void squashed_sample(const Matrix& actor_out, const Matrix& eps, SquashedSample& out) {
  const Eigen::Index A = actor_out.rows() / 2, B = actor_out.cols();
  ensure_shape(out.log_std, A, B);
  ensure_shape(out.u, A, B);
  ensure_shape(out.y, A, B);
  if (out.log_prob.size() != B) out.log_prob.resize(B);
  out.log_std = actor_out.bottomRows(A).cwiseMax(kLogStdMin).cwiseMin(kLogStdMax);
  out.u = actor_out.topRows(A).array() + out.log_std.array().exp() * eps.array();
  out.y = out.u.array().tanh();
  const double c = 0.5 * std::log(2.0 * std::numbers::pi);
  for (Eigen::Index i = 0; i < B; ++i) {
    double lp = 0.0;
    for (Eigen::Index j = 0; j < A; ++j) {
      const double u = out.u(j, i);
      const double log_one_minus_y2 = 2.0 * (std::numbers::ln2 - u - softplus(-2.0 * u));
      lp += -0.5 * eps(j, i) * eps(j, i) - out.log_std(j, i) - c - log_one_minus_y2;
    }
    out.log_prob[i] = lp;
  }
}

void squashed_backward(const Matrix& actor_out, const Matrix& eps, const SquashedSample& s,
                       const Matrix& grad_y, const Vector& grad_log_prob, Matrix& grad_out) {
  const Eigen::Index A = actor_out.rows() / 2, B = actor_out.cols();
  ensure_shape(grad_out, 2 * A, B);
  for (Eigen::Index i = 0; i < B; ++i) {
    for (Eigen::Index j = 0; j < A; ++j) {
      const double y = s.y(j, i);
      // d log π / du = 2 tanh u (from −log(1 − tanh² u)); dy/du = 1 − y².
      const double g_u = grad_y(j, i) * (1.0 - y * y) + grad_log_prob[i] * 2.0 * y;
      grad_out(j, i) = g_u;
      const double raw = actor_out(A + j, i);
      const bool inside = raw >= kLogStdMin && raw <= kLogStdMax;
      // du/ds = σ ε; the Gaussian term contributes −1 to d log π / ds.
      grad_out(A + j, i) =
          inside ? g_u * std::exp(s.log_std(j, i)) * eps(j, i) - grad_log_prob[i] : 0.0;
    }
  }
}

ReplayBuffer::ReplayBuffer(int capacity, int obs_dim, int act_dim)
    : obs(obs_dim, capacity),
      next_obs(obs_dim, capacity),
      actions(act_dim, capacity),
      rewards(capacity),
      terminated(capacity),
      capacity_(capacity) {}

void ReplayBuffer::add(const Eigen::Ref<const Vector>& o, const Eigen::Ref<const Vector>& a,
                       double r, const Eigen::Ref<const Vector>& next, bool term) {
  obs.col(pos_) = o;
  actions.col(pos_) = a;
  rewards[pos_] = r;
  next_obs.col(pos_) = next;
  terminated[pos_] = term ? 1.0 : 0.0;
  pos_ = (pos_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
}

SacTrainer::SacTrainer(const SacOptions& options, VecEnv& env, std::uint64_t seed)
    : options_(options),
      env_(env),
      seed_(seed),
      buffer_(options.buffer_size, env.obs_dim(), env.act_dim()) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("sac options: " + why);
  const int obs_dim = env.obs_dim(), A = env.act_dim(), N = env.num_envs();
  target_entropy_ = std::isnan(options.target_entropy) ? -static_cast<double>(A) : options.target_entropy;
  actor_ = Network(options.network.Spec(obs_dim, 0, 2 * A));
  q1_ = Network(options.network.Spec(obs_dim, A, 1));
  q2_ = Network(options.network.Spec(obs_dim, A, 1));
  Rng init(derive_seed(seed, kInitStream));
  // PyTorch's default Linear init, as SB3's SAC uses.
  actor_.init_uniform_fan_in(init);
  q1_.init_uniform_fan_in(init);
  q2_.init_uniform_fan_in(init);
  q1_target_ = q1_;
  q2_target_ = q2_;
  adam_actor_ = Adam(actor_.num_params(), {});
  adam_q1_ = Adam(q1_.num_params(), {});
  adam_q2_ = Adam(q2_.num_params(), {});
  adam_alpha_ = Adam(1, {});
  log_alpha_ = Vector::Constant(1, std::log(options.init_entropy_coef));
  for (NetworkWorkspace* ws : {&ws_roll_, &ws_actor_, &ws_actor_next_, &ws_q1_, &ws_q2_, &ws_q1t_, &ws_q2t_}) {
    *ws = NetworkWorkspace(options.network.pass_precision());
  }
  obs_norm_ = ObsNormalizer(obs_dim, options.normalize_obs);
  reward_norm_ = RewardNormalizer(N, options.gamma, options.normalize_reward);
  reseed(seed);
  prev_obs_.resize(obs_dim, N);
  cur_norm_.resize(obs_dim, N);
  y_.resize(A, N);
  env_act_.resize(A, N);
  eps_roll_.resize(A, N);
  g_actor_.resize(actor_.num_params());
  g_q1_.resize(q1_.num_params());
  g_q2_.resize(q2_.num_params());
}

void SacTrainer::reseed(std::uint64_t seed) {
  noise_rng_ = Rng(derive_seed(seed, kNoiseStream));
  sample_rng_ = Rng(derive_seed(seed, kSampleStream));
}

void SacTrainer::fill_normal(Matrix& m) {
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    for (Eigen::Index r = 0; r < m.rows(); ++r) m(r, c) = noise_rng_.normal();
  }
}

std::vector<EpisodeRecord> SacTrainer::take_episodes() {
  std::vector<EpisodeRecord> out;
  out.swap(episodes_);
  return out;
}

void SacTrainer::iterate() {
  auto t0 = Clock::now();
  const int N = env_.num_envs();
  if (!started_) {
    env_.reset();
    obs_norm_.update(env_.obs());
    prev_obs_ = env_.obs();
    started_ = true;
  }
  if (steps_ < options_.learning_starts) {
    for (Eigen::Index c = 0; c < y_.cols(); ++c) {
      for (Eigen::Index r = 0; r < y_.rows(); ++r) y_(r, c) = noise_rng_.uniform(-1.0, 1.0);
    }
  } else {
    obs_norm_.normalize(prev_obs_, cur_norm_);
    actor_.forward(cur_norm_, ws_roll_);
    fill_normal(eps_roll_);
    squashed_sample(ws_roll_.output(), eps_roll_, sample_roll_);
    y_ = sample_roll_.y;
  }
  const Eigen::ArrayXd half = 0.5 * (env_.action_high() - env_.action_low()).array();
  env_act_ = ((y_.array() + 1.0).colwise() * half).colwise() + env_.action_low().array();
  env_.step(env_act_);
  steps_ += N;
  for (const auto& e : env_.finished()) episodes_.push_back(e);
  for (int n = 0; n < N; ++n) {
    const bool done = env_.dones()[n];
    buffer_.add(prev_obs_.col(n), y_.col(n), env_.rewards()[n],
                done ? env_.final_obs().col(n) : env_.obs().col(n), env_.terminated()[n]);
  }
  reward_norm_.update(env_.rewards(), env_.dones());
  obs_norm_.update(env_.obs());
  prev_obs_ = env_.obs();
  times_.rollout_seconds += seconds_since(t0);
  // After a resume the buffer starts empty: refill learning_starts transitions first.
  const int min_fill = std::min(options_.learning_starts, buffer_.capacity());
  if (steps_ > options_.learning_starts && buffer_.size() >= min_fill) {
    t0 = Clock::now();
    for (int g = 0; g < options_.gradient_steps; ++g) gradient_update();
    times_.update_seconds += seconds_since(t0);
  }
}

void SacTrainer::gradient_update() {
  const int B = options_.batch_size, A = env_.act_dim(), obs_dim = env_.obs_dim();
  const double inv_b = 1.0 / B;
  ensure_shape(b_obs_, obs_dim, B);
  ensure_shape(b_next_, obs_dim, B);
  ensure_shape(b_act_, A, B);
  ensure_shape(eps_, A, B);
  ensure_shape(eps_next_, A, B);
  ensure_shape(q_in_, obs_dim + A, B);
  ensure_shape(q_in_next_, obs_dim + A, B);
  if (b_rew_.size() != B) {
    b_rew_.resize(B);
    b_term_.resize(B);
    target_.resize(B);
  }
  for (int k = 0; k < B; ++k) {
    const auto i = static_cast<Eigen::Index>(sample_rng_.next() % static_cast<std::uint64_t>(buffer_.size()));
    b_obs_.col(k) = buffer_.obs.col(i);
    b_next_.col(k) = buffer_.next_obs.col(i);
    b_act_.col(k) = buffer_.actions.col(i);
    b_rew_[k] = reward_norm_.normalize(buffer_.rewards[i]);
    b_term_[k] = buffer_.terminated[i];
  }
  // Stored raw, normalized with the current statistics at sampling time (as SB3).
  obs_norm_.normalize(b_obs_, b_obs_);
  obs_norm_.normalize(b_next_, b_next_);

  // Independent passes (the actor at s and s', Q1 beside Q2, the actor's step beside the
  // Polyak update) run side by side on the environment pool; each writes only its own
  // buffers and every random number is drawn on this thread first, so the update does not
  // depend on the thread count.
  ThreadPool& pool = env_.pool();
  fill_normal(eps_);
  fill_normal(eps_next_);
  pool.both([&] { actor_.forward(b_obs_, ws_actor_); },
            [&] { actor_.forward(b_next_, ws_actor_next_); });
  squashed_sample(ws_actor_.output(), eps_, sample_);
  squashed_sample(ws_actor_next_.output(), eps_next_, sample_next_);

  // Entropy coefficient, from the current policy's log-probabilities.
  const double alpha = std::exp(log_alpha_[0]);
  if (options_.auto_entropy) {
    Vector g(1);
    g[0] = sac_log_alpha_gradient(sample_.log_prob, target_entropy_);
    adam_alpha_.step(log_alpha_, g, options_.learning_rate);
  }

  // Critic targets.
  q_in_next_.topRows(obs_dim) = b_next_;
  q_in_next_.bottomRows(A) = sample_next_.y;
  pool.both([&] { q1_target_.forward(q_in_next_, ws_q1t_); },
            [&] { q2_target_.forward(q_in_next_, ws_q2t_); });
  for (int k = 0; k < B; ++k) {
    target_[k] = sac_critic_target(b_rew_[k], b_term_[k] > 0.5, ws_q1t_.output()(0, k),
                                   ws_q2t_.output()(0, k), sample_next_.log_prob[k], alpha,
                                   options_.gamma);
  }

  // Critic step.
  q_in_.topRows(obs_dim) = b_obs_;
  q_in_.bottomRows(A) = b_act_;
  auto critic_step = [&](Network& q, NetworkWorkspace& ws, Vector& g, Adam& adam) {
    q.forward(q_in_, ws);
    const Matrix diff = ws.output() - target_.transpose();
    g.setZero();
    q.backward(diff * inv_b, ws, &g, nullptr);
    adam.step(q.params(), g, options_.learning_rate);
    return 0.5 * diff.squaredNorm() * inv_b;
  };
  double loss1 = 0.0, loss2 = 0.0;
  pool.both([&] { loss1 = critic_step(q1_, ws_q1_, g_q1_, adam_q1_); },
            [&] { loss2 = critic_step(q2_, ws_q2_, g_q2_, adam_q2_); });
  critic_loss_ = loss1 + loss2;

  // Actor step through min(Q1, Q2) at the reparameterized action.
  q_in_.bottomRows(A) = sample_.y;
  pool.both([&] { q1_.forward(q_in_, ws_q1_); }, [&] { q2_.forward(q_in_, ws_q2_); });
  ensure_shape(grad_out_, 1, B);
  Matrix grad_out2(1, B);
  actor_loss_ = 0.0;
  for (int k = 0; k < B; ++k) {
    const double a1 = ws_q1_.output()(0, k), a2 = ws_q2_.output()(0, k);
    const bool first = a1 <= a2;
    grad_out_(0, k) = first ? -inv_b : 0.0;
    grad_out2(0, k) = first ? 0.0 : -inv_b;
    actor_loss_ += (alpha * sample_.log_prob[k] - std::min(a1, a2)) * inv_b;
  }
  pool.both([&] { q1_.backward(grad_out_, ws_q1_, nullptr, &grad_x1_); },
            [&] { q2_.backward(grad_out2, ws_q2_, nullptr, &grad_x2_); });
  grad_y_ = grad_x1_.bottomRows(A) + grad_x2_.bottomRows(A);
  const Vector grad_logp = Vector::Constant(B, alpha * inv_b);
  Matrix grad_actor_out;
  squashed_backward(ws_actor_.output(), eps_, sample_, grad_y_, grad_logp, grad_actor_out);
  pool.both(
      [&] {
        g_actor_.setZero();
        actor_.backward(grad_actor_out, ws_actor_, &g_actor_, nullptr);
        adam_actor_.step(actor_.params(), g_actor_, options_.learning_rate);
      },
      [&] {
        // Polyak averaging of the targets.
        q1_target_.params() = (1.0 - options_.tau) * q1_target_.params() + options_.tau * std::as_const(q1_).params();
        q2_target_.params() = (1.0 - options_.tau) * q2_target_.params() + options_.tau * std::as_const(q2_).params();
      });
}

Policy SacTrainer::policy(const std::string& env_name) const {
  return Policy("sac", env_name, actor_, obs_norm_, env_.action_low(), env_.action_high(), true);
}

nlohmann::json SacTrainer::SaveState() const {
  return {{"algorithm", "sac"},
          {"steps", steps_},
          {"seed", seed_},
          {"options", options_.ToJson()},
          {"actor", vector_to_json(actor_.params())},
          {"q1", vector_to_json(q1_.params())},
          {"q2", vector_to_json(q2_.params())},
          {"q1_target", vector_to_json(q1_target_.params())},
          {"q2_target", vector_to_json(q2_target_.params())},
          {"log_alpha", log_alpha_[0]},
          {"adam_actor", adam_actor_.ToJson()},
          {"adam_q1", adam_q1_.ToJson()},
          {"adam_q2", adam_q2_.ToJson()},
          {"adam_alpha", adam_alpha_.ToJson()},
          {"obs_normalizer", obs_norm_.ToJson()},
          {"reward_normalizer", reward_norm_.ToJson()}};
}

void SacTrainer::LoadState(const nlohmann::json& j) {
  try {
    if (j.at("algorithm").get<std::string>() != "sac") throw InputError("checkpoint is not a SAC state");
    actor_.set_params(vector_from_json(j.at("actor"), "actor"));
    q1_.set_params(vector_from_json(j.at("q1"), "q1"));
    q2_.set_params(vector_from_json(j.at("q2"), "q2"));
    q1_target_.set_params(vector_from_json(j.at("q1_target"), "q1_target"));
    q2_target_.set_params(vector_from_json(j.at("q2_target"), "q2_target"));
    log_alpha_[0] = j.at("log_alpha").get<double>();
    adam_actor_.LoadJson(j.at("adam_actor"), "adam_actor");
    adam_q1_.LoadJson(j.at("adam_q1"), "adam_q1");
    adam_q2_.LoadJson(j.at("adam_q2"), "adam_q2");
    adam_alpha_.LoadJson(j.at("adam_alpha"), "adam_alpha");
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
