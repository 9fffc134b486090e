#include "validation/studies.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <sstream>

#include "common/io.hpp"
#include "common/paper.hpp"
#include "common/random.hpp"
#include "common/run_clock.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"
#include "validation/backend.hpp"

namespace fizzy {

// ---- Statistics ------------------------------------------------------------------------

Interval wilson_interval(long k, long n, double z) {
  if (n <= 0) return {0, 1};
  const double p = static_cast<double>(k) / n, z2 = z * z, nn = static_cast<double>(n);
  const double centre = (p + z2 / (2 * nn)) / (1 + z2 / nn);
  const double half = z / (1 + z2 / nn) * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn));
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

namespace {
double median_of(std::vector<double> v) { return percentile(std::move(v), 50.0); }
Interval quantile_interval(std::vector<double> stats) {
  return {percentile(stats, 2.5), percentile(stats, 97.5)};
}
}  // namespace

Interval bootstrap_median_ci(const std::vector<double>& x, int B, std::uint64_t seed) {
  Rng rng(seed);
  const std::size_t n = x.size();
  std::vector<double> meds, res(n);
  for (int b = 0; b < B; ++b) {
    for (std::size_t i = 0; i < n; ++i) res[i] = x[static_cast<std::size_t>(rng.uniform() * n)];
    meds.push_back(median_of(res));
  }
  return quantile_interval(meds);
}

Interval paired_bootstrap_median_diff(const std::vector<double>& a, const std::vector<double>& b,
                                      int B, std::uint64_t seed) {
  Rng rng(seed);
  const std::size_t n = std::min(a.size(), b.size());
  std::vector<double> diffs, ra(n), rb(n);
  for (int k = 0; k < B; ++k) {
    for (std::size_t i = 0; i < n; ++i) {
      const auto j = static_cast<std::size_t>(rng.uniform() * n);
      ra[i] = a[j];
      rb[i] = b[j];
    }
    diffs.push_back(median_of(rb) - median_of(ra));
  }
  return quantile_interval(diffs);
}

double mcnemar_exact_p(long n01, long n10) {
  const long n = n01 + n10;
  if (n == 0) return 1.0;
  const long k = std::min(n01, n10);
  double tail = 0.0;
  for (long i = 0; i <= k; ++i) {
    tail += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) -
                     n * std::log(2.0));
  }
  return std::min(1.0, 2.0 * tail);
}

// ---- Settings sweep --------------------------------------------------------------------

SweepStudy run_sweep_study(const SweepOptions& o) {
  return {run_sweep(sweep_variants(), standard_cases(o.design, o.seed, o.duration))};
}

nlohmann::json to_json(const SweepStudy& s) {
  nlohmann::json j = nlohmann::json::array();
  for (const SweepRow& r : s.rows) j.push_back(to_json(r));
  return j;
}

void write_sweep_csv(std::ostream& o, const SweepStudy& s) {
  o << "variant,case,timestep,integrator,cone,condim,impratio,noslip,solref0,solimp0,solimp1,"
       "max_slip,mean_slip,energy_drift,final_pos_err,max_pos_err,max_angle_err,max_phi_err,"
       "steps_per_s,realtime,lift_off\n";
  o.precision(6);
  for (const SweepRow& r : s.rows) {
    const MujocoOptions& p = r.options;
    o << r.variant << "," << r.case_name << "," << p.timestep << "," << to_string(p.integrator)
      << "," << to_string(p.cone) << "," << p.condim << "," << p.impratio << ","
      << p.noslip_iterations << "," << p.solref[0] << "," << p.solimp[0] << "," << p.solimp[1]
      << "," << r.max_slip << "," << r.mean_slip << "," << r.energy_drift << ","
      << r.final_position_error << "," << r.max_position_error << "," << r.max_angle_error
      << "," << r.max_phi_error << "," << r.steps_per_second << "," << r.realtime_factor
      << "," << (r.lift_off ? 1 : 0) << "\n";
  }
}

std::string brief_report(const SweepStudy& s) {
  std::ostringstream o;
  o << std::left << std::setw(26) << "variant" << std::setw(12) << "case" << std::right
    << std::setw(11) << "max_slip" << std::setw(11) << "E_drift" << std::setw(11) << "pos_err"
    << std::setw(11) << "ang_err" << std::setw(11) << "phi_err" << std::setw(11) << "steps/s"
    << "\n";
  for (const SweepRow& r : s.rows) {
    o << std::left << std::setw(26) << r.variant << std::setw(12) << r.case_name << std::right
      << std::scientific << std::setprecision(2) << std::setw(11) << r.max_slip << std::setw(11)
      << r.energy_drift << std::setw(11) << r.max_position_error << std::setw(11)
      << r.max_angle_error << std::setw(11) << r.max_phi_error << std::fixed
      << std::setprecision(0) << std::setw(11) << r.steps_per_second << "\n";
  }
  return o.str();
}

void write_outputs(const SweepStudy& s, const std::filesystem::path& out) {
  write_json_atomic(out / "sweep.json", to_json(s));
  write_file_atomic(out / "sweep.csv", [&](std::ostream& o) { write_sweep_csv(o, s); });
}

// ---- Trajectories ----------------------------------------------------------------------

TrajectoryStudy run_trajectory_study(const Design& design, std::uint64_t seed, double duration,
                                     const MujocoOptions& options) {
  TrajectoryStudy s;
  s.options = options;
  auto run = [&](const std::vector<ValidationCase>& cases, bool flagged) {
    for (const ValidationCase& c : cases) {
      const Model model(c.design);
      Integrator ref_sim(model, reference_integrator());
      MujocoBall mj(model, options);
      CaseComparison cc;
      cc.name = c.name;
      cc.flagged_case = flagged;
      cc.ref = run_case(ref_sim, c);
      cc.mj = run_case(mj, c);
      cc.err = compare(cc.ref, cc.mj);
      const ContactEvents& ev = cc.ref.events;
      double tf = std::numeric_limits<double>::quiet_NaN();
      if (ev.lift_off) tf = ev.lift_off_time;
      if (ev.friction_exceeded) tf = std::isnan(tf) ? ev.friction_time : std::min(tf, ev.friction_time);
      cc.first_flag_time = tf;
      for (std::size_t i = 0; i < cc.err.t.size(); ++i) {
        if (std::isnan(tf) || cc.err.t[i] < tf) {
          cc.max_error_before_flag = std::max(cc.max_error_before_flag, cc.err.position[i]);
        }
      }
      s.cases.push_back(std::move(cc));
    }
  };
  run(standard_cases(design, seed, duration), false);
  run(flagged_cases(design, seed, duration), true);
  std::vector<ValidationCase> conv = standard_cases(design, seed, duration);
  s.convergence = analytic_convergence(conv);
  return s;
}

void write_trajectory_csv(std::ostream& o, const TrajectoryStudy& s) {
  o << "case,flagged_case,t,pos_err,angle_err,phi_err,ref_x,ref_y,mj_x,mj_y,mj_slip,mj_hop,"
       "ref_energy,mj_energy\n";
  o.precision(9);
  for (const CaseComparison& c : s.cases) {
    for (std::size_t i = 0; i < c.err.t.size(); ++i) {
      o << c.name << "," << (c.flagged_case ? 1 : 0) << "," << c.err.t[i] << ","
        << c.err.position[i] << "," << c.err.angle[i] << "," << c.err.phi[i] << ","
        << c.ref.x[i][kX] << "," << c.ref.x[i][kY] << "," << c.mj.x[i][kX] << ","
        << c.mj.x[i][kY] << "," << c.mj.slip[i] << "," << c.mj.hop[i] << "," << c.ref.energy[i]
        << "," << c.mj.energy[i] << "\n";
    }
  }
}

void write_convergence_csv(std::ostream& o, const TrajectoryStudy& s) {
  o << "case,method,rtol,step,max_pos_err,max_angle_err,realtime\n";
  o.precision(6);
  for (const ConvergenceRow& r : s.convergence) {
    o << r.case_name << "," << r.method << "," << r.rtol << "," << r.step << ","
      << r.max_position_error << "," << r.max_angle_error << "," << r.realtime_factor << "\n";
  }
}

namespace {
nlohmann::json num(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(); }
nlohmann::json events_json(const ContactEvents& e) {
  return {{"lift_off", e.lift_off},           {"lift_off_time", num(e.lift_off_time)},
          {"friction_exceeded", e.friction_exceeded}, {"friction_time", num(e.friction_time)},
          {"min_normal", num(e.min_normal)}, {"max_friction_ratio", num(e.max_friction_ratio)}};
}
}  // namespace

nlohmann::json to_json(const TrajectoryStudy& s) {
  nlohmann::json j;
  j["mujoco_options"] = to_json(s.options);
  j["reference"] = {{"method", "adams"},
                    {"rtol", reference_integrator().rtol},
                    {"atol", reference_integrator().atol}};
  for (const CaseComparison& c : s.cases) {
    j["cases"].push_back(
        {{"case", c.name},
         {"flagged_case", c.flagged_case},
         {"final_position_error_m", c.err.final_position()},
         {"max_position_error_m", c.err.max_position()},
         {"max_angle_error_rad", c.err.max_angle()},
         {"max_phi_error_rad", c.err.max_phi()},
         {"analytic_first_flag_time_s", num(c.first_flag_time)},
         {"max_position_error_before_flag_m", c.max_error_before_flag},
         {"analytic_events", events_json(c.ref.events)},
         {"mujoco_events", events_json(c.mj.events)},
         {"mujoco_max_slip_m_s", c.mj.mj_stats.max_slip_speed},
         {"mujoco_slip_distance_m", c.mj.mj_stats.slip_distance},
         {"mujoco_max_hop_m", c.mj.mj_stats.max_hop},
         {"mujoco_airborne_s", c.mj.mj_stats.airborne_time},
         {"analytic_realtime", c.ref.wall_seconds > 0 ? c.ref.t.back() / c.ref.wall_seconds : 0},
         {"mujoco_realtime", c.mj.wall_seconds > 0 ? c.mj.t.back() / c.mj.wall_seconds : 0}});
  }
  for (const ConvergenceRow& r : s.convergence) {
    j["convergence"].push_back({{"case", r.case_name},
                                {"method", r.method},
                                {"max_position_error_m", r.max_position_error},
                                {"max_angle_error_rad", r.max_angle_error},
                                {"realtime", r.realtime_factor}});
  }
  return j;
}

std::string brief_report(const TrajectoryStudy& s) {
  std::ostringstream o;
  o << "MuJoCo: " << options_summary(s.options) << "\n";
  char buf[320];
  std::snprintf(buf, sizeof buf, "%-16s %10s %10s %10s %10s %9s %10s %10s %8s\n", "case",
                "pos_err_m", "angle_rad", "phi_rad", "flag_t_s", "err<flag", "mj_slip", "mj_hop",
                "mj_liftoff");
  o << buf;
  for (const CaseComparison& c : s.cases) {
    std::snprintf(buf, sizeof buf, "%-16s %10.2e %10.2e %10.2e %10.3f %9.2e %10.2e %10.2e %8s\n",
                  c.name.c_str(), c.err.max_position(), c.err.max_angle(), c.err.max_phi(),
                  c.first_flag_time, c.max_error_before_flag, c.mj.mj_stats.max_slip_speed,
                  c.mj.mj_stats.max_hop, c.mj.events.lift_off ? "yes" : "no");
    o << buf;
  }
  return o.str();
}

void write_outputs(const TrajectoryStudy& s, const std::filesystem::path& out) {
  write_file_atomic(out / "trajectories.csv", [&](std::ostream& o) { write_trajectory_csv(o, s); });
  write_file_atomic(out / "convergence.csv", [&](std::ostream& o) { write_convergence_csv(o, s); });
  write_json_atomic(out / "trajectories.json", to_json(s));
}

// ---- VMC statistics on both backends -------------------------------------------------

StatsStudy run_stats_study(const StatsOptions& o) {
  StatsStudy study;
  study.options = o;
  study.analytic = rollout_integrator();
  study.analytic.contact = o.contact;
  const std::vector<TrialSpec> trials = random_trials(o.seed, o.trials);
  for (const std::string preset : {"original", "optimized"}) {
    const Model model(preset_design(preset));
    std::vector<TrialResult> res[2];
    DesignStats& d = study.designs[preset];
    for (int b = 0; b < 2; ++b) {
      SimulatorOptions so;
      so.backend = b == 0 ? Backend::kAnalytic : Backend::kMujoco;
      so.mujoco = study.mujoco;
      so.analytic = study.analytic;
      EvaluationOptions eo;
      eo.threads = o.threads;
      const auto t0 = std::chrono::steady_clock::now();
      res[b] = run_trials(model, [] { return std::make_unique<VmcController>(); },
                          simulator_factory(so), trials, eo);
      BackendStats& bs = b == 0 ? d.analytic : d.mujoco;
      bs.backend = so.backend;
      bs.wall_s = seconds_since(t0);
      bs.summary = summarize(res[b]);
      std::vector<double> times;
      long k = 0;
      for (const auto& r : res[b]) {
        times.push_back(r.time);
        k += r.success;
      }
      bs.success_ci95 = wilson_interval(k, static_cast<long>(times.size()));
      bs.median_time_ci95 = bootstrap_median_ci(times, o.bootstrap, derive_seed(o.seed, 77 + b));
    }
    // Paired comparison: trial i has the same start and target on both backends.
    std::vector<double> ta, tm;
    for (std::size_t i = 0; i < trials.size(); ++i) {
      d.comparison.success_only_mujoco += !res[0][i].success && res[1][i].success;
      d.comparison.success_only_analytic += res[0][i].success && !res[1][i].success;
      ta.push_back(res[0][i].time);
      tm.push_back(res[1][i].time);
    }
    d.comparison.mcnemar_p = mcnemar_exact_p(d.comparison.success_only_mujoco, d.comparison.success_only_analytic);
    d.comparison.median_diff_ci95 = paired_bootstrap_median_diff(ta, tm, o.bootstrap, derive_seed(o.seed, 99));
  }
  return study;
}

namespace {
nlohmann::json interval_json(const Interval& i) { return {i.lo, i.hi}; }
nlohmann::json backend_json(const BackendStats& b) {
  nlohmann::json row = to_json(b.summary);
  row["backend"] = to_string(b.backend);
  row["success_ci95"] = interval_json(b.success_ci95);
  row["median_time_ci95"] = interval_json(b.median_time_ci95);
  row["wall_s"] = b.wall_s;
  return row;
}
}  // namespace

nlohmann::json to_json(const StatsStudy& s) {
  nlohmann::json j;
  j["trials"] = s.options.trials;
  j["seed"] = s.options.seed;
  j["mujoco_options"] = to_json(s.mujoco);
  j["analytic_integrator"] = {{"method", to_string(s.analytic.method)},
                              {"rk4_step", s.analytic.rk4_step},
                              {"contact", to_string(s.analytic.contact)}};
  for (const auto& [preset, d] : s.designs) {
    const PairedStats& c = d.comparison;
    j["designs"][preset] = {
        {"analytic", backend_json(d.analytic)},
        {"mujoco", backend_json(d.mujoco)},
        {"comparison",
         {{"success_only_mujoco", c.success_only_mujoco},
          {"success_only_analytic", c.success_only_analytic},
          {"mcnemar_p", c.mcnemar_p},
          {"success_difference_significant", c.success_difference_significant()},
          {"median_diff_mujoco_minus_analytic_ci95", interval_json(c.median_diff_ci95)},
          {"median_difference_significant", c.median_difference_significant()}}}};
  }
  return j;
}

std::string brief_report(const StatsStudy& s) {
  std::ostringstream o;
  char buf[320];
  for (const auto& [preset, d] : s.designs) {  // in name order
    for (const BackendStats* b : {&d.analytic, &d.mujoco}) {
      std::snprintf(buf, sizeof buf,
                    "%-9s %-8s success %5.1f%% [%5.1f, %5.1f]  median %5.2f s [%5.2f, %5.2f]  "
                    "flags %4.1f%%  wall %.1f s\n",
                    preset.c_str(), to_string(b->backend).c_str(), 100 * b->summary.success_rate,
                    100 * b->success_ci95.lo, 100 * b->success_ci95.hi, b->summary.median_time,
                    b->median_time_ci95.lo, b->median_time_ci95.hi, 100 * b->summary.contact_flag_rate,
                    b->wall_s);
      o << buf;
    }
    const PairedStats& c = d.comparison;
    std::snprintf(buf, sizeof buf,
                  "%-9s paired: McNemar p = %.3g (%s); median diff CI [%.2f, %.2f] s (%s)\n",
                  preset.c_str(), c.mcnemar_p,
                  c.success_difference_significant() ? "significant" : "not significant",
                  c.median_diff_ci95.lo, c.median_diff_ci95.hi,
                  c.median_difference_significant() ? "significant" : "not significant");
    o << buf;
  }
  return o.str();
}

void write_outputs(const StatsStudy& s, const std::filesystem::path& out) {
  write_json_atomic(out / "stats.json", to_json(s));
}

// ---- Motor sensitivity (analytic) -----------------------------------------------------

SensitivityStudy run_sensitivity_study(const SensitivityOptions& o) {
  SensitivityStudy study;
  study.options = o;
  const paper::TableIRow& paper_vmc = paper::kTableIOriginalVmc;
  const std::vector<TrialSpec> trials = random_trials(o.seed, o.trials);
  const std::vector<double> taus = {0.05, 0.1, 0.2, 0.4};
  const std::vector<double> speeds = {5.0, 10.0, 20.0, 40.0, 0.0};  // 0: ideal source
  IntegratorOptions integrator = rollout_integrator();
  integrator.contact = o.contact;
  double best = std::numeric_limits<double>::infinity();
  for (double tau : taus) {
    for (double w0 : speeds) {
      Design d = preset_design("original");
      d.tau_max = tau;
      if (w0 > 0) {
        d.no_load_speed = w0;
      } else {
        d.no_load_speed.reset();
      }
      const Model model(d);
      EvaluationOptions eo;
      eo.threads = o.threads;
      const auto res = run_trials(model, [] { return std::make_unique<VmcController>(); },
                                  analytic_simulator(integrator), trials, eo);
      SensitivityRow row;
      row.tau_max = tau;
      row.no_load_speed = w0;
      row.summary = summarize(res);
      const EvaluationSummary& s = row.summary;
      row.success_ci95 = wilson_interval(std::lround(s.success_rate * s.trials), s.trials);
      // Distance to the paper's row: success-rate gap plus the median gap in units of the
      // 20 s time limit.
      row.distance_to_paper = std::abs(s.success_rate - paper_vmc.success_rate) +
                              std::abs(s.median_time - paper_vmc.median_time_s) / paper::kTimeLimitS;
      if (row.distance_to_paper < best) {
        best = row.distance_to_paper;
        study.closest = study.rows.size();
      }
      study.rows.push_back(row);
    }
  }
  return study;
}

namespace {
// The JSON's no_load_speed: the number, or "ideal" for the ideal source.
nlohmann::json no_load_speed_json(double w0) { return w0 > 0 ? nlohmann::json(w0) : nlohmann::json("ideal"); }
nlohmann::json sensitivity_row_json(const SensitivityRow& r) {
  nlohmann::json row = to_json(r.summary);
  row["tau_max"] = r.tau_max;
  row["no_load_speed"] = no_load_speed_json(r.no_load_speed);
  row["success_ci95"] = interval_json(r.success_ci95);
  row["distance_to_paper"] = r.distance_to_paper;
  return row;
}
}  // namespace

nlohmann::json to_json(const SensitivityStudy& s) {
  nlohmann::json j;
  j["trials"] = s.options.trials;
  j["seed"] = s.options.seed;
  j["contact"] = to_string(s.options.contact);
  const paper::TableIRow& paper_vmc = paper::kTableIOriginalVmc;
  j["paper_original"] = {{"success_rate", paper_vmc.success_rate}, {"median_time_s", paper_vmc.median_time_s}};
  for (const SensitivityRow& r : s.rows) j["rows"].push_back(sensitivity_row_json(r));
  if (!s.rows.empty()) j["closest_to_paper"] = sensitivity_row_json(s.rows[s.closest]);
  return j;
}

std::string brief_report(const SensitivityStudy& s) {
  std::ostringstream o;
  char buf[256];
  o << "contact model: " << to_string(s.options.contact) << "\n";
  std::snprintf(buf, sizeof buf, "%8s %8s %9s %9s %16s %9s %9s\n", "tau_max", "w0", "success",
                "median_s", "p05-p95 s", "liftoff", "friction");
  o << buf;
  for (const SensitivityRow& r : s.rows) {
    const std::string w0 = r.no_load_speed > 0 ? std::to_string(r.no_load_speed).substr(0, 4) : "ideal";
    const EvaluationSummary& e = r.summary;
    std::snprintf(buf, sizeof buf, "%8.2f %8s %8.1f%% %9.2f %7.2f-%-8.2f %8.1f%% %8.1f%%\n",
                  r.tau_max, w0.c_str(), 100 * e.success_rate, e.median_time, e.p05_time,
                  e.p95_time, 100 * e.lift_off_rate, 100 * e.friction_rate);
    o << buf;
  }
  if (!s.rows.empty()) {
    const SensitivityRow& c = s.rows[s.closest];
    // (the values as the JSON writes them: 0.05, 40.0, "ideal")
    o << "closest to the paper's 46% / 20 s: tau_max " << nlohmann::json(c.tau_max) << ", no_load_speed "
      << no_load_speed_json(c.no_load_speed) << "\n";
  }
  return o.str();
}

void write_outputs(const SensitivityStudy& s, const std::filesystem::path& out) {
  write_json_atomic(out / "sensitivity.json", to_json(s));
}

}  // namespace fizzy
