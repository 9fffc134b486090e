#pragma once
// Running mean/variance normalizers with stable-baselines3 VecNormalize semantics.
//
// RunningMeanStd merges a batch (Chan et al. parallel update): with the batch's mean μ_b,
// population variance σ²_b and size n_b,
//   δ = μ_b − μ, n' = n + n_b, μ' = μ + δ n_b / n',
//   σ'² = (σ² n + σ²_b n_b + δ² n n_b / n') / n'.
// The count starts at 1e-4 (mean 0, var 1), as SB3, so the first batch dominates.
// Observation: clip((x − μ) / sqrt(σ² + 1e-8), ±10). Reward: each env keeps a discounted
// return R ← γ R + r (reset at episode end); r / sqrt(Var[R] + 1e-8), clipped to ±10.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "common/error.hpp"

namespace fizzy::learning {

class RunningMeanStd {
 public:
  RunningMeanStd() = default;
  explicit RunningMeanStd(int dim)
      : mean_(Eigen::VectorXd::Zero(dim)), var_(Eigen::VectorXd::Ones(dim)) {}

  // batch: dim x n, one sample per column.
  void update(const Eigen::Ref<const Eigen::MatrixXd>& batch) {
    const double n_b = static_cast<double>(batch.cols());
    if (n_b == 0) return;
    const Eigen::VectorXd mean_b = batch.rowwise().mean();
    const Eigen::VectorXd var_b =
        (batch.colwise() - mean_b).array().square().rowwise().sum() / n_b;
    const Eigen::VectorXd delta = mean_b - mean_;
    const double total = count_ + n_b;
    mean_ += delta * (n_b / total);
    const Eigen::VectorXd m2 = var_ * count_ + var_b * n_b +
                               delta.cwiseAbs2() * (count_ * n_b / total);
    var_ = m2 / total;
    count_ = total;
  }

  int dim() const { return static_cast<int>(mean_.size()); }
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::VectorXd& var() const { return var_; }
  double count() const { return count_; }

  nlohmann::json ToJson() const {
    return {{"mean", std::vector<double>(mean_.data(), mean_.data() + mean_.size())},
            {"var", std::vector<double>(var_.data(), var_.data() + var_.size())},
            {"count", count_}};
  }
  static RunningMeanStd FromJson(const nlohmann::json& j, const std::string& where) {
    RunningMeanStd r;
    try {
      const auto m = j.at("mean").get<std::vector<double>>();
      const auto v = j.at("var").get<std::vector<double>>();
      if (m.size() != v.size()) throw InputError("'" + where + "': mean and var sizes differ");
      r.mean_ = Eigen::Map<const Eigen::VectorXd>(m.data(), static_cast<Eigen::Index>(m.size()));
      r.var_ = Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
      r.count_ = j.at("count").get<double>();
    } catch (const nlohmann::json::exception& e) {
      throw InputError("'" + where + "': " + e.what());
    }
    return r;
  }

 private:
  Eigen::VectorXd mean_, var_;
  double count_ = 1e-4;
};

struct NormalizerConstants {
  static constexpr double kEpsilon = 1e-8;
  static constexpr double kClip = 10.0;
};

// Observation normalizer; disabled means identity (still saved, so files say so).
struct ObsNormalizer {
  bool enabled = false;
  RunningMeanStd rms;

  ObsNormalizer() = default;
  ObsNormalizer(int dim, bool on) : enabled(on), rms(dim) {}

  void update(const Eigen::Ref<const Eigen::MatrixXd>& batch) {
    if (enabled) rms.update(batch);
  }
  // out = normalized x (same shape; x may be a batch).
  void normalize(const Eigen::Ref<const Eigen::MatrixXd>& x, Eigen::Ref<Eigen::MatrixXd> out) const {
    if (!enabled) {
      out = x;
      return;
    }
    const Eigen::ArrayXd inv_std = (rms.var().array() + NormalizerConstants::kEpsilon).rsqrt();
    out = ((x.colwise() - rms.mean()).array().colwise() * inv_std)
              .cwiseMax(-NormalizerConstants::kClip)
              .cwiseMin(NormalizerConstants::kClip)
              .matrix();
  }

  nlohmann::json ToJson() const {
    nlohmann::json j = rms.ToJson();
    j["enabled"] = enabled;
    j["epsilon"] = NormalizerConstants::kEpsilon;
    j["clip"] = NormalizerConstants::kClip;
    return j;
  }
  static ObsNormalizer FromJson(const nlohmann::json& j, const std::string& where) {
    ObsNormalizer n;
    n.rms = RunningMeanStd::FromJson(j, where);
    n.enabled = j.value("enabled", false);
    return n;
  }
};

class RewardNormalizer {
 public:
  RewardNormalizer() = default;
  RewardNormalizer(int num_envs, double gamma, bool on)
      : enabled_(on), gamma_(gamma), returns_(Eigen::VectorXd::Zero(num_envs)), rms_(1) {}

  // Updates the return statistics with this tick's rewards (one per env) and
  // resets the discounted return of envs whose episode ended.
  void update(const Eigen::VectorXd& rewards, const std::vector<char>& dones) {
    if (!enabled_) return;
    returns_ = returns_ * gamma_ + rewards;
    rms_.update(returns_.transpose());
    for (Eigen::Index i = 0; i < returns_.size(); ++i) {
      if (dones[i]) returns_[i] = 0.0;
    }
  }
  double normalize(double r) const {
    if (!enabled_) return r;
    const double s = r / std::sqrt(rms_.var()[0] + NormalizerConstants::kEpsilon);
    return std::clamp(s, -NormalizerConstants::kClip, NormalizerConstants::kClip);
  }
  bool enabled() const { return enabled_; }
  const RunningMeanStd& stats() const { return rms_; }

  nlohmann::json ToJson() const {
    nlohmann::json j = rms_.ToJson();
    j["enabled"] = enabled_;
    return j;
  }
  void LoadJson(const nlohmann::json& j, const std::string& where) {
    rms_ = RunningMeanStd::FromJson(j, where);
    returns_.setZero();  // episodes restart on resume
  }

 private:
  bool enabled_ = false;
  double gamma_ = 0.99;
  Eigen::VectorXd returns_;
  RunningMeanStd rms_;
};

}  // namespace fizzy::learning
