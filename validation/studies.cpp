#include "validation/studies.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "common/paper.hpp"
#include "common/random.hpp"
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

// ---- VMC statistics on both backends -------------------------------------------------

nlohmann::json run_stats_study(const StatsOptions& o) {
  nlohmann::json j;
  j["trials"] = o.trials;
  j["seed"] = o.seed;
  j["mujoco_options"] = to_json(MujocoOptions{});
  j["analytic_integrator"] = {{"method", to_string(rollout_integrator().method)},
                              {"rk4_step", rollout_integrator().rk4_step}};
  const std::vector<TrialSpec> trials = random_trials(o.seed, o.trials);
  for (const std::string preset : {"original", "optimized"}) {
    const Model model(preset_design(preset));
    std::vector<TrialResult> res[2];
    nlohmann::json rows;
    for (int b = 0; b < 2; ++b) {
      SimulatorOptions so;
      so.backend = b == 0 ? Backend::kAnalytic : Backend::kMujoco;
      EvaluationOptions eo;
      eo.threads = o.threads;
      const auto t0 = std::chrono::steady_clock::now();
      res[b] = run_trials(model, [] { return std::make_unique<VmcController>(); },
                          simulator_factory(so), trials, eo);
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const EvaluationSummary s = summarize(res[b]);
      std::vector<double> times;
      long k = 0;
      for (const auto& r : res[b]) {
        times.push_back(r.time);
        k += r.success;
      }
      const Interval ci = wilson_interval(k, static_cast<long>(times.size()));
      const Interval mci = bootstrap_median_ci(times, o.bootstrap, derive_seed(o.seed, 77 + b));
      nlohmann::json row = to_json(s);
      row["backend"] = to_string(so.backend);
      row["success_ci95"] = {ci.lo, ci.hi};
      row["median_time_ci95"] = {mci.lo, mci.hi};
      row["wall_s"] = wall;
      rows[to_string(so.backend)] = row;
    }
    // Paired comparison: trial i has the same start and target on both backends.
    long n01 = 0, n10 = 0;
    std::vector<double> ta, tm;
    for (std::size_t i = 0; i < trials.size(); ++i) {
      n01 += !res[0][i].success && res[1][i].success;
      n10 += res[0][i].success && !res[1][i].success;
      ta.push_back(res[0][i].time);
      tm.push_back(res[1][i].time);
    }
    const double p = mcnemar_exact_p(n01, n10);
    const Interval dci = paired_bootstrap_median_diff(ta, tm, o.bootstrap, derive_seed(o.seed, 99));
    rows["comparison"] = {
        {"success_only_mujoco", n01},
        {"success_only_analytic", n10},
        {"mcnemar_p", p},
        {"success_difference_significant", p < 0.05},
        {"median_diff_mujoco_minus_analytic_ci95", {dci.lo, dci.hi}},
        {"median_difference_significant", dci.lo > 0 || dci.hi < 0}};
    j["designs"][preset] = rows;
  }
  return j;
}

std::string stats_report(const nlohmann::json& j) {
  std::ostringstream o;
  char buf[320];
  for (const auto& [preset, rows] : j.at("designs").items()) {
    for (const char* b : {"analytic", "mujoco"}) {
      const auto& r = rows.at(b);
      std::snprintf(buf, sizeof buf,
                    "%-9s %-8s success %5.1f%% [%5.1f, %5.1f]  median %5.2f s [%5.2f, %5.2f]  "
                    "flags %4.1f%%  wall %.1f s\n",
                    preset.c_str(), b, 100 * r.at("success_rate").get<double>(),
                    100 * r.at("success_ci95")[0].get<double>(),
                    100 * r.at("success_ci95")[1].get<double>(), r.at("median_time_s").get<double>(),
                    r.at("median_time_ci95")[0].get<double>(), r.at("median_time_ci95")[1].get<double>(),
                    100 * r.at("contact_flag_rate").get<double>(), r.at("wall_s").get<double>());
      o << buf;
    }
    const auto& c = rows.at("comparison");
    std::snprintf(buf, sizeof buf,
                  "%-9s paired: McNemar p = %.3g (%s); median diff CI [%.2f, %.2f] s (%s)\n",
                  preset.c_str(), c.at("mcnemar_p").get<double>(),
                  c.at("success_difference_significant").get<bool>() ? "significant" : "not significant",
                  c.at("median_diff_mujoco_minus_analytic_ci95")[0].get<double>(),
                  c.at("median_diff_mujoco_minus_analytic_ci95")[1].get<double>(),
                  c.at("median_difference_significant").get<bool>() ? "significant" : "not significant");
    o << buf;
  }
  return o.str();
}

// ---- Motor sensitivity (analytic) -----------------------------------------------------

nlohmann::json run_sensitivity_study(const SensitivityOptions& o) {
  nlohmann::json j;
  j["trials"] = o.trials;
  j["seed"] = o.seed;
  const paper::TableIRow& paper_vmc = paper::kTableIOriginalVmc;
  j["paper_original"] = {{"success_rate", paper_vmc.success_rate}, {"median_time_s", paper_vmc.median_time_s}};
  const std::vector<TrialSpec> trials = random_trials(o.seed, o.trials);
  const std::vector<double> taus = {0.05, 0.1, 0.2, 0.4};
  const std::vector<double> speeds = {5.0, 10.0, 20.0, 40.0, 0.0};  // 0: ideal source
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
                                  analytic_simulator(rollout_integrator()), trials, eo);
      const EvaluationSummary s = summarize(res);
      nlohmann::json row = to_json(s);
      row["tau_max"] = tau;
      row["no_load_speed"] = w0 > 0 ? nlohmann::json(w0) : nlohmann::json("ideal");
      const Interval ci = wilson_interval(std::lround(s.success_rate * s.trials), s.trials);
      row["success_ci95"] = {ci.lo, ci.hi};
      // Distance to the paper's row: success-rate gap plus the median gap in units of the
      // 20 s time limit.
      const double dist = std::abs(s.success_rate - paper_vmc.success_rate) +
                          std::abs(s.median_time - paper_vmc.median_time_s) / paper::kTimeLimitS;
      row["distance_to_paper"] = dist;
      if (dist < best) {
        best = dist;
        j["closest_to_paper"] = row;
      }
      j["rows"].push_back(row);
    }
  }
  return j;
}

std::string sensitivity_report(const nlohmann::json& j) {
  std::ostringstream o;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%8s %8s %9s %9s %16s %9s %9s\n", "tau_max", "w0", "success",
                "median_s", "p05-p95 s", "liftoff", "friction");
  o << buf;
  for (const auto& r : j.at("rows")) {
    const std::string w0 = r.at("no_load_speed").is_string() ? "ideal"
                                                              : std::to_string(r.at("no_load_speed").get<double>()).substr(0, 4);
    std::snprintf(buf, sizeof buf, "%8.2f %8s %8.1f%% %9.2f %7.2f-%-8.2f %8.1f%% %8.1f%%\n",
                  r.at("tau_max").get<double>(), w0.c_str(), 100 * r.at("success_rate").get<double>(),
                  r.at("median_time_s").get<double>(), r.at("p05_time_s").get<double>(),
                  r.at("p95_time_s").get<double>(), 100 * r.at("lift_off_rate").get<double>(),
                  100 * r.at("friction_rate").get<double>());
    o << buf;
  }
  const auto& c = j.at("closest_to_paper");
  o << "closest to the paper's 46% / 20 s: tau_max " << c.at("tau_max") << ", no_load_speed "
    << c.at("no_load_speed") << "\n";
  return o.str();
}

}  // namespace fizzy
