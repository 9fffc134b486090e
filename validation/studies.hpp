#pragma once
// The studies behind `fizzy validate trajectories|stats|sensitivity` (docs/validation.md):
// trajectory agreement on identical starts, VMC statistics on both backends with
// confidence intervals, and the motor sensitivity of the `original` row.
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "validation/crossval.hpp"

namespace fizzy {

// ---- Statistics ------------------------------------------------------------------------
struct Interval {
  double lo = 0, hi = 0;
};
// Wilson score interval for k successes in n trials at normal quantile z (1.96: 95%).
Interval wilson_interval(long k, long n, double z = 1.96);
// Percentile bootstrap CI (95%) of the median, B resamples from a seeded stream.
Interval bootstrap_median_ci(const std::vector<double>& x, int B, std::uint64_t seed);
// Paired bootstrap CI (95%) of median(b) - median(a) over trials resampled together.
Interval paired_bootstrap_median_diff(const std::vector<double>& a, const std::vector<double>& b,
                                      int B, std::uint64_t seed);
// Exact two-sided McNemar p-value for n01 and n10 discordant pairs (binomial, p = 1/2).
double mcnemar_exact_p(long n01, long n10);

// ---- Trajectories ----------------------------------------------------------------------
struct CaseComparison {
  std::string name;
  bool flagged_case = false;      // from flagged_cases()
  Trajectory ref, mj;
  TrajectoryError err;
  double first_flag_time = 0;     // analytic lift-off / friction flag (NaN: none)
  double max_error_before_flag = 0;  // max position error over t < first_flag_time, m
};
struct TrajectoryStudy {
  MujocoOptions options;
  std::vector<CaseComparison> cases;
  std::vector<ConvergenceRow> convergence;
};
TrajectoryStudy run_trajectory_study(const Design& design, std::uint64_t seed, double duration,
                                     const MujocoOptions& options);
void write_trajectory_csv(std::ostream& o, const TrajectoryStudy& s);
void write_convergence_csv(std::ostream& o, const TrajectoryStudy& s);
nlohmann::json to_json(const TrajectoryStudy& s);
std::string brief_report(const TrajectoryStudy& s);

// ---- VMC statistics on both backends -------------------------------------------------
struct StatsOptions {
  int trials = 500;
  std::uint64_t seed = 2024;
  int threads = 0;
  int bootstrap = 2000;
};
nlohmann::json run_stats_study(const StatsOptions& o);
std::string stats_report(const nlohmann::json& j);

// ---- Motor sensitivity (analytic) -----------------------------------------------------
struct SensitivityOptions {
  int trials = 200;
  std::uint64_t seed = 2024;
  int threads = 0;
};
nlohmann::json run_sensitivity_study(const SensitivityOptions& o);
std::string sensitivity_report(const nlohmann::json& j);

}  // namespace fizzy
