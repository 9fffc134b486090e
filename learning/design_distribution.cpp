#include "learning/design_distribution.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "common/error.hpp"
#include "common/json_fields.hpp"

namespace fizzy::learning {

bool DesignDistributionOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  auto finite_pos = [](double x) { return std::isfinite(x) && x > 0; };
  if (!finite_pos(sigma_min)) return fail("design distribution: sigma_min must be > 0");
  if (!finite_pos(sigma_max) || sigma_max < sigma_min) {
    return fail("design distribution: sigma_max must be >= sigma_min");
  }
  if (!(sigma0 >= sigma_min && sigma0 <= sigma_max)) {
    return fail("design distribution: sigma0 must be in [sigma_min, sigma_max]");
  }
  if (!(std::isfinite(mean_rate) && mean_rate >= 0)) return fail("design distribution: mean_rate must be >= 0");
  if (!(std::isfinite(sigma_rate) && sigma_rate >= 0)) return fail("design distribution: sigma_rate must be >= 0");
  if (batch_episodes < 2) return fail("design distribution: batch_episodes must be >= 2");
  return true;
}

nlohmann::json DesignDistributionOptions::ToJson() const { return json_fields::fields_to_json(*this); }

DesignDistributionOptions DesignDistributionOptions::FromJson(const nlohmann::json& j) {
  DesignDistributionOptions o;
  json_fields::fields_from_json(j, "design distribution", o);
  std::string why;
  if (!o.IsValid(&why)) throw InputError(why);
  return o;
}

std::vector<double> rank_utilities(const std::vector<double>& returns) {
  const std::size_t n = returns.size();
  std::vector<double> u(n, 0.0);
  if (n < 2) return u;
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  // Stable, so the ranks are a function of the returns in their given order.
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return returns[a] < returns[b]; });
  for (std::size_t i = 0; i < n;) {
    std::size_t k = i;
    while (k + 1 < n && returns[order[k + 1]] == returns[order[i]]) ++k;
    const double avg = 0.5 * static_cast<double>(i + k);  // ranks 0..n-1, ties averaged
    for (std::size_t m = i; m <= k; ++m) u[order[m]] = avg;
    i = k + 1;
  }
  // u_i = (rank_i − mean) / std (population std); zero when all ranks are equal.
  const double mean = 0.5 * static_cast<double>(n - 1);
  double var = 0.0;
  for (double& x : u) {
    x -= mean;
    var += x * x;
  }
  var /= static_cast<double>(n);
  if (!(var > 0)) return std::vector<double>(n, 0.0);
  const double inv = 1.0 / std::sqrt(var);
  for (double& x : u) x *= inv;
  return u;
}

DesignDistribution::DesignDistribution(const DesignDistributionOptions& options, const DesignParams& mean0)
    : options_(options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  for (int k = 0; k < kNumDesignParams; ++k) {
    if (!std::isfinite(mean0[k])) throw InputError("design distribution: the start mean must be finite");
    mean_[k] = std::clamp(mean0[k], 0.0, 1.0);
    sigma_[k] = options.sigma0;
  }
}

DesignParams DesignDistribution::sample(Rng& rng, DesignParams* eps) const {
  DesignParams z{};
  for (int k = 0; k < kNumDesignParams; ++k) {
    const double e = rng.normal();
    if (eps) (*eps)[k] = e;
    z[k] = std::clamp(mean_[k] + sigma_[k] * e, 0.0, 1.0);
  }
  return z;
}

void DesignDistribution::update(const std::vector<DesignSample>& samples, double rate_scale) {
  if (samples.size() < 2) return;
  std::vector<double> returns;
  returns.reserve(samples.size());
  for (const auto& s : samples) returns.push_back(s.ret);
  const std::vector<double> a = rank_utilities(returns);
  const double inv_n = 1.0 / static_cast<double>(samples.size());
  DesignParams g_mu{}, g_log_sigma{};
  // (1/n) Σ A_i ε_i and (1/n) Σ A_i (ε_i² − 1), summed in sample order.
  for (std::size_t i = 0; i < samples.size(); ++i) {
    for (int k = 0; k < kNumDesignParams; ++k) {
      const double e = samples[i].eps[k];
      g_mu[k] += a[i] * e * inv_n;
      g_log_sigma[k] += a[i] * (e * e - 1.0) * inv_n;
    }
  }
  for (int k = 0; k < kNumDesignParams; ++k) {
    // (C3) with the σ before (C4).
    mean_[k] = std::clamp(mean_[k] + rate_scale * options_.mean_rate * sigma_[k] * g_mu[k], 0.0, 1.0);
    // σ ← σ · exp(Δ log σ): exact when the step is zero.
    const double step = 0.5 * rate_scale * options_.sigma_rate * g_log_sigma[k];
    sigma_[k] = std::clamp(sigma_[k] * std::exp(step), options_.sigma_min, options_.sigma_max);
  }
  ++updates_;
}

namespace {
nlohmann::json params_json(const DesignParams& p) { return nlohmann::json(std::vector<double>(p.begin(), p.end())); }

DesignParams params_from(const nlohmann::json& j, const std::string& field) {
  if (!j.is_array() || j.size() != static_cast<std::size_t>(kNumDesignParams)) {
    throw InputError("design distribution: '" + field + "' must be an array of 6 numbers");
  }
  DesignParams p{};
  for (int k = 0; k < kNumDesignParams; ++k) {
    if (!j[k].is_number() || !std::isfinite(j[k].get<double>())) {
      throw InputError("design distribution: '" + field + "' must hold finite numbers");
    }
    p[k] = j[k].get<double>();
  }
  return p;
}
}  // namespace

nlohmann::json DesignDistribution::ToJson() const {
  return {{"options", options_.ToJson()}, {"mean", params_json(mean_)}, {"sigma", params_json(sigma_)},
          {"updates", updates_}};
}

DesignDistribution DesignDistribution::FromJson(const nlohmann::json& j) {
  if (!j.is_object() || !j.contains("options") || !j.contains("mean") || !j.contains("sigma") ||
      !j.contains("updates") || !j.at("updates").is_number_integer()) {
    throw InputError("design distribution: needs options, mean, sigma and updates");
  }
  DesignDistribution d(DesignDistributionOptions::FromJson(j.at("options")), params_from(j.at("mean"), "mean"));
  d.mean_ = params_from(j.at("mean"), "mean");
  d.sigma_ = params_from(j.at("sigma"), "sigma");
  for (int k = 0; k < kNumDesignParams; ++k) {
    if (d.mean_[k] < 0 || d.mean_[k] > 1) throw InputError("design distribution: 'mean' must lie in [0, 1]");
    if (!(d.sigma_[k] >= d.options_.sigma_min && d.sigma_[k] <= d.options_.sigma_max)) {
      throw InputError("design distribution: 'sigma' must lie in [sigma_min, sigma_max]");
    }
  }
  d.updates_ = j.at("updates").get<long>();
  return d;
}

}  // namespace fizzy::learning
