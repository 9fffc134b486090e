#pragma once
// `fizzy calibrate`: fit the constants the paper did not publish (motor tau_max and
// no-load speed, VMC K, epsilon and carrot; controllers/constants.hpp) to its published
// VMC rows of Table I on both bodies, by CMA-ES (optimize/cmaes.hpp) over a residual
// vector scaled by sampling error. Method, scales and results: docs/calibration.md.
//
// For a candidate c, VMC runs `trials` trials on `original` and on `optimized` (the design
// presets with c's motor, VMC with c's K, epsilon, carrot) through the design-search
// proxy's batch path (optimize::vmc_proxy_trial_times: the same trial set for every
// candidate and both bodies, common random numbers). Per body the row is the success
// rate p̂ and the 50 / 5 / 95 % quantiles q̂ of the time to target (failures count the 20 s
// limit), and the residuals against the paper's row (p, q) are
//
//   r_p = (p̂ − p) / sqrt(2 p̄ (1 − p̄) / n),   p̄ = (p̂ + p) / 2 clipped to [1/(2n), 1 − 1/(2n)]
//   r_q = (q̂ − q) / sqrt(2 s_q² + δ²),        s_q = (x(p + h) − x(p − h)) / 2,
//                                              h = sqrt(p (1 − p) / n)
//
// (two independent samples of n: the pooled binomial SE of a difference of proportions;
// s_q the distribution-free order-statistic SE of the sample quantile, from the sample's
// quantiles one binomial standard deviation of rank either side; δ = quantile_floor_s, the
// paper's rounding to 0.1 s and a floor where the sample sits on the 20 s cap). The
// objective is F(c) = Σ r² over the 8 residuals; F ≤ F_min + 1 is the one-sigma region.
//
// Files in dir (atomic; the checkpoint last, after every generation and every profile):
//   checkpoint.json   common/checkpoint.hpp, format "fizzy-calibration" version 1
//   convergence.csv   kConvergenceHeader, one row per generation
//   profile.csv       kProfileHeader, one row per profile point
//   calibration.json  at the end: fit, residuals, rows with Wilson intervals, profiles
//   calibration.png   at the end (scripts/plot_calibration.py), unless plot is false
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/field_list.hpp"
#include "common/paper.hpp"
#include "controllers/constants.hpp"
#include "controllers/evaluation.hpp"
#include "dynamics/simulator.hpp"

namespace fizzy::experiments {

using ConstantsVector = std::array<double, kNumConstants>;
using FreeConstants = std::array<bool, kNumConstants>;

// Converters of the records below (custom fields, common/field_list.hpp): a paper row
// {success_rate, median_time_s, p05_time_s, p95_time_s} (common/paper.hpp stays free of
// dependencies), the free flags as {name: bool} over kConstantNames, a constant's index as
// its name. Readers: every key required, unknown ones refused, naming where.key.
nlohmann::json table_row_to_json(const paper::TableIRow& r);
paper::TableIRow table_row_from_json(const nlohmann::json& j, const std::string& where);
nlohmann::json free_constants_to_json(const FreeConstants& f);
FreeConstants free_constants_from_json(const nlohmann::json& j, const std::string& where);
nlohmann::json constant_name_to_json(const int& index);
int constant_name_from_json(const nlohmann::json& j, const std::string& where);
// Which constants are searched in log scale (all but epsilon, which lives in (0, 1)).
inline constexpr std::array<bool, kNumConstants> kConstantLogScale = {true, true, true, false, true};

struct CalibrationOptions {
  std::filesystem::path dir;   // run folder (created; must not hold a run unless resume)
  bool resume = false;         // continue the run in dir (its settings are kept)
  int trials = paper::kTableITrials;  // per body and candidate (the paper's 500)
  std::uint64_t seed = 1;      // CMA-ES draws derive_seed(seed, 1), the trial set derive_seed(seed, 2)
  int population = 0;          // CMA-ES λ; 0: 4 + ⌊3 ln n_free⌋
  int generations = 40;        // may grow on resume
  double sigma0 = 0.2;         // CMA-ES σ⁽⁰⁾ in the normalized box [0, 1]^n_free
  ModelConstants start;        // x0 (default: the SPEC set)
  ModelConstants lower{0.02, 2.0, 1.0, 0.01, 0.1};  // bounds (log scale where kConstantLogScale)
  ModelConstants upper{2.0, 200.0, 1000.0, 0.99, 5.0};
  FreeConstants free = {true, true, true, true, true};  // false: held at start
  int profile_points = 15;         // per constant, odd so the optimum is one of them
  double profile_halfwidth = 0.15; // of the profile grid around the optimum, normalized units
  double quantile_floor_s = 0.05;  // δ above (the censored residual's rounding half-step)
  // Which quantile residuals: "quantile" (r_q above) or "censored" (docs/calibration.md, "A
  // censoring-aware residual"): at each of the paper's quantiles q_k (levels p_k) the
  // model's share of trials that arrived by q_k, averaged at q_k ± quantile_floor_s,
  //   r_k = (F̂(q_k) − p_k) / sqrt(p_k (1 − p_k) (1/n + 1/m)),
  // dropped (0) where q_k is at the time limit (r_p says it). Not in Fields(): recorded
  // only when "censored" (calibration_settings_json), so runs written before it resume.
  std::string residual = "quantile";
  // The analytic contact model of every trial (dynamics/simulator.hpp): the task's default
  // for a new run, as every command. Not in Fields(): recorded as "contact" only when not
  // rolling (calibration_settings_json), so a checkpoint without it, every run written
  // before the flag, reads as rolling and resumes under rolling.
  ContactModel contact = kTaskContactModel;
  // The rows fitted: the paper's VMC rows by default; a test puts in rows measured from a
  // known constant set.
  paper::TableIRow target_original = paper::kTableIOriginalVmc;
  paper::TableIRow target_optimized = paper::kTableIFoundVmc;
  long target_trials = paper::kTableITrials;  // trials behind each target row (its sampling error)
  int threads = 0;             // 0: all cores; results do not depend on it
  int stop_after = 0;          // stop (as if killed) after this many units of work (generations
                               // and profiles) in this call; 0: run to the end
  bool plot = true;            // draw calibration.png at the end

  // The numeric rules (InputError text names the field): trials >= 10, generations >= 1,
  // population 0 or >= 2, sigma0 in (0, 1], 0 < lower < upper (epsilon's within (0, 1)),
  // start inside the bounds, at least one free constant, profile_points odd >= 3,
  // profile_halfwidth in (0, 1], quantile_floor_s > 0, residual quantile|censored, targets with rates in [0, 1] and
  // ordered quantiles in (0, 20].
  bool IsValid(std::string* why = nullptr) const;

  // The settings a run records (checkpoint.json and calibration.json "settings") and a
  // resume must match: all but dir, resume, generations (it may grow; the checkpoint keeps
  // it beside), threads, stop_after and plot. The record also carries "proxy", the
  // objective's own record (optimize::vmc_objective_info), which follows from trials.
  static constexpr auto Fields() {
    using F = CalibrationOptions;
    using json_fields::custom;
    using json_fields::field;
    return std::tuple{field("trials", &F::trials),
                      field("target_trials", &F::target_trials),
                      field("seed", &F::seed),
                      field("population", &F::population),
                      field("sigma0", &F::sigma0),
                      field("start", &F::start),
                      field("lower", &F::lower),
                      field("upper", &F::upper),
                      custom("free", &F::free, &free_constants_to_json, &free_constants_from_json),
                      field("profile_points", &F::profile_points),
                      field("profile_halfwidth", &F::profile_halfwidth),
                      field("quantile_floor_s", &F::quantile_floor_s),
                      custom("target_original", &F::target_original, &table_row_to_json, &table_row_from_json),
                      custom("target_optimized", &F::target_optimized, &table_row_to_json, &table_row_from_json)};
  }
};

// One body's row and its sampling errors.
struct CalibrationRow {
  long trials = 0;
  long successes = 0;
  double success_rate = 0.0;
  double median = 0.0, p05 = 0.0, p95 = 0.0;     // s
  double se_median = 0.0, se_p05 = 0.0, se_p95 = 0.0;  // order-statistic SEs s_q, s

  static constexpr auto Fields() {
    using F = CalibrationRow;
    using json_fields::field;
    return std::tuple{field("trials", &F::trials),           field("successes", &F::successes),
                      field("success_rate", &F::success_rate), field("median_time_s", &F::median),
                      field("p05_time_s", &F::p05),           field("p95_time_s", &F::p95),
                      field("se_median_s", &F::se_median),     field("se_p05_s", &F::se_p05),
                      field("se_p95_s", &F::se_p95)};
  }
};

// Rows of the times (failures at the limit) and success flags of one body.
CalibrationRow calibration_row(const std::vector<double>& times, const std::vector<char>& success);
// The four residuals (success, median, p05, p95) of a row against a target row measured
// on target_trials trials.
std::array<double, 4> row_residuals(const CalibrationRow& row, const paper::TableIRow& target,
                                    long target_trials, double quantile_floor_s);
// The censored residuals of one body's trials (times, failures at the limit; success flags)
// in the same order (success, median, p05, p95): r_p as row_residuals, then r_k at the
// target's quantiles (CalibrationOptions::residual "censored"); half_step_s the rounding.
std::array<double, 4> censored_residuals(const std::vector<double>& times, const std::vector<char>& success,
                                         const paper::TableIRow& target, long target_trials, double half_step_s);

struct CalibrationPoint {
  ModelConstants constants;
  CalibrationRow original, optimized;
  std::array<double, 8> residuals{};  // original s, med, p05, p95, then optimized
  double objective = 0.0;              // Σ r²

  static constexpr auto Fields() {
    using F = CalibrationPoint;
    using json_fields::field;
    return std::tuple{field("constants", &F::constants), field("original", &F::original),
                      field("optimized", &F::optimized), field("residuals", &F::residuals),
                      field("objective", &F::objective)};
  }
};

// The objective at each candidate on the trial set of trial_seed (both bodies, all
// candidates in one parallel batch); depends only on (candidates, trial_seed, options),
// never on options.threads.
std::vector<CalibrationPoint> evaluate_constants(const std::vector<ModelConstants>& candidates,
                                                 std::uint64_t trial_seed, const CalibrationOptions& o);
// The trial set of a run: derive_seed(seed, 2) (`fizzy evaluate --seed` with it and
// --constants FILE reproduces the rows of the fit).
std::uint64_t calibration_trial_seed(std::uint64_t seed);

// Normalized coordinate of constant i in [0, 1] (log scale where kConstantLogScale) and back.
double to_unit(const CalibrationOptions& o, int i, double value);
double from_unit(const CalibrationOptions& o, int i, double u);

// The record a run keeps of its settings (checkpoint.json and calibration.json
// "settings"): CalibrationOptions::Fields() and "proxy".
nlohmann::json calibration_settings_json(const CalibrationOptions& o);

// One generation of the search (checkpoint "history", a row of convergence.csv).
struct ConvergenceRow {
  int generation = 0;
  long evaluations = 0;
  double best = 0, best_so_far = 0, mean = 0, sigma = 0;  // F: generation's best, so far, mean; CMA-ES σ
  ModelConstants best_constants;                           // the best so far
  double wall_s = 0;

  static constexpr auto Fields() {
    using F = ConvergenceRow;
    using json_fields::field;
    return std::tuple{field("generation", &F::generation), field("evaluations", &F::evaluations),
                      field("best", &F::best),             field("best_so_far", &F::best_so_far),
                      field("mean", &F::mean),             field("sigma", &F::sigma),
                      field("constants", &F::best_constants), field("wall_s", &F::wall_s)};
  }
};

inline constexpr const char* kConvergenceHeader =
    "generation,evaluations,best,best_so_far,mean,sigma,tau_max,no_load_speed,K,epsilon,carrot,wall_s";
inline constexpr const char* kProfileHeader = "constant,value,unit,objective,delta";

struct ConstantProfile {
  int index = 0;                      // into kConstantNames
  std::vector<double> values, objectives;
  // The range around the optimum where the objective stays within +1 of the minimum
  // (linear interpolation between grid points); open_low / open_high: still within +1 at
  // the grid's end (the constant is not determined on that side within the grid).
  double lo = 0.0, hi = 0.0;
  bool open_low = false, open_high = false;

  // "constant" (the name) and "index" both record index; a reader takes the name's.
  static constexpr auto Fields() {
    using F = ConstantProfile;
    using json_fields::field;
    return std::tuple{field("index", &F::index),
                      json_fields::custom("constant", &F::index, &constant_name_to_json, &constant_name_from_json),
                      field("values", &F::values),
                      field("objectives", &F::objectives),
                      field("lo", &F::lo),
                      field("hi", &F::hi),
                      field("open_low", &F::open_low),
                      field("open_high", &F::open_high)};
  }
};

struct CalibrationResult {
  CalibrationPoint best;              // the fit (the lowest objective evaluated)
  CalibrationPoint spec;              // the SPEC set on the same trials
  CalibrationPoint held_out;          // the fit on a fresh trial set (derive_seed(seed, 3))
  std::vector<ConstantProfile> profiles;
  int generations_done = 0;
  long evaluations = 0;
  bool finished = false;              // false when stopped by stop_after
  double wall_s = 0.0;
  nlohmann::json ToJson(const CalibrationOptions& o) const;  // calibration.json
  std::string BriefReport() const;
};

// The options a run folder's checkpoint was written with (dir and resume set; threads,
// stop_after and plot at their defaults; contact the checkpoint's, rolling when it names
// none). InputError when dir holds no valid checkpoint.
CalibrationOptions calibration_options_from_checkpoint(const std::filesystem::path& dir);

// Runs (or continues, o.resume) the calibration in o.dir; progress lines on `log`.
// InputError for invalid options, a folder that holds another run or is locked by one,
// or a checkpoint whose settings differ (all of them named; a resume under another contact
// model than the checkpoint's first, in one line naming both), before anything is written.
CalibrationResult run_calibration(const CalibrationOptions& o, std::ostream& log);

}  // namespace fizzy::experiments
