#pragma once
// Adam (Kingma & Ba 2015, as torch.optim.Adam) on flat parameter vectors, and global-norm
// gradient clipping over several vectors (torch.nn.utils.clip_grad_norm_).
//
//   m ← β1 m + (1 − β1) g,  v ← β2 v + (1 − β2) g²,
//   θ ← θ − lr · (m / (1 − β1ᵗ)) / (sqrt(v / (1 − β2ᵗ)) + ε)
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "common/error.hpp"

namespace fizzy::learning {

struct AdamOptions {
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-8;
};

class Adam {
 public:
  Adam() = default;
  Adam(Eigen::Index size, const AdamOptions& options)
      : options_(options), m_(Eigen::VectorXd::Zero(size)), v_(Eigen::VectorXd::Zero(size)) {}

  void step(Eigen::VectorXd& params, const Eigen::VectorXd& grad, double lr) {
    ++t_;
    const double c1 = 1.0 - std::pow(options_.beta1, static_cast<double>(t_));
    const double c2 = 1.0 - std::pow(options_.beta2, static_cast<double>(t_));
    m_ = options_.beta1 * m_ + (1.0 - options_.beta1) * grad;
    v_ = options_.beta2 * v_ + (1.0 - options_.beta2) * grad.cwiseAbs2();
    const double step = lr / c1;
    const double sqrt_c2 = std::sqrt(c2);
    params.array() -= step * m_.array() / (v_.array().sqrt() / sqrt_c2 + options_.epsilon);
  }

  std::int64_t steps() const { return t_; }

  nlohmann::json ToJson() const {
    return {{"t", t_},
            {"m", std::vector<double>(m_.data(), m_.data() + m_.size())},
            {"v", std::vector<double>(v_.data(), v_.data() + v_.size())}};
  }
  void LoadJson(const nlohmann::json& j, const std::string& where) {
    const auto m = j.at("m").get<std::vector<double>>();
    const auto v = j.at("v").get<std::vector<double>>();
    if (static_cast<Eigen::Index>(m.size()) != m_.size() ||
        static_cast<Eigen::Index>(v.size()) != v_.size()) {
      throw InputError("'" + where + "': optimizer state has the wrong size");
    }
    m_ = Eigen::Map<const Eigen::VectorXd>(m.data(), m_.size());
    v_ = Eigen::Map<const Eigen::VectorXd>(v.data(), v_.size());
    t_ = j.at("t").get<std::int64_t>();
  }

 private:
  AdamOptions options_;
  Eigen::VectorXd m_, v_;
  std::int64_t t_ = 0;
};

// Scales all gradients by min(1, max_norm / ‖(g_1, ..., g_k)‖). Returns the norm before.
inline double clip_grad_norm(std::initializer_list<Eigen::VectorXd*> grads, double max_norm) {
  double sq = 0.0;
  for (const auto* g : grads) sq += g->squaredNorm();
  const double norm = std::sqrt(sq);
  // torch adds 1e-6 to the norm so that a zero gradient stays finite.
  const double scale = max_norm / (norm + 1e-6);
  if (scale < 1.0) {
    for (auto* g : grads) *g *= scale;
  }
  return norm;
}

}  // namespace fizzy::learning
