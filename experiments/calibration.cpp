#include "experiments/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <Eigen/Core>

#include "common/checkpoint.hpp"
#include "common/csv.hpp"
#include "common/error.hpp"
#include "common/folder_lock.hpp"
#include "common/io.hpp"
#include "common/random.hpp"
#include "common/run_clock.hpp"
#include "dynamics/simulator.hpp"
#include "experiments/figures.hpp"
#include "optimize/cmaes.hpp"
#include "optimize/vmc_objective.hpp"
#include "validation/studies.hpp"

namespace fizzy::experiments {

namespace fs = std::filesystem;

namespace {

const checkpoint::Format kFormat{"fizzy-calibration", 1};
constexpr std::uint64_t kOptimizerStream = 1;
constexpr std::uint64_t kTrialStream = 2;
constexpr std::uint64_t kHeldOutStream = 3;
// |r| <= 2 for every residual: each row reproduced within (about 95 %) sampling error.
constexpr double kWithinSamplingError = 2.0;

const char* const kResidualNames[8] = {"original.success_rate", "original.median_time_s",
                                       "original.p05_time_s",   "original.p95_time_s",
                                       "optimized.success_rate", "optimized.median_time_s",
                                       "optimized.p05_time_s",  "optimized.p95_time_s"};

bool valid_row(const paper::TableIRow& r) {
  const double lim = paper::kTimeLimitS;
  return r.success_rate >= 0 && r.success_rate <= 1 && r.p05_time_s > 0 && r.p05_time_s <= r.median_time_s &&
         r.median_time_s <= r.p95_time_s && r.p95_time_s <= lim;
}

optimize::ProxyOptions proxy_options(const CalibrationOptions& o) {
  optimize::ProxyOptions p;
  p.n_trials = o.trials;
  p.integrator.contact = o.contact;  // the proxy's record then names it when not rolling
  return p;
}

// A record of the checkpoint, whole (every field, no other keys), or InputError naming where.key.
template <class T>
T record_from_json(const nlohmann::json& j, const std::string& where) {
  T r;
  json_fields::fields_from_json(j, where, r, json_fields::Missing::kRefuse);
  return r;
}

std::string convergence_csv(const std::vector<ConvergenceRow>& rows) {
  std::string s = std::string(kConvergenceHeader) + "\n";
  for (const auto& r : rows) {
    s += std::to_string(r.generation) + "," + std::to_string(r.evaluations) + "," + csv_number(r.best) + "," +
         csv_number(r.best_so_far) + "," + csv_number(r.mean) + "," + csv_number(r.sigma);
    for (double c : constants_vector(r.best_constants)) {
      s += ',';  // (not "," + csv_number(c): GCC 12's -Wrestrict false positive on that temporary)
      s += csv_number(c);
    }
    s += ',';
    s += csv_number(r.wall_s);
    s += '\n';
  }
  return s;
}

std::string profile_csv(const CalibrationOptions& o, const std::vector<ConstantProfile>& profiles,
                        double f_fit) {
  std::string s = std::string(kProfileHeader) + "\n";
  for (const auto& p : profiles) {
    for (std::size_t k = 0; k < p.values.size(); ++k) {
      s += std::string(kConstantNames[p.index]) + "," + csv_number(p.values[k]) + "," +
           csv_number(to_unit(o, p.index, p.values[k])) + "," + csv_number(p.objectives[k]) + "," +
           csv_number(p.objectives[k] - f_fit) + "\n";
    }
  }
  return s;
}

// Walks from the optimum (grid index c) outwards to where the objective first exceeds
// threshold, interpolating the crossing linearly in the constant's value.
void plus_one_range(ConstantProfile& p, std::size_t c, double threshold) {
  const auto& v = p.values;
  const auto& f = p.objectives;
  auto cross = [&](std::size_t in, std::size_t out) {
    const double t = (threshold - f[in]) / (f[out] - f[in]);
    return v[in] + t * (v[out] - v[in]);
  };
  p.lo = v.front();
  p.open_low = true;
  for (std::size_t k = c; k-- > 0;) {
    if (f[k] > threshold) {
      p.lo = cross(k + 1, k);
      p.open_low = false;
      break;
    }
  }
  p.hi = v.back();
  p.open_high = true;
  for (std::size_t k = c + 1; k < v.size(); ++k) {
    if (f[k] > threshold) {
      p.hi = cross(k - 1, k);
      p.open_high = false;
      break;
    }
  }
}

}  // namespace

nlohmann::json table_row_to_json(const paper::TableIRow& r) {
  return {{"success_rate", r.success_rate}, {"median_time_s", r.median_time_s},
          {"p05_time_s", r.p05_time_s}, {"p95_time_s", r.p95_time_s}};
}

paper::TableIRow table_row_from_json(const nlohmann::json& j, const std::string& where) {
  json_fields::check_keys(j, where, {"success_rate", "median_time_s", "p05_time_s", "p95_time_s"});
  return {json_fields::number(j, where, "success_rate"), json_fields::number(j, where, "median_time_s"),
          json_fields::number(j, where, "p05_time_s"), json_fields::number(j, where, "p95_time_s")};
}

nlohmann::json free_constants_to_json(const FreeConstants& f) {
  nlohmann::json j = nlohmann::json::object();
  for (int i = 0; i < kNumConstants; ++i) j[kConstantNames[i]] = f[i];
  return j;
}

FreeConstants free_constants_from_json(const nlohmann::json& j, const std::string& where) {
  json_fields::check_keys(j, where, {kConstantNames[0], kConstantNames[1], kConstantNames[2], kConstantNames[3],
                                     kConstantNames[4]});
  static_assert(kNumConstants == 5, "the key list above names every constant");
  FreeConstants f{};
  for (int i = 0; i < kNumConstants; ++i) {
    if (!j.contains(kConstantNames[i])) throw InputError("missing field '" + json_fields::join(where, kConstantNames[i]) + "'");
    json_fields::optional_into(j, where, kConstantNames[i], f[i]);
  }
  return f;
}

nlohmann::json constant_name_to_json(const int& index) { return kConstantNames.at(static_cast<std::size_t>(index)); }

int constant_name_from_json(const nlohmann::json& j, const std::string& where) {
  for (int i = 0; i < kNumConstants; ++i) {
    if (j.is_string() && j.get<std::string>() == kConstantNames[i]) return i;
  }
  throw InputError("'" + where + "' must be one of " + std::string(kConstantNames[0]) + ", " + kConstantNames[1] +
                   ", " + kConstantNames[2] + ", " + kConstantNames[3] + ", " + kConstantNames[4]);
}

bool CalibrationOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (trials < 10 || trials > 1000000) return fail("trials must be in [10, 1000000]");
  if (target_trials < 1) return fail("target_trials must be >= 1");
  if (generations < 1 || generations > 100000) return fail("generations must be in [1, 100000]");
  if (population != 0 && (population < 2 || population > 10000)) {
    return fail("population must be 0 (default) or in [2, 10000]");
  }
  if (!(sigma0 > 0 && sigma0 <= 1)) return fail("sigma0 must be in (0, 1]");
  const ConstantsVector lo = constants_vector(lower), hi = constants_vector(upper),
                        x0 = constants_vector(start);
  int n_free = 0;
  for (int i = 0; i < kNumConstants; ++i) {
    const std::string name = kConstantNames[i];
    if (!(std::isfinite(lo[i]) && std::isfinite(hi[i]) && lo[i] > 0)) {
      return fail("lower." + name + " must be a finite number > 0");
    }
    if (!(lo[i] < hi[i])) return fail("lower." + name + " must be < upper." + name);
    if (!(std::isfinite(x0[i]) && x0[i] >= lo[i] && x0[i] <= hi[i])) {
      return fail("start." + name + " must lie in [lower." + name + ", upper." + name + "]");
    }
    n_free += free[i];
  }
  if (!(upper.epsilon < 1)) return fail("upper.epsilon must be < 1 (epsilon lives in (0, 1))");
  if (n_free == 0) return fail("free must leave at least one constant to fit");
  if (profile_points < 3 || profile_points > 1001 || profile_points % 2 == 0) {
    return fail("profile_points must be odd and in [3, 1001]");
  }
  if (!(profile_halfwidth > 0 && profile_halfwidth <= 1)) return fail("profile_halfwidth must be in (0, 1]");
  if (!(std::isfinite(quantile_floor_s) && quantile_floor_s > 0)) return fail("quantile_floor_s must be > 0");
  if (residual != "quantile" && residual != "censored") return fail("residual must be quantile or censored");
  if (!valid_row(target_original)) return fail("target_original must have a rate in [0, 1] and 0 < p05 <= median <= p95 <= 20");
  if (!valid_row(target_optimized)) return fail("target_optimized must have a rate in [0, 1] and 0 < p05 <= median <= p95 <= 20");
  if (threads < 0 || threads > 1024) return fail("threads must be in [0, 1024]");
  if (stop_after < 0) return fail("stop_after must be >= 0");
  if (dir.empty()) return fail("dir must name the run folder");
  return true;
}

double to_unit(const CalibrationOptions& o, int i, double v) {
  const double lo = constants_vector(o.lower)[i], hi = constants_vector(o.upper)[i];
  // u = (ln v − ln lo) / (ln hi − ln lo) in log scale, else (v − lo) / (hi − lo).
  return kConstantLogScale[i] ? std::log(v / lo) / std::log(hi / lo) : (v - lo) / (hi - lo);
}

double from_unit(const CalibrationOptions& o, int i, double u) {
  const double lo = constants_vector(o.lower)[i], hi = constants_vector(o.upper)[i];
  return kConstantLogScale[i] ? lo * std::pow(hi / lo, u) : lo + u * (hi - lo);
}

nlohmann::json calibration_settings_json(const CalibrationOptions& o) {
  nlohmann::json j = json_fields::fields_to_json(o);
  if (o.residual != "quantile") j["residual"] = o.residual;
  if (o.contact != ContactModel::kRolling) j["contact"] = to_string(o.contact);
  j["proxy"] = optimize::vmc_objective_info(proxy_options(o));
  return j;
}

std::uint64_t calibration_trial_seed(std::uint64_t seed) { return derive_seed(seed, kTrialStream); }

CalibrationRow calibration_row(const std::vector<double>& times, const std::vector<char>& success) {
  CalibrationRow r;
  r.trials = static_cast<long>(times.size());
  for (char s : success) r.successes += s != 0;
  const double n = static_cast<double>(r.trials);
  r.success_rate = static_cast<double>(r.successes) / n;
  // s_q = (x(p + h) − x(p − h)) / 2, h = sqrt(p (1 − p) / n): the sample quantiles one
  // binomial standard deviation of rank either side of the quantile (distribution-free).
  auto quantile_and_se = [&](double p, double& q, double& se) {
    q = percentile(times, 100.0 * p);
    const double h = std::sqrt(p * (1.0 - p) / n);
    const double a = percentile(times, 100.0 * std::max(0.0, p - h));
    const double b = percentile(times, 100.0 * std::min(1.0, p + h));
    se = 0.5 * (b - a);
  };
  quantile_and_se(0.50, r.median, r.se_median);
  quantile_and_se(0.05, r.p05, r.se_p05);
  quantile_and_se(0.95, r.p95, r.se_p95);
  return r;
}

namespace {

// r_p's scale: sqrt(p̄ (1 − p̄) (1/n + 1/m)), the pooled SE of a difference of two
// independent proportions; p̄ = (p̂ + p)/2 kept off 0 and 1 so that two perfect rows still
// have a scale.
double success_rate_se(double p_hat, double p, double n, double m) {
  const double eps = 0.5 / std::max(n, m);
  const double pbar = std::clamp(0.5 * (p_hat + p), eps, 1.0 - eps);
  return std::sqrt(pbar * (1.0 - pbar) * (1.0 / n + 1.0 / m));
}

}  // namespace

std::array<double, 4> row_residuals(const CalibrationRow& row, const paper::TableIRow& t, long target_trials,
                                    double floor_s) {
  const double n = static_cast<double>(row.trials), m = static_cast<double>(target_trials);
  // r_p = (p̂ − p) / sqrt(p̄ (1 − p̄) (1/n + 1/m)).
  const double se_p = success_rate_se(row.success_rate, t.success_rate, n, m);
  // r_q = (q̂ − q) / sqrt(s_q² (1 + n/m) + δ²): the target's quantile has the sample's SE
  // scaled to its own size.
  auto rq = [&](double q_hat, double se, double q) {
    return (q_hat - q) / std::sqrt(se * se * (1.0 + n / m) + floor_s * floor_s);
  };
  return {(row.success_rate - t.success_rate) / se_p, rq(row.median, row.se_median, t.median_time_s),
          rq(row.p05, row.se_p05, t.p05_time_s), rq(row.p95, row.se_p95, t.p95_time_s)};
}

std::array<double, 4> censored_residuals(const std::vector<double>& times, const std::vector<char>& success,
                                         const paper::TableIRow& t, long target_trials, double half_step_s) {
  const double n = static_cast<double>(times.size()), m = static_cast<double>(target_trials);
  long successes = 0;
  for (char s : success) successes += s != 0;
  const double p_hat = static_cast<double>(successes) / n;
  // F̂(q) = #{i : success_i and T_i <= q} / n: a failure did not arrive by any q below the
  // limit, whatever its time.
  auto cdf = [&](double q) {
    long k = 0;
    for (std::size_t i = 0; i < times.size(); ++i) k += (success[i] != 0 && times[i] <= q);
    return static_cast<double>(k) / n;
  };
  // r_k = (F̂(q_k) − p_k) / sqrt(p_k (1 − p_k) (1/n + 1/m)), F̂ averaged at q_k ± the
  // rounding half-step; a quantile at the limit says only what r_p says: dropped.
  auto rk = [&](double p_k, double q_k) {
    if (q_k >= paper::kTimeLimitS) return 0.0;
    const double f = 0.5 * (cdf(q_k - half_step_s) + cdf(q_k + half_step_s));
    return (f - p_k) / std::sqrt(p_k * (1.0 - p_k) * (1.0 / n + 1.0 / m));
  };
  return {(p_hat - t.success_rate) / success_rate_se(p_hat, t.success_rate, n, m), rk(0.50, t.median_time_s),
          rk(0.05, t.p05_time_s), rk(0.95, t.p95_time_s)};
}

std::vector<CalibrationPoint> evaluate_constants(const std::vector<ModelConstants>& candidates,
                                                 std::uint64_t trial_seed, const CalibrationOptions& o) {
  std::vector<Model> models;
  std::vector<VmcOptions> vmc;
  for (const ModelConstants& c : candidates) {
    std::string why;
    if (!c.IsValid(&why)) throw InputError("calibration candidate: " + why);
    for (const char* body : {"original", "optimized"}) {
      models.emplace_back(preset_design(body, c.motor()));
      vmc.push_back(c.vmc());
    }
  }
  const optimize::ProxyOptions po = proxy_options(o);
  const optimize::ProxyTrialTimes t = optimize::vmc_proxy_trial_times(models, vmc, trial_seed, po, o.threads);
  const auto n = static_cast<std::size_t>(o.trials);
  // One body's trials: its row and its residuals against the target.
  auto body = [&](std::size_t model, const paper::TableIRow& target, CalibrationRow& row) {
    const auto b = static_cast<std::ptrdiff_t>(model * n), e = static_cast<std::ptrdiff_t>((model + 1) * n);
    const std::vector<double> times(t.time.begin() + b, t.time.begin() + e);
    const std::vector<char> success(t.success.begin() + b, t.success.begin() + e);
    row = calibration_row(times, success);
    return o.residual == "censored"
               ? censored_residuals(times, success, target, o.target_trials, o.quantile_floor_s)
               : row_residuals(row, target, o.target_trials, o.quantile_floor_s);
  };
  std::vector<CalibrationPoint> out(candidates.size());
  for (std::size_t k = 0; k < candidates.size(); ++k) {
    CalibrationPoint& p = out[k];
    p.constants = candidates[k];
    const auto ro = body(2 * k, o.target_original, p.original);
    const auto rf = body(2 * k + 1, o.target_optimized, p.optimized);
    // F = Σ r² summed in a fixed order.
    p.objective = 0.0;
    for (int i = 0; i < 4; ++i) {
      p.residuals[i] = ro[i];
      p.residuals[4 + i] = rf[i];
    }
    for (double r : p.residuals) p.objective += r * r;
  }
  return out;
}

namespace {

// The running state of one calibration (both sessions of a resumed one).
struct Calibration {
  const CalibrationOptions& o;
  std::ostream& log;
  std::vector<int> free_index;  // constants searched, in kConstantNames order
  std::vector<ConvergenceRow> history;
  std::vector<ConstantProfile> profiles;
  std::optional<CalibrationPoint> best;
  long evaluations = 0;
  RunClock clock;
  int units_this_session = 0;

  Calibration(const CalibrationOptions& opts, std::ostream& l) : o(opts), log(l) {
    for (int i = 0; i < kNumConstants; ++i) {
      if (o.free[i]) free_index.push_back(i);
    }
  }

  ModelConstants constants_at(const Eigen::VectorXd& u) const {
    ConstantsVector v = constants_vector(o.start);
    for (std::size_t k = 0; k < free_index.size(); ++k) v[free_index[k]] = from_unit(o, free_index[k], u[static_cast<long>(k)]);
    return constants_from_vector(v);
  }

  void observe(const std::vector<CalibrationPoint>& points) {
    for (const auto& p : points) {
      if (!best || p.objective < best->objective) best = p;
    }
    evaluations += static_cast<long>(points.size());
  }

  void write(const nlohmann::json& optimizer) {
    nlohmann::json hist = nlohmann::json::array(), prof = nlohmann::json::array();
    for (const auto& r : history) hist.push_back(json_fields::fields_to_json(r));
    for (const auto& p : profiles) prof.push_back(json_fields::fields_to_json(p));
    nlohmann::json ckpt = {{"format", kFormat.name},
                           {"version", kFormat.version},
                           {"settings", calibration_settings_json(o)},
                           {"generations", o.generations},
                           {"wall_seconds", clock.total()},
                           {"state",
                            {{"generation", history.size()},
                             {"evaluations", evaluations},
                             {"best", best ? json_fields::fields_to_json(*best) : nlohmann::json(nullptr)}}},
                           {"history", hist},
                           {"profiles", prof},
                           {"optimizer", optimizer}};
    checkpoint::write_checkpoint(o.dir, ckpt,
                                 {{"convergence.csv", convergence_csv(history)},
                                  {"profile.csv", profile_csv(o, profiles, best ? best->objective : 0.0)}});
  }

  // After a unit of work is checkpointed: true when stop_after says stop here.
  bool should_stop() {
    ++units_this_session;
    return o.stop_after > 0 && units_this_session >= o.stop_after;
  }
};

}  // namespace

CalibrationOptions calibration_options_from_checkpoint(const fs::path& dir) {
  const nlohmann::json ck = checkpoint::read_checkpoint(dir / "checkpoint.json", kFormat,
                                                        {"settings", "generations", "state", "history",
                                                         "profiles", "optimizer"});
  CalibrationOptions o;
  // Absent in rolling runs and in every run from before the flag (docs/dynamics.md §12.4).
  o.contact = recorded_contact(ck.at("settings"), resume_record_where(dir / "checkpoint.json", "settings"));
  try {
    // The recorded settings, whole; "proxy" follows from them (run_calibration compares it).
    nlohmann::json s = ck.at("settings");
    if (s.is_object()) {
      s.erase("proxy");
      // Recorded only when not the default "quantile" (older runs never record it).
      if (s.contains("residual")) {
        o.residual = s.at("residual").get<std::string>();
        s.erase("residual");
      }
      s.erase("contact");
    }
    json_fields::fields_from_json(s, "settings", o, json_fields::Missing::kRefuse);
    o.generations = ck.at("generations").get<int>();
  } catch (const std::exception& e) {
    throw InputError(std::string("--resume: malformed calibration checkpoint settings: ") + e.what());
  }
  o.dir = dir;
  o.resume = true;
  return o;
}

CalibrationResult run_calibration(const CalibrationOptions& o, std::ostream& log) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError(why);
  const fs::path& dir = o.dir;
  std::optional<nlohmann::json> ck;
  if (o.resume) {
    ck = checkpoint::read_checkpoint(dir / "checkpoint.json", kFormat,
                                     {"settings", "generations", "state", "history", "profiles", "optimizer"});
    // The model first: a resume never changes model midway.
    require_resumed_contact(o.contact, ck->at("settings"), dir / "checkpoint.json", dir.string());
    checkpoint::require_same_settings(ck->at("settings"), calibration_settings_json(o));
  } else {
    if (fs::exists(dir / "checkpoint.json")) {
      throw InputError("--out: '" + dir.string() + "' already holds a run; continue it with --resume " + dir.string());
    }
    if (dir.has_parent_path() && !fs::is_directory(dir.parent_path())) {
      throw InputError("--out: parent folder of '" + dir.string() + "' does not exist");
    }
    ensure_output_folder(dir, "--out");
  }
  // One writer per run folder, as `fizzy optimize` (common/folder_lock.hpp).
  const FolderLock lock(dir, o.resume ? "--resume" : "--out");

  Calibration run(o, log);
  const std::uint64_t trial_seed = calibration_trial_seed(o.seed);
  const int n = static_cast<int>(run.free_index.size());
  std::optional<optimize::Cmaes> es;
  if (ck) {
    try {
      run.clock = RunClock(ck->value("wall_seconds", 0.0));
      for (const auto& r : ck->at("history")) run.history.push_back(record_from_json<ConvergenceRow>(r, "history"));
      for (const auto& p : ck->at("profiles")) run.profiles.push_back(record_from_json<ConstantProfile>(p, "profiles"));
      run.evaluations = ck->at("state").at("evaluations").get<long>();
      if (!ck->at("state").at("best").is_null()) {
        run.best = record_from_json<CalibrationPoint>(ck->at("state").at("best"), "state.best");
      }
      es = optimize::Cmaes::from_json(ck->at("optimizer"));
    } catch (const InputError&) {
      throw;
    } catch (const std::exception& e) {
      throw InputError(std::string("--resume: malformed calibration checkpoint: ") + e.what());
    }
    if (es->state().generation != static_cast<int>(run.history.size()) || es->dimension() != n) {
      throw InputError("--resume: calibration checkpoint's optimizer and history disagree");
    }
    if (o.generations < static_cast<int>(run.history.size())) {
      throw InputError("--generations " + std::to_string(o.generations) + " is below the checkpoint's completed " +
                       std::to_string(run.history.size()));
    }
    if (!run.profiles.empty() && o.generations != static_cast<int>(run.history.size())) {
      throw InputError("--generations: the checkpoint's search is finished and its profiles begun; it cannot grow");
    }
    checkpoint::restore_files(dir, *ck);
  } else {
    optimize::CmaesOptions co;
    co.population = o.population;
    co.sigma0 = o.sigma0;
    co.lower.assign(static_cast<std::size_t>(n), 0.0);
    co.upper.assign(static_cast<std::size_t>(n), 1.0);
    co.seed = derive_seed(o.seed, kOptimizerStream);
    Eigen::VectorXd x0(n);
    for (int k = 0; k < n; ++k) x0[k] = to_unit(o, run.free_index[k], constants_vector(o.start)[run.free_index[k]]);
    es.emplace(x0, co);
  }
  auto result_so_far = [&] {
    CalibrationResult r;
    if (run.best) r.best = *run.best;
    r.profiles = run.profiles;
    r.generations_done = static_cast<int>(run.history.size());
    r.evaluations = run.evaluations;
    r.wall_s = run.clock.total();
    return r;
  };

  // 1. CMA-ES over the free constants in the normalized box.
  while (static_cast<int>(run.history.size()) < o.generations) {
    const int g = static_cast<int>(run.history.size()) + 1;
    const std::vector<Eigen::VectorXd> us = es->ask();
    std::vector<ModelConstants> cands;
    for (const auto& u : us) cands.push_back(run.constants_at(u));
    const std::vector<CalibrationPoint> pts = evaluate_constants(cands, trial_seed, o);
    std::vector<double> fs;
    for (const auto& p : pts) fs.push_back(p.objective);
    es->tell(us, fs);
    run.observe(pts);
    ConvergenceRow row;
    row.generation = g;
    row.evaluations = run.evaluations;
    row.best = *std::min_element(fs.begin(), fs.end());
    row.best_so_far = run.best->objective;
    double sum = 0.0;
    for (double f : fs) sum += f;
    row.mean = sum / static_cast<double>(fs.size());
    row.sigma = es->state().sigma;
    row.best_constants = run.best->constants;
    row.wall_s = run.clock.total();
    run.history.push_back(row);
    run.write(es->to_json());
    const ModelConstants& b = run.best->constants;
    char line[260];
    std::snprintf(line, sizeof line,
                  "gen %3d/%d  best %9.3f  best so far %9.3f  mean %9.3f  sigma %.3g  "
                  "tau_max %.4g no_load_speed %.4g K %.4g epsilon %.3g carrot %.3g  %.1f s\n",
                  g, o.generations, row.best, row.best_so_far, row.mean, row.sigma, b.tau_max, b.no_load_speed,
                  b.K, b.epsilon, b.carrot, row.wall_s);
    log << line << std::flush;
    if (run.should_stop()) return result_so_far();  // the profiles are still to come
  }

  // 2. A 1-D profile (slice) of F through the fit per free constant, the others held at the fit.
  const CalibrationPoint fit = *run.best;
  for (int k = static_cast<int>(run.profiles.size()); k < n; ++k) {
    const int i = run.free_index[k];
    const double uc = to_unit(o, i, constants_vector(fit.constants)[i]);
    const int half = (o.profile_points - 1) / 2;
    const double ulo = std::max(0.0, uc - o.profile_halfwidth), uhi = std::min(1.0, uc + o.profile_halfwidth);
    std::vector<double> us;
    for (int j = half; j >= 1; --j) {
      if (ulo < uc) us.push_back(uc - (uc - ulo) * j / half);
    }
    const std::size_t centre = us.size();
    us.push_back(uc);
    for (int j = 1; j <= half; ++j) {
      if (uhi > uc) us.push_back(uc + (uhi - uc) * j / half);
    }
    std::vector<ModelConstants> cands;
    for (std::size_t j = 0; j < us.size(); ++j) {
      ConstantsVector v = constants_vector(fit.constants);
      if (j != centre) v[i] = from_unit(o, i, us[j]);
      cands.push_back(constants_from_vector(v));
    }
    const std::vector<CalibrationPoint> pts = evaluate_constants(cands, trial_seed, o);
    run.evaluations += static_cast<long>(pts.size());
    ConstantProfile prof;
    prof.index = i;
    for (const auto& p : pts) {
      prof.values.push_back(constants_vector(p.constants)[i]);
      prof.objectives.push_back(p.objective);
    }
    plus_one_range(prof, centre, fit.objective + 1.0);
    run.profiles.push_back(prof);
    run.write(es->to_json());
    char line[200];
    std::snprintf(line, sizeof line, "profile %-13s fit %.4g  within +1: [%s%.4g, %.4g%s]  %.1f s\n",
                  kConstantNames[i], constants_vector(fit.constants)[i], prof.open_low ? "<=" : "", prof.lo,
                  prof.hi, prof.open_high ? " (open)" : "", run.clock.total());
    log << line << std::flush;
    if (run.should_stop() && k + 1 < n) return result_so_far();
  }

  // 3. The SPEC set on the same trials, and the fit on a fresh trial set.
  CalibrationResult r = result_so_far();
  r.spec = evaluate_constants({ModelConstants{}}, trial_seed, o).at(0);
  r.held_out = evaluate_constants({fit.constants}, derive_seed(o.seed, kHeldOutStream), o).at(0);
  r.finished = true;
  r.wall_s = run.clock.total();
  write_json_atomic(dir / "calibration.json", r.ToJson(o));
  if (o.plot) {
    draw_figure_or_warn((dir / "calibration.png").string(), "plot_calibration.py",
                        {"--dir", dir.string(), "--out", (dir / "calibration.png").string()});
  }
  return r;
}

nlohmann::json CalibrationResult::ToJson(const CalibrationOptions& o) const {
  const long m = o.target_trials;
  auto wilson = [](long k, long n) {
    const Interval w = wilson_interval(k, n);
    return nlohmann::json::array({w.lo, w.hi});
  };
  auto rows = [&](const CalibrationPoint& p) {
    nlohmann::json out = nlohmann::json::object();
    bool within = true;
    for (int b = 0; b < 2; ++b) {
      const CalibrationRow& row = b == 0 ? p.original : p.optimized;
      const paper::TableIRow& t = b == 0 ? o.target_original : o.target_optimized;
      nlohmann::json j = json_fields::fields_to_json(row);
      j["success_wilson95"] = wilson(row.successes, row.trials);
      nlohmann::json paper = table_row_to_json(t);
      paper["trials"] = m;
      paper["success_wilson95"] = wilson(std::lround(t.success_rate * static_cast<double>(m)), m);
      nlohmann::json res = nlohmann::json::object();
      static const char* keys[4] = {"success_rate", "median_time_s", "p05_time_s", "p95_time_s"};
      for (int i = 0; i < 4; ++i) {
        res[keys[i]] = p.residuals[4 * b + i];
        within = within && std::abs(p.residuals[4 * b + i]) <= kWithinSamplingError;
      }
      out[b == 0 ? "original" : "optimized"] = {{"model", j}, {"paper", paper}, {"residuals", res}};
    }
    out["objective"] = p.objective;
    out["within_sampling_error"] = within;
    return out;
  };
  nlohmann::json prof = nlohmann::json::array();
  for (const auto& p : profiles) {
    nlohmann::json j = json_fields::fields_to_json(p);
    const double width = to_unit(o, p.index, p.hi) - to_unit(o, p.index, p.lo);
    j["within_plus_one"] = {p.lo, p.hi};
    j["within_plus_one_unit_width"] = width;
    j["determined"] = p.open_low && p.open_high ? "not within the profile grid"
                      : p.open_low || p.open_high ? "bounded on one side only"
                                                  : "bounded on both sides";
    prof.push_back(j);
  }
  nlohmann::json residuals = nlohmann::json::object();
  for (int i = 0; i < 8; ++i) residuals[kResidualNames[i]] = best.residuals[i];
  return {{"format", "fizzy-calibration-result"},
          {"constants", best.constants.ToJson()},
          {"objective", best.objective},
          {"residuals", residuals},
          {"within_sampling_error_rule", "every |residual| <= 2"},
          {"seed", o.seed},
          {"trial_seed", calibration_trial_seed(o.seed)},
          {"held_out_trial_seed", derive_seed(o.seed, kHeldOutStream)},
          {"trials_per_body", o.trials},
          {"contact", to_string(o.contact)},  // explicit here; the settings omit rolling
          {"fit", rows(best)},
          {"spec", {{"constants", spec.constants.ToJson()}, {"rows", rows(spec)}}},
          {"held_out", rows(held_out)},
          {"profiles", prof},
          {"generations", generations_done},
          {"evaluations", evaluations},
          {"wall_s", wall_s},
          {"settings", calibration_settings_json(o)}};
}

std::string CalibrationResult::BriefReport() const {
  std::ostringstream s;
  char line[240];
  std::snprintf(line, sizeof line,
                "fit: tau_max %.4g N m, no_load_speed %.4g rad/s, K %.4g, epsilon %.3g, carrot %.3g m  "
                "(objective %.3f; SPEC set %.3f)\n",
                best.constants.tau_max, best.constants.no_load_speed, best.constants.K, best.constants.epsilon,
                best.constants.carrot, best.objective, spec.objective);
  s << line;
  auto row = [&](const char* name, const CalibrationRow& r) {
    std::snprintf(line, sizeof line, "  %-9s success %5.1f%%  time %.2f s [%.2f, %.2f]\n", name,
                  100.0 * r.success_rate, r.median, r.p05, r.p95);
    s << line;
  };
  row("original", best.original);
  row("optimized", best.optimized);
  s << "residuals:";
  for (double r : best.residuals) {
    std::snprintf(line, sizeof line, " %.2f", r);
    s << line;
  }
  s << "\n" << evaluations << " evaluations in " << generations_done << " generations, " << wall_s << " s\n";
  return s.str();
}

}  // namespace fizzy::experiments
