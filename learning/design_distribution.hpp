#pragma once
// The design distribution of the learner route of co-design (issue 12 §4; Schaff et al. 2019,
// "Jointly Learning to Construct and Control Agents using Deep Reinforcement Learning"):
// a diagonal Gaussian over the six design parameters in the Table III box normalized to
// [0, 1]⁶ (z = (θ − lower)/(upper − lower), optimize/design_search.hpp's normalize_design,
// as the CMA-ES search sees them; this class works in z only),
//
//   z = μ + σ ⊙ ε,  ε ~ N(0, I₆),  body = θ(clip(z, 0, 1)),
//
// moved toward designs with higher episode returns by the score-function (REINFORCE)
// gradient of J(μ, σ) = E_z[R(z)] in its natural-gradient form (separable NES, Schaul et al.
// 2011; Wierstra et al. 2014): for a batch of n episodes with standardized utilities A_i,
//
//   ∇_μ log p = (z − μ)/σ² = ε/σ,   ∇_{log σ} log p = ε² − 1,          (C1)
//   F⁻¹ (Fisher of (μ, log σ)) = diag(σ², 1/2),                       (C2)
//   μ     ← μ + η_μ σ ⊙ (1/n) Σ_i A_i ε_i,                            (C3)
//   log σ ← log σ + (η_σ/2) (1/n) Σ_i A_i (ε_i² − 1),                 (C4)
//
// then σ is clipped to [σ_min, σ_max] and μ to the box. The utilities are the returns' ranks
// (ties averaged), centred and scaled to unit variance: the score-function estimator with a
// mean baseline, made robust to the goal task's bimodal returns (the 200 arrival bonus) and
// invariant to the reward scale, so one step size works from the first to the last update.
// The natural gradient (C2) makes the step of μ proportional to σ: a narrow distribution
// takes small steps, a wide one large, with no learning-rate tuning per scale.
// The body of z is clip(z) while ε is taken unclipped: R(clip(μ + σε)) is a function of ε, so
// (C1) stays an unbiased score. Why this and not CMA-ES ask/tell: see docs/codesign.md.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/field_list.hpp"
#include "common/random.hpp"
#include "dynamics/design.hpp"

namespace fizzy::learning {

struct DesignDistributionOptions {
  double sigma0 = 0.1;       // initial σ, normalized units (the paper's CMA-ES σ⁽⁰⁾)
  double sigma_min = 0.02;   // floor: the policy keeps seeing a neighbourhood of the mode
  double sigma_max = 0.5;
  double mean_rate = 0.5;    // η_μ of (C3)
  double sigma_rate = 0.1;   // η_σ of (C4)
  int batch_episodes = 64;   // finished episodes per update

  bool IsValid(std::string* why = nullptr) const;
  // The JSON fields, once (common/field_list.hpp).
  static constexpr auto Fields() {
    using F = DesignDistributionOptions;
    using json_fields::field;
    return std::tuple{field("sigma0", &F::sigma0),       field("sigma_min", &F::sigma_min),
                      field("sigma_max", &F::sigma_max), field("mean_rate", &F::mean_rate),
                      field("sigma_rate", &F::sigma_rate), field("batch_episodes", &F::batch_episodes)};
  }
  nlohmann::json ToJson() const;
  static DesignDistributionOptions FromJson(const nlohmann::json& j);  // InputError naming the field
};

// One finished episode as the distribution sees it.
struct DesignSample {
  DesignParams eps{};   // ε of (C1), drawn when the episode's body was chosen
  double ret = 0.0;     // undiscounted episode return
};

// Centred ranks of `returns` (ties share their average rank), scaled to unit variance;
// all zero when every return is equal or there are fewer than two.
std::vector<double> rank_utilities(const std::vector<double>& returns);

class DesignDistribution {
 public:
  DesignDistribution() = default;
  // μ⁽⁰⁾ = mean0 (normalized, clipped to the box), σ⁽⁰⁾ = options.sigma0 in every coordinate.
  DesignDistribution(const DesignDistributionOptions& options, const DesignParams& mean0);

  // Draws ε and returns the box point clip(μ + σ ⊙ ε); ε through *eps.
  DesignParams sample(Rng& rng, DesignParams* eps) const;
  // (C3)-(C4) on `samples`, with both rates scaled by `rate_scale` (annealing). No change with
  // fewer than two samples.
  void update(const std::vector<DesignSample>& samples, double rate_scale = 1.0);

  const DesignParams& mean() const { return mean_; }
  const DesignParams& sigma() const { return sigma_; }
  DesignParams mode() const { return mean_; }  // μ lies in the box
  const DesignDistributionOptions& options() const { return options_; }
  long updates() const { return updates_; }

  nlohmann::json ToJson() const;  // options, μ, σ, update count (doubles round-trip exact)
  static DesignDistribution FromJson(const nlohmann::json& j);  // InputError on a bad field

 private:
  DesignDistributionOptions options_;
  DesignParams mean_{}, sigma_{};
  long updates_ = 0;
};

}  // namespace fizzy::learning
