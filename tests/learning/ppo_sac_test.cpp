#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "common/random.hpp"
#include "learning/ppo.hpp"
#include "learning/sac.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;
using namespace fizzy::learning;

TEST_CASE("GAE on a hand-computed trajectory with a truncation", "[learning][ppo]") {
  // γ = 0.9, λ = 0.8. Step 1 ends by truncation: its reward 0.5 already carries the
  // bootstrap γ V(s_final) = 0.9 * 5; the episode boundary stops the recursion.
  Matrix rewards(3, 1), values(3, 1), dones(3, 1), adv, ret;
  rewards << 1.0, 0.5 + 0.9 * 5.0, 2.0;
  values << 1.0, 2.0, 3.0;
  dones << 0.0, 1.0, 0.0;
  Vector last(1);
  last << 4.0;
  compute_gae(rewards, values, dones, last, 0.9, 0.8, adv, ret);
  // δ2 = 2 + 0.9*4 − 3 = 2.6; δ1 = 5 − 2 = 3 (no bootstrap past the end);
  // δ0 = 1 + 0.9*2 − 1 = 1.8, A0 = 1.8 + 0.9*0.8*3 = 3.96.
  CHECK(adv(2, 0) == Approx(2.6).margin(test::kAlgebraAbs));
  CHECK(adv(1, 0) == Approx(3.0).margin(test::kAlgebraAbs));
  CHECK(adv(0, 0) == Approx(3.96).margin(test::kAlgebraAbs));
  CHECK(ret(0, 0) == Approx(4.96).margin(test::kAlgebraAbs));
  CHECK(ret(2, 0) == Approx(5.6).margin(test::kAlgebraAbs));
}

TEST_CASE("PPO loss on a hand-computed minibatch", "[learning][ppo]") {
  // σ = 1, μ = 0. Sample 0 has ratio 1.5 (clipped at 1.2 for A = +1), sample 1 ratio 0.9.
  Matrix actions(1, 2), mean = Matrix::Zero(1, 2);
  actions << 0.1, -0.2;
  const Vector log_std = Vector::Zero(1);
  const Vector logp = gaussian_log_prob(actions, mean, log_std);
  CHECK(logp[0] == Approx(-0.5 * 0.01 - 0.5 * std::log(2 * std::numbers::pi)));
  Vector old(2), adv(2), returns(2), values(2);
  old << logp[0] - std::log(1.5), logp[1] - std::log(0.9);
  adv << 1.0, -1.0;
  returns << 1.0, 2.0;
  values << 0.5, 2.5;
  PpoOptions o;
  o.normalize_advantage = false;
  const PpoLoss l = ppo_loss(actions, mean, log_std, old, adv, returns, values, o);
  CHECK(l.policy_loss == Approx(-0.15).margin(test::kAlgebraAbs));  // −mean(1.2, −0.9)
  CHECK(l.value_loss == Approx(0.25).margin(test::kAlgebraAbs));
  CHECK(l.total == Approx(-0.15 + 0.5 * 0.25).margin(test::kAlgebraAbs));
  CHECK(l.clip_fraction == Approx(0.5));
  CHECK(l.entropy_loss == Approx(-(0.5 + 0.5 * std::log(2 * std::numbers::pi))));
  // Only sample 1 carries gradient: dL/dlogp = −A r / M = 0.45.
  CHECK(l.grad_mean(0, 0) == 0.0);
  CHECK(l.grad_mean(0, 1) == Approx(0.45 * -0.2).margin(test::kAlgebraAbs));
  CHECK(l.grad_log_std[0] == Approx(0.45 * (0.04 - 1.0)).margin(test::kAlgebraAbs));
  CHECK(l.grad_value[0] == Approx(-0.25).margin(test::kAlgebraAbs));
  CHECK(l.grad_value[1] == Approx(0.25).margin(test::kAlgebraAbs));
}

TEST_CASE("PPO loss gradients match finite differences", "[learning][ppo]") {
  Rng rng(11);
  const int A = 2, M = 6;
  Matrix actions(A, M), mean(A, M);
  Vector log_std(A), old(M), adv(M), ret(M), val(M);
  for (int i = 0; i < M; ++i) {
    for (int j = 0; j < A; ++j) {
      mean(j, i) = rng.normal(0.0, 0.5);
      actions(j, i) = mean(j, i) + rng.normal(0.0, 0.7);
    }
    adv[i] = rng.normal();
    ret[i] = rng.normal();
    val[i] = rng.normal();
  }
  log_std << -0.3, 0.2;
  // Old log-probs near the new ones so that some ratios sit inside the clip range.
  old = gaussian_log_prob(actions, mean, log_std);
  for (int i = 0; i < M; ++i) old[i] += rng.uniform(-0.15, 0.15);
  PpoOptions o;
  o.ent_coef = 0.01;
  const PpoLoss l = ppo_loss(actions, mean, log_std, old, adv, ret, val, o);
  const double h = test::kNetworkFiniteDiffStep;
  auto total = [&](const Matrix& m, const Vector& s, const Vector& v) {
    return ppo_loss(actions, m, s, old, adv, ret, v, o).total;
  };
  for (int i = 0; i < M; ++i) {
    for (int j = 0; j < A; ++j) {
      Matrix p = mean, q = mean;
      p(j, i) += h;
      q(j, i) -= h;
      CHECK(l.grad_mean(j, i) == Approx((total(p, log_std, val) - total(q, log_std, val)) / (2 * h))
                                     .epsilon(test::kNetworkFiniteDiffRel).margin(test::kNetworkFiniteDiffRel));
    }
    Vector vp = val, vq = val;
    vp[i] += h;
    vq[i] -= h;
    CHECK(l.grad_value[i] == Approx((total(mean, log_std, vp) - total(mean, log_std, vq)) / (2 * h))
                                 .epsilon(test::kNetworkFiniteDiffRel).margin(test::kNetworkFiniteDiffRel));
  }
  for (int j = 0; j < A; ++j) {
    Vector p = log_std, q = log_std;
    p[j] += h;
    q[j] -= h;
    CHECK(l.grad_log_std[j] == Approx((total(mean, p, val) - total(mean, q, val)) / (2 * h))
                                   .epsilon(test::kNetworkFiniteDiffRel).margin(test::kNetworkFiniteDiffRel));
  }
}

TEST_CASE("Squashed-Gaussian log-probability with the tanh correction", "[learning][sac]") {
  Matrix out(2, 3), eps(1, 3);
  out << 0.3, -1.0, 25.0,   // μ
      -0.5, 0.4, -1.0;      // s
  eps << 0.7, -1.2, 0.0;
  SquashedSample s;
  squashed_sample(out, eps, s);
  for (int i = 0; i < 2; ++i) {
    // Direct change of variables: log N(u; μ, σ) − log(1 − tanh² u).
    const double sigma = std::exp(out(1, i)), u = out(0, i) + sigma * eps(0, i);
    const double z = (u - out(0, i)) / sigma;
    const double direct = -0.5 * z * z - std::log(sigma) - 0.5 * std::log(2 * std::numbers::pi) -
                          std::log(1.0 - std::tanh(u) * std::tanh(u));
    CHECK(s.log_prob[i] == Approx(direct).epsilon(1e-12));
    CHECK(s.y(0, i) == Approx(std::tanh(u)));
  }
  // Far in the tail tanh² u rounds to 1; the stable form stays finite (≈ 2u − 2 log 2).
  CHECK(std::isfinite(s.log_prob[2]));
  CHECK(s.log_prob[2] == Approx(1.0 - 0.5 * std::log(2 * std::numbers::pi) + 2 * 25.0 - 2 * std::log(2.0)));
}

TEST_CASE("Squashed-Gaussian backward matches finite differences", "[learning][sac]") {
  Rng rng(5);
  const int A = 2, B = 3;
  Matrix out(2 * A, B), eps(A, B), w(A, B);
  Vector c(B);
  for (int i = 0; i < B; ++i) {
    for (int j = 0; j < A; ++j) {
      out(j, i) = rng.normal();
      out(A + j, i) = rng.uniform(-1.5, 0.5);
      eps(j, i) = rng.normal();
      w(j, i) = rng.normal();
    }
    c[i] = rng.normal();
  }
  out(A + 1, 2) = 3.0;  // beyond the clamp at 2: no gradient through s
  // L = Σ w ⊙ y + Σ c ⊙ log π.
  auto L = [&](const Matrix& o) {
    SquashedSample s;
    squashed_sample(o, eps, s);
    return (w.array() * s.y.array()).sum() + c.dot(s.log_prob);
  };
  SquashedSample s;
  squashed_sample(out, eps, s);
  Matrix grad;
  squashed_backward(out, eps, s, w, c, grad);
  CHECK(grad(A + 1, 2) == 0.0);
  const double h = test::kNetworkFiniteDiffStep;
  for (int i = 0; i < B; ++i) {
    for (int r = 0; r < 2 * A; ++r) {
      Matrix p = out, q = out;
      p(r, i) += h;
      q(r, i) -= h;
      INFO("row " << r << " col " << i);
      CHECK(grad(r, i) == Approx((L(p) - L(q)) / (2 * h)).epsilon(test::kNetworkFiniteDiffRel).margin(test::kNetworkFiniteDiffRel));
    }
  }
}

TEST_CASE("SAC critic target and entropy-coefficient gradient by hand", "[learning][sac]") {
  // 1 + 0.9 (min(2, 3) − 0.2 (−0.5)) = 2.89; terminated: no bootstrap.
  CHECK(sac_critic_target(1.0, false, 2.0, 3.0, -0.5, 0.2, 0.9) == Approx(2.89).margin(test::kAlgebraAbs));
  CHECK(sac_critic_target(1.0, false, 3.0, 2.0, -0.5, 0.2, 0.9) == Approx(2.89).margin(test::kAlgebraAbs));
  CHECK(sac_critic_target(1.0, true, 2.0, 3.0, -0.5, 0.2, 0.9) == 1.0);
  Vector logp(2);
  logp << -1.0, 0.5;
  // −mean(−1 − 1, 0.5 − 1) = 1.25: α grows while the entropy is below the target.
  CHECK(sac_log_alpha_gradient(logp, -1.0) == Approx(1.25).margin(test::kAlgebraAbs));
}

TEST_CASE("Options validity and JSON overrides", "[learning][options]") {
  PpoOptions p;
  CHECK(p.IsValid());
  CHECK(p.gamma == 0.995);
  CHECK(p.n_steps == 256);
  CHECK(p.n_epochs == 3);
  CHECK(p.network.kind == "two_branch");
  p.clip_range = 0.0;
  std::string why;
  CHECK_FALSE(p.IsValid(&why));
  CHECK(why.find("clip_range") != std::string::npos);
  const PpoOptions q = PpoOptions::FromJson({{"n_epochs", 7}}, PpoOptions{});
  CHECK(q.n_epochs == 7);
  CHECK(PpoOptions::FromJson(q.ToJson(), PpoOptions{}).ToJson() == q.ToJson());
  CHECK_THROWS_AS(PpoOptions::FromJson({{"n_epoch", 7}}, PpoOptions{}), InputError);
  SacOptions s;
  CHECK(s.IsValid());
  CHECK((s.gradient_steps == 2 && s.batch_size == 256 && s.buffer_size == 1000000 && s.tau == 0.005));
  CHECK(SacOptions::FromJson(s.ToJson(), SacOptions{}).ToJson() == s.ToJson());
  CHECK_THROWS_AS(SacOptions::FromJson({{"tau", 2.0}}, SacOptions{}), InputError);
}

TEST_CASE("Options as checkpoints of earlier sessions wrote them still load; unknown keys refused",
          "[learning][options]") {
  // The "options" of a fizzy-checkpoint v1 trainer record as PpoOptions/SacOptions::ToJson
  // wrote them before the field lists (every key, target_entropy null when not set).
  const auto ppo = nlohmann::json::parse(R"({"adam_epsilon": 1e-05, "batch_size": 64, "clip_range": 0.2,
      "ent_coef": 0.0, "gae_lambda": 0.95, "gamma": 0.9, "learning_rate": 0.0003, "log_std_init": 0.0,
      "lr_schedule": "linear", "max_grad_norm": 0.5, "n_epochs": 10, "n_steps": 1024,
      "network": {"activation": "tanh", "goal_dim": 2, "hidden": [64, 64], "kind": "mlp", "precision": "float64"},
      "normalize_advantage": true, "normalize_obs": true, "normalize_reward": true, "vf_coef": 0.5})");
  const PpoOptions p = PpoOptions::FromJson(ppo, PpoOptions{});
  CHECK((p.n_steps == 1024 && p.batch_size == 64 && p.gamma == 0.9 && p.lr_schedule == "linear"));
  CHECK(p.network.hidden == std::vector<int>{64, 64});
  CHECK(p.ToJson() == ppo);
  const auto sac = nlohmann::json::parse(R"({"auto_entropy": true, "batch_size": 256, "buffer_size": 1000000,
      "gamma": 0.99, "gradient_steps": 1, "init_entropy_coef": 1.0, "learning_rate": 0.001,
      "learning_starts": 100, "network": {"activation": "relu", "goal_dim": 2, "hidden": [64, 64],
      "kind": "mlp", "precision": "float64"}, "normalize_obs": false, "normalize_reward": false,
      "target_entropy": null, "tau": 0.005})");
  const SacOptions s = SacOptions::FromJson(sac, SacOptions{});
  CHECK(std::isnan(s.target_entropy));
  CHECK((s.gradient_steps == 1 && s.learning_rate == 0.001 && !s.normalize_obs));
  CHECK(s.ToJson() == sac);
  auto refused = [](auto read, const nlohmann::json& j) {
    try {
      read(j);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  auto read_ppo = [](const nlohmann::json& j) { return PpoOptions::FromJson(j, PpoOptions{}); };
  auto read_sac = [](const nlohmann::json& j) { return SacOptions::FromJson(j, SacOptions{}); };
  CHECK(refused(read_ppo, {{"n_step", 7}}) ==
        "unknown field 'ppo.n_step' (allowed: n_steps, batch_size, n_epochs, learning_rate, lr_schedule, "
        "gamma, gae_lambda, clip_range, ent_coef, vf_coef, max_grad_norm, log_std_init, adam_epsilon, "
        "normalize_advantage, normalize_obs, normalize_reward, network)");
  CHECK(refused(read_sac, {{"network", {{"width", 3}}}}).rfind("unknown field 'sac.network.width'", 0) == 0);
  CHECK(refused(read_sac, {{"tau", 2.0}}) == "sac options: tau must be in (0, 1]");
  CHECK(refused(read_ppo, {{"lr_schedule", 1}}) == "'ppo.lr_schedule' must be a string");
}
