#pragma once
// The studies behind `fizzy validate sweep|trajectories|stats|sensitivity`
// (docs/validation.md): the MuJoCo settings sweep, trajectory agreement on identical
// starts, VMC statistics on both backends with confidence intervals, and the motor
// sensitivity of the `original` row. Each returns a typed result; to_json, brief_report
// and write_outputs (its files in an existing folder, written atomically) read it.
#include <cstdint>
#include <filesystem>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/evaluation.hpp"
#include "validation/backend.hpp"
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

// ---- Settings sweep --------------------------------------------------------------------
struct SweepOptions {
  Design design;
  std::uint64_t seed = 1;  // of the random command schedule
  double duration = 5.0;   // s, horizon of each case
};
struct SweepStudy {
  std::vector<SweepRow> rows;  // sweep_variants() x standard_cases()
};
SweepStudy run_sweep_study(const SweepOptions& o);
nlohmann::json to_json(const SweepStudy& s);  // the rows (sweep.json)
void write_sweep_csv(std::ostream& o, const SweepStudy& s);
std::string brief_report(const SweepStudy& s);  // one line a row
void write_outputs(const SweepStudy& s, const std::filesystem::path& out);  // sweep.json, sweep.csv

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
// trajectories.csv, convergence.csv, trajectories.json
void write_outputs(const TrajectoryStudy& s, const std::filesystem::path& out);

// ---- VMC statistics on both backends -------------------------------------------------
struct StatsOptions {
  int trials = 500;
  std::uint64_t seed = 2024;
  int threads = 0;
  int bootstrap = 2000;
  // The analytic side's contact model (`--contact`); MuJoCo's contact is its own.
  ContactModel contact = kTaskContactModel;
};
// One backend's trials of one design.
struct BackendStats {
  Backend backend = Backend::kAnalytic;
  EvaluationSummary summary;
  Interval success_ci95;      // Wilson
  Interval median_time_ci95;  // bootstrap
  double wall_s = 0;
};
// Trial i has the same start and target on both backends: paired tests.
struct PairedStats {
  long success_only_mujoco = 0, success_only_analytic = 0;  // discordant pairs
  double mcnemar_p = 1;
  Interval median_diff_ci95;  // median(MuJoCo) - median(analytic), paired bootstrap, s
  bool success_difference_significant() const { return mcnemar_p < 0.05; }
  bool median_difference_significant() const { return median_diff_ci95.lo > 0 || median_diff_ci95.hi < 0; }
};
struct DesignStats {
  BackendStats analytic, mujoco;
  PairedStats comparison;
};
struct StatsStudy {
  StatsOptions options;
  MujocoOptions mujoco;                          // the MuJoCo backend's settings
  IntegratorOptions analytic;                    // the analytic backend's (rollout_integrator())
  std::map<std::string, DesignStats> designs;    // by preset: original, optimized
};
StatsStudy run_stats_study(const StatsOptions& o);
nlohmann::json to_json(const StatsStudy& s);
std::string brief_report(const StatsStudy& s);  // two backends and the paired line per design
void write_outputs(const StatsStudy& s, const std::filesystem::path& out);  // stats.json

// ---- Motor sensitivity (analytic) -----------------------------------------------------
struct SensitivityOptions {
  int trials = 200;
  std::uint64_t seed = 2024;
  int threads = 0;
  ContactModel contact = kTaskContactModel;  // `--contact`: the analytic contact model
};
struct SensitivityRow {
  double tau_max = 0;             // N m
  double no_load_speed = 0;       // rad/s; 0: the ideal torque source
  EvaluationSummary summary;
  Interval success_ci95;          // Wilson
  // |success - paper's| + |median - paper's| / time limit (Table I, VMC on original)
  double distance_to_paper = 0;
};
struct SensitivityStudy {
  SensitivityOptions options;
  std::vector<SensitivityRow> rows;  // tau_max x no_load_speed
  std::size_t closest = 0;           // the row of least distance_to_paper (the first of ties)
};
SensitivityStudy run_sensitivity_study(const SensitivityOptions& o);
nlohmann::json to_json(const SensitivityStudy& s);
std::string brief_report(const SensitivityStudy& s);  // the table and the closest row
void write_outputs(const SensitivityStudy& s, const std::filesystem::path& out);  // sensitivity.json

}  // namespace fizzy
