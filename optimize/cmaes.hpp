#pragma once
// Ask/tell CMA-ES after N. Hansen, "The CMA Evolution Strategy: A Tutorial" (arXiv:1604.00772,
// 2016/2023 revision; equation numbers below are the tutorial's), with the negative ("active")
// recombination weights, optional box bounds handled as the `cmaes` Python package does
// (resample an out-of-box candidate up to 100 times, then clip), and a state that round-trips
// through JSON exactly, so a checkpointed run continues bit for bit.
//
// Notation: n dimension, λ population, μ = ⌊λ/2⌋ parents, m mean, σ step size, C covariance
// with C = B diag(D)² Bᵀ, y = (x − m)/σ, x_{i:λ} the i-th best candidate.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace fizzy::optimize {

struct CmaesOptions {
  int population = 0;          // λ; 0 gives the default 4 + ⌊3 ln n⌋ (tutorial Table 1)
  double sigma0 = 0.5;         // initial step size σ⁽⁰⁾ (> 0)
  bool active = true;          // negative weights for the worst λ − μ (active CMA); false: w_i = 0 for i > μ
  int eigen_interval = 0;      // generations between eigendecompositions of C; 0: the tutorial's
                               // lazy schedule max(1, ⌊1/(10 n (c_1 + c_μ))⌋)
  std::vector<double> lower;   // box bounds (both empty: unbounded; else size n, lower < upper)
  std::vector<double> upper;
  int max_resamples = 100;     // out-of-box candidate redrawn up to this many times, then clipped
  std::uint64_t seed = 0;      // drives every random draw of the run

  // False (and the reason in *why) when a field is out of range; n is the problem dimension.
  bool IsValid(int n, std::string* why = nullptr) const;
};

// "" when a CMA-ES run of dimension n and population λ (0: the default) fits in memory
// (C, B and the eigen work matrix: 3 n x n doubles; samples: 2 λ x n), else the reason with
// the limit named. IsValid uses it; so do the option checks of the runs that own a CMA-ES
// (benchmarks, design search), so a huge --dim or --population is bad input (exit 2).
std::string cmaes_memory_shortfall(int n, int population);

// Strategy constants, derived once from n, λ and `active` (tutorial Table 1 and eq. (49)-(53)).
struct CmaesParameters {
  int n = 0;                     // dimension
  int lambda = 0;                // population size λ
  int mu = 0;                    // parents μ = ⌊λ/2⌋
  Eigen::VectorXd weights;       // w_1..w_λ: Σ_{i≤μ} w_i = 1; negative tail sums to −min(α⁻) (or 0)
  double mu_eff = 0.0;           // (Σ_{i≤μ} w'_i)² / Σ_{i≤μ} w'_i²
  double mu_eff_minus = 0.0;     // same over the negative weights
  double alpha_mu_minus = 0.0;   // 1 + c_1/c_μ
  double alpha_mueff_minus = 0.0;  // 1 + 2 μ⁻_eff / (μ_eff + 2)
  double alpha_posdef_minus = 0.0; // (1 − c_1 − c_μ) / (n c_μ)
  double c_m = 1.0;              // mean learning rate
  double c_sigma = 0.0;          // (μ_eff + 2) / (n + μ_eff + 5)
  double d_sigma = 0.0;          // 1 + 2 max(0, √((μ_eff − 1)/(n + 1)) − 1) + c_σ
  double c_c = 0.0;              // (4 + μ_eff/n) / (n + 4 + 2 μ_eff/n)
  double c_1 = 0.0;              // α_cov / ((n + 1.3)² + μ_eff), α_cov = 2
  double c_mu = 0.0;             // min(1 − c_1, α_cov (1/4 + μ_eff + 1/μ_eff − 2) / ((n + 2)² + α_cov μ_eff / 2))
  double chi_n = 0.0;            // E‖N(0, I)‖ ≈ √n (1 − 1/(4n) + 1/(21 n²))
  int eigen_interval = 1;        // generations between eigendecompositions
};

CmaesParameters cmaes_parameters(int n, int lambda, bool active, int eigen_interval = 0);

// Everything that changes during a run. Serialized field by field for checkpoints.
struct CmaesState {
  Eigen::VectorXd mean;     // m, distribution mean (n)
  double sigma = 0.0;       // σ, step size
  Eigen::MatrixXd C;        // covariance (n × n), symmetric positive definite
  Eigen::VectorXd p_sigma;  // conjugate evolution path p_σ (n)
  Eigen::VectorXd p_c;      // evolution path p_c (n)
  Eigen::MatrixXd B;        // eigenvectors of C at the last decomposition (n × n, columns)
  Eigen::VectorXd D;        // square roots of the eigenvalues of C at the last decomposition (n)
  int generation = 0;       // completed ask/tell cycles; also indexes the RNG sub-stream
  int eigen_generation = 0; // generation of the last decomposition
  long evaluations = 0;     // candidates told so far
  Eigen::VectorXd best_x;   // best candidate told so far (empty before the first tell)
  double best_f = 0.0;      // its value
};

class Cmaes {
 public:
  // Throws std::invalid_argument when the options are invalid for x0's dimension or x0 is
  // outside the bounds.
  Cmaes(const Eigen::VectorXd& x0, const CmaesOptions& options);

  // The λ candidates of the current generation, x_k = m + σ B D z_k with z_k ~ N(0, I)
  // (eq. (38)-(40)). Generation g draws from its own sub-stream derive_seed(seed, g), so the
  // result depends only on (seed, state) and calling ask() twice gives the same candidates.
  // With bounds, each candidate outside the box is redrawn up to max_resamples times and
  // then clipped to the box (the `cmaes` package's rule).
  std::vector<Eigen::VectorXd> ask() const;

  // Updates m, p_σ, σ, p_c and C from candidates xs (any order) and their values fs (to
  // minimize), eq. (41)-(47); one generation. Ties are broken by index, so it is deterministic.
  void tell(const std::vector<Eigen::VectorXd>& xs, const std::vector<double>& fs);

  const CmaesState& state() const { return state_; }
  const CmaesParameters& parameters() const { return params_; }
  const CmaesOptions& options() const { return options_; }
  int dimension() const { return params_.n; }

  // JSON with the options and the full state; doubles round-trip exactly (shortest
  // representation that parses back to the same bits).
  nlohmann::json to_json() const;
  // Throws std::invalid_argument for a malformed or inconsistent checkpoint.
  static Cmaes from_json(const nlohmann::json& j);

 private:
  Cmaes() = default;
  void decompose();
  bool in_bounds(const Eigen::VectorXd& x) const;

  CmaesOptions options_;
  CmaesParameters params_;
  CmaesState state_;
};

}  // namespace fizzy::optimize
