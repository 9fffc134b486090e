#include "optimize/cmaes.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "common/checks.hpp"
#include "common/random.hpp"

namespace fizzy::optimize {

namespace {

// Smallest eigenvalue kept when C loses definiteness by round-off: C is renormalized to
// well above this by σ adaptation long before a real run gets near it.
constexpr double kMinEigenvalue = 1e-300;
constexpr int kCheckpointVersion = 1;

}  // namespace

std::string cmaes_memory_shortfall(int n, int population) {
  const double nn = static_cast<double>(n);
  const double lambda = population > 0 ? population : 4 + std::floor(3.0 * std::log(nn));
  return memory_shortfall("CMA-ES with dimension " + std::to_string(n) + " and population " +
                              std::to_string(static_cast<long>(lambda)),
                          8.0 * (3.0 * nn * nn + 2.0 * lambda * nn));
}

bool CmaesOptions::IsValid(int n, std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (n < 1) return fail("dimension must be >= 1");
  if (population != 0 && population < 2) return fail("population must be >= 2 (or 0 for the default)");
  if (const std::string m = cmaes_memory_shortfall(n, population); !m.empty()) return fail(m);
  if (!(sigma0 > 0.0) || !std::isfinite(sigma0)) return fail("sigma0 must be a positive finite number");
  if (eigen_interval < 0) return fail("eigen_interval must be >= 0");
  if (max_resamples < 0) return fail("max_resamples must be >= 0");
  if (lower.empty() != upper.empty()) return fail("give both lower and upper bounds or neither");
  if (!lower.empty()) {
    if (static_cast<int>(lower.size()) != n || static_cast<int>(upper.size()) != n) {
      return fail("bounds must have " + std::to_string(n) + " entries");
    }
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(lower[i]) || !std::isfinite(upper[i]) || !(lower[i] < upper[i])) {
        return fail("bound " + std::to_string(i) + " must be finite with lower < upper");
      }
    }
  }
  return true;
}

// Tutorial Table 1 (default parameters) with the active weights of eq. (53):
//   w'_i = ln((λ + 1)/2) − ln i,  i = 1..λ
//   w_i = w'_i / Σ_{j≤μ} w'_j                                  for w'_i ≥ 0
//   w_i = min(α⁻_μ, α⁻_μeff, α⁻_posdef) w'_i / Σ_{j>μ} |w'_j|    for w'_i < 0
CmaesParameters cmaes_parameters(int n, int lambda, bool active, int eigen_interval) {
  CmaesParameters p;
  p.n = n;
  p.lambda = lambda;
  p.mu = lambda / 2;
  Eigen::VectorXd wp(lambda);
  for (int i = 0; i < lambda; ++i) wp[i] = std::log((lambda + 1) / 2.0) - std::log(i + 1.0);
  const Eigen::VectorXd pos = wp.head(p.mu);
  const Eigen::VectorXd neg = wp.tail(lambda - p.mu);
  p.mu_eff = pos.sum() * pos.sum() / pos.squaredNorm();
  p.mu_eff_minus = neg.size() > 0 && neg.squaredNorm() > 0.0
                       ? neg.sum() * neg.sum() / neg.squaredNorm()
                       : 0.0;
  const double dn = n;
  const double alpha_cov = 2.0;
  p.c_sigma = (p.mu_eff + 2.0) / (dn + p.mu_eff + 5.0);
  p.d_sigma = 1.0 + 2.0 * std::max(0.0, std::sqrt((p.mu_eff - 1.0) / (dn + 1.0)) - 1.0) + p.c_sigma;
  p.c_c = (4.0 + p.mu_eff / dn) / (dn + 4.0 + 2.0 * p.mu_eff / dn);
  p.c_1 = alpha_cov / ((dn + 1.3) * (dn + 1.3) + p.mu_eff);
  p.c_mu = std::min(1.0 - p.c_1, alpha_cov * (0.25 + p.mu_eff + 1.0 / p.mu_eff - 2.0) /
                                     ((dn + 2.0) * (dn + 2.0) + alpha_cov * p.mu_eff / 2.0));
  p.alpha_mu_minus = 1.0 + p.c_1 / p.c_mu;
  p.alpha_mueff_minus = 1.0 + 2.0 * p.mu_eff_minus / (p.mu_eff + 2.0);
  p.alpha_posdef_minus = (1.0 - p.c_1 - p.c_mu) / (dn * p.c_mu);
  const double neg_scale =
      std::min({p.alpha_mu_minus, p.alpha_mueff_minus, p.alpha_posdef_minus});
  p.weights.resize(lambda);
  const double pos_sum = pos.sum();
  const double neg_abs_sum = -neg.sum();
  for (int i = 0; i < lambda; ++i) {
    if (i < p.mu) {
      p.weights[i] = wp[i] / pos_sum;
    } else if (active && wp[i] < 0.0 && neg_abs_sum > 0.0) {
      p.weights[i] = neg_scale * wp[i] / neg_abs_sum;
    } else {
      p.weights[i] = 0.0;  // positive-only CMA, or w'_i = 0 for the middle rank of odd λ
    }
  }
  p.c_m = 1.0;
  p.chi_n = std::sqrt(dn) * (1.0 - 1.0 / (4.0 * dn) + 1.0 / (21.0 * dn * dn));
  p.eigen_interval =
      eigen_interval > 0
          ? eigen_interval
          : std::max(1, static_cast<int>(std::floor(1.0 / (10.0 * dn * (p.c_1 + p.c_mu)))));
  return p;
}

Cmaes::Cmaes(const Eigen::VectorXd& x0, const CmaesOptions& options) : options_(options) {
  const int n = static_cast<int>(x0.size());
  std::string why;
  if (!options.IsValid(n, &why)) throw std::invalid_argument("CMA-ES options: " + why);
  if (!x0.allFinite()) throw std::invalid_argument("CMA-ES x0 must be finite");
  const int lambda =
      options.population > 0 ? options.population
                             : 4 + static_cast<int>(std::floor(3.0 * std::log(static_cast<double>(n))));
  params_ = cmaes_parameters(n, lambda, options.active, options.eigen_interval);
  if (!in_bounds(x0)) throw std::invalid_argument("CMA-ES x0 lies outside the bounds");
  state_.mean = x0;
  state_.sigma = options.sigma0;
  state_.C = Eigen::MatrixXd::Identity(n, n);
  state_.p_sigma = Eigen::VectorXd::Zero(n);
  state_.p_c = Eigen::VectorXd::Zero(n);
  state_.B = Eigen::MatrixXd::Identity(n, n);
  state_.D = Eigen::VectorXd::Ones(n);
}

bool Cmaes::in_bounds(const Eigen::VectorXd& x) const {
  if (options_.lower.empty()) return true;
  for (int i = 0; i < x.size(); ++i) {
    if (x[i] < options_.lower[i] || x[i] > options_.upper[i]) return false;
  }
  return true;
}

std::vector<Eigen::VectorXd> Cmaes::ask() const {
  const int n = params_.n;
  Rng rng(derive_seed(options_.seed, static_cast<std::uint64_t>(state_.generation)));
  const Eigen::MatrixXd BD = state_.B * state_.D.asDiagonal();
  auto sample = [&] {
    Eigen::VectorXd z(n);
    for (int i = 0; i < n; ++i) z[i] = rng.normal();
    return Eigen::VectorXd(state_.mean + state_.sigma * (BD * z));
  };
  std::vector<Eigen::VectorXd> xs;
  xs.reserve(params_.lambda);
  for (int k = 0; k < params_.lambda; ++k) {
    Eigen::VectorXd x = sample();
    for (int t = 0; t < options_.max_resamples && !in_bounds(x); ++t) x = sample();
    if (!in_bounds(x)) {
      for (int i = 0; i < n; ++i) x[i] = std::clamp(x[i], options_.lower[i], options_.upper[i]);
    }
    xs.push_back(std::move(x));
  }
  return xs;
}

void Cmaes::tell(const std::vector<Eigen::VectorXd>& xs, const std::vector<double>& fs) {
  const CmaesParameters& p = params_;
  CmaesState& s = state_;
  const int n = p.n;
  if (static_cast<int>(xs.size()) != p.lambda || fs.size() != xs.size()) {
    throw std::invalid_argument("CMA-ES tell: expected " + std::to_string(p.lambda) +
                                " candidates and values");
  }
  for (std::size_t k = 0; k < xs.size(); ++k) {
    if (xs[k].size() != n) throw std::invalid_argument("CMA-ES tell: candidate of wrong dimension");
    if (std::isnan(fs[k])) throw std::invalid_argument("CMA-ES tell: objective value is NaN");
  }
  std::vector<int> order(p.lambda);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int i, int j) { return fs[i] < fs[j]; });

  if (s.best_x.size() == 0 || fs[order[0]] < s.best_f) {
    s.best_x = xs[order[0]];
    s.best_f = fs[order[0]];
  }
  s.evaluations += p.lambda;

  // y_{i:λ} = (x_{i:λ} − m) / σ, columns in rank order.
  Eigen::MatrixXd Y(n, p.lambda);
  for (int i = 0; i < p.lambda; ++i) Y.col(i) = (xs[order[i]] - s.mean) / s.sigma;

  // eq. (41): y_w = Σ_{i≤μ} w_i y_{i:λ};  m ← m + c_m σ y_w
  const Eigen::VectorXd y_w = Y.leftCols(p.mu) * p.weights.head(p.mu);
  s.mean += p.c_m * s.sigma * y_w;

  // eq. (43): p_σ ← (1 − c_σ) p_σ + √(c_σ (2 − c_σ) μ_eff) C^{-1/2} y_w,  C^{-1/2} = B D⁻¹ Bᵀ
  const Eigen::MatrixXd C_inv_sqrt =
      s.B * s.D.cwiseInverse().asDiagonal() * s.B.transpose();
  s.p_sigma = (1.0 - p.c_sigma) * s.p_sigma +
              std::sqrt(p.c_sigma * (2.0 - p.c_sigma) * p.mu_eff) * (C_inv_sqrt * y_w);
  const double norm_p_sigma = s.p_sigma.norm();

  // h_σ = 1 if ‖p_σ‖ / √(1 − (1 − c_σ)^{2(g+1)}) < (1.4 + 2/(n + 1)) E‖N(0, I)‖, else 0
  const double g1 = s.generation + 1.0;
  const bool h_sigma = norm_p_sigma / std::sqrt(1.0 - std::pow(1.0 - p.c_sigma, 2.0 * g1)) <
                       (1.4 + 2.0 / (n + 1.0)) * p.chi_n;

  // eq. (45): p_c ← (1 − c_c) p_c + h_σ √(c_c (2 − c_c) μ_eff) y_w
  s.p_c = (1.0 - p.c_c) * s.p_c;
  if (h_sigma) s.p_c += std::sqrt(p.c_c * (2.0 - p.c_c) * p.mu_eff) * y_w;

  // eq. (46): w°_i = w_i for w_i ≥ 0, else w_i · n / ‖C^{-1/2} y_{i:λ}‖²
  Eigen::VectorXd w_circ = p.weights;
  for (int i = 0; i < p.lambda; ++i) {
    if (w_circ[i] < 0.0) {
      const double norm2 = (C_inv_sqrt * Y.col(i)).squaredNorm();
      w_circ[i] *= norm2 > 0.0 ? n / norm2 : 0.0;
    }
  }

  // eq. (47): C ← (1 + c_1 δ(h_σ) − c_1 − c_μ Σ w_j) C + c_1 p_c p_cᵀ + c_μ Σ w°_i y_{i:λ} y_{i:λ}ᵀ
  //           δ(h_σ) = (1 − h_σ) c_c (2 − c_c)
  const double delta_h = h_sigma ? 0.0 : p.c_c * (2.0 - p.c_c);
  const double decay = 1.0 + p.c_1 * delta_h - p.c_1 - p.c_mu * p.weights.sum();
  s.C = decay * s.C + p.c_1 * (s.p_c * s.p_c.transpose()) +
        p.c_mu * (Y * w_circ.asDiagonal() * Y.transpose());
  s.C = 0.5 * (s.C + s.C.transpose()).eval();  // keep exact symmetry against round-off

  // eq. (44): σ ← σ exp((c_σ / d_σ) (‖p_σ‖ / E‖N(0, I)‖ − 1))
  s.sigma *= std::exp((p.c_sigma / p.d_sigma) * (norm_p_sigma / p.chi_n - 1.0));

  ++s.generation;
  if (s.generation - s.eigen_generation >= p.eigen_interval) decompose();
}

void Cmaes::decompose() {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(state_.C);
  if (es.info() != Eigen::Success) throw std::runtime_error("CMA-ES: eigendecomposition of C failed");
  state_.B = es.eigenvectors();
  state_.D = es.eigenvalues().cwiseMax(kMinEigenvalue).cwiseSqrt();
  state_.eigen_generation = state_.generation;
}

namespace {

nlohmann::json vec_json(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}
nlohmann::json mat_json(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < m.rows(); ++i) {
    const Eigen::VectorXd r = m.row(i).transpose();
    rows.push_back(vec_json(r));
  }
  return rows;
}
Eigen::VectorXd json_vec(const nlohmann::json& j, int n, const char* name) {
  if (!j.is_array() || static_cast<int>(j.size()) != n) {
    throw std::invalid_argument(std::string("CMA-ES checkpoint: '") + name + "' must have " +
                                std::to_string(n) + " numbers");
  }
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) {
    if (!j[i].is_number()) throw std::invalid_argument(std::string("CMA-ES checkpoint: '") + name + "' must be numeric");
    v[i] = j[i].get<double>();
  }
  return v;
}
Eigen::MatrixXd json_mat(const nlohmann::json& j, int n, const char* name) {
  if (!j.is_array() || static_cast<int>(j.size()) != n) {
    throw std::invalid_argument(std::string("CMA-ES checkpoint: '") + name + "' must be " +
                                std::to_string(n) + " x " + std::to_string(n));
  }
  Eigen::MatrixXd m(n, n);
  for (int i = 0; i < n; ++i) m.row(i) = json_vec(j[i], n, name).transpose();
  return m;
}

}  // namespace

nlohmann::json Cmaes::to_json() const {
  const CmaesState& s = state_;
  nlohmann::json j;
  j["version"] = kCheckpointVersion;
  j["options"] = {{"population", params_.lambda},
                  {"sigma0", options_.sigma0},
                  {"active", options_.active},
                  {"eigen_interval", options_.eigen_interval},
                  {"lower", options_.lower},
                  {"upper", options_.upper},
                  {"max_resamples", options_.max_resamples},
                  {"seed", options_.seed}};
  // The sampling RNG of generation g is derive_seed(seed, g): its whole state is the pair.
  j["rng"] = {{"seed", options_.seed}, {"stream", s.generation}};
  j["state"] = {{"mean", vec_json(s.mean)},
                {"sigma", s.sigma},
                {"C", mat_json(s.C)},
                {"p_sigma", vec_json(s.p_sigma)},
                {"p_c", vec_json(s.p_c)},
                {"B", mat_json(s.B)},
                {"D", vec_json(s.D)},
                {"generation", s.generation},
                {"eigen_generation", s.eigen_generation},
                {"evaluations", s.evaluations},
                {"best_x", vec_json(s.best_x)},
                {"best_f", s.best_f}};
  return j;
}

Cmaes Cmaes::from_json(const nlohmann::json& j) {
  try {
    if (!j.is_object() || j.value("version", -1) != kCheckpointVersion) {
      throw std::invalid_argument("CMA-ES checkpoint: missing or unsupported 'version'");
    }
    const nlohmann::json& o = j.at("options");
    const nlohmann::json& st = j.at("state");
    Cmaes c;
    c.options_.population = o.at("population").get<int>();
    c.options_.sigma0 = o.at("sigma0").get<double>();
    c.options_.active = o.at("active").get<bool>();
    c.options_.eigen_interval = o.at("eigen_interval").get<int>();
    c.options_.lower = o.at("lower").get<std::vector<double>>();
    c.options_.upper = o.at("upper").get<std::vector<double>>();
    c.options_.max_resamples = o.at("max_resamples").get<int>();
    c.options_.seed = o.at("seed").get<std::uint64_t>();
    if (j.at("rng").at("seed").get<std::uint64_t>() != c.options_.seed ||
        j.at("rng").at("stream").get<int>() != st.at("generation").get<int>()) {
      throw std::invalid_argument("CMA-ES checkpoint: 'rng' disagrees with options/state");
    }
    const int n = static_cast<int>(st.at("mean").size());
    std::string why;
    if (!c.options_.IsValid(n, &why)) throw std::invalid_argument("CMA-ES checkpoint: " + why);
    c.params_ = cmaes_parameters(n, c.options_.population, c.options_.active,
                                 c.options_.eigen_interval);
    CmaesState& s = c.state_;
    s.mean = json_vec(st.at("mean"), n, "mean");
    s.sigma = st.at("sigma").get<double>();
    s.C = json_mat(st.at("C"), n, "C");
    s.p_sigma = json_vec(st.at("p_sigma"), n, "p_sigma");
    s.p_c = json_vec(st.at("p_c"), n, "p_c");
    s.B = json_mat(st.at("B"), n, "B");
    s.D = json_vec(st.at("D"), n, "D");
    s.generation = st.at("generation").get<int>();
    s.eigen_generation = st.at("eigen_generation").get<int>();
    s.evaluations = st.at("evaluations").get<long>();
    const nlohmann::json& bx = st.at("best_x");
    s.best_x = bx.empty() ? Eigen::VectorXd() : json_vec(bx, n, "best_x");
    s.best_f = st.at("best_f").get<double>();
    if (!(s.sigma > 0.0) || s.generation < 0 || s.eigen_generation > s.generation) {
      throw std::invalid_argument("CMA-ES checkpoint: inconsistent state");
    }
    return c;
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("CMA-ES checkpoint: ") + e.what());
  }
}

}  // namespace fizzy::optimize
