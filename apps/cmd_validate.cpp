// fizzy validate sweep|trajectories|stats|sensitivity: the MuJoCo cross-validation
// (docs/validation.md). Each writes CSV/JSON into --out for scripts/plot_validation.py.
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <string>

#include "apps/commands.hpp"
#include "common/error.hpp"
#include "common/io.hpp"
#include "dynamics/design.hpp"
#include "validation/crossval.hpp"
#include "validation/studies.hpp"

namespace fizzy::apps {

namespace {

void require_folder(const std::string& out) {
  if (!std::filesystem::is_directory(out)) {
    throw InputError("--out: folder '" + out + "' does not exist");
  }
}

std::string path_in(const std::string& out, const std::string& name) {
  return (std::filesystem::path(out) / name).string();
}

void add_sweep(CLI::App& parent) {
  auto* cmd = parent.add_subcommand("sweep", "MuJoCo settings sweep: slip, energy drift, error vs the exact model, speed");
  struct Args {
    std::string design = "original", out = ".";
    double duration = 5.0;
    std::uint64_t seed = 1;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--design", a->design, "Preset or design JSON file")->capture_default_str();
  cmd->add_option("--duration", a->duration, "Horizon of each case, s")
      ->capture_default_str()->check(CLI::Range(0.1, 60.0));
  cmd->add_option("--seed", a->seed, "Seed of the random command schedule")->capture_default_str();
  cmd->add_option("--out", a->out, "Folder for sweep.csv and sweep.json")->capture_default_str();
  cmd->add_flag("--json", a->json, "Print the rows as JSON");
  cmd->callback([a] {
    require_folder(a->out);
    const Design design = load_design_arg(a->design);
    const std::vector<ValidationCase> cases = standard_cases(design, a->seed, a->duration);
    const auto rows = run_sweep(sweep_variants(), cases);
    nlohmann::json j = nlohmann::json::array();
    for (const auto& r : rows) j.push_back(to_json(r));
    write_json_atomic(path_in(a->out, "sweep.json"), j);
    write_file_atomic(path_in(a->out, "sweep.csv"), [&](std::ostream& o) {
      o << "variant,case,timestep,integrator,cone,condim,impratio,noslip,solref0,solimp0,solimp1,"
           "max_slip,mean_slip,energy_drift,final_pos_err,max_pos_err,max_angle_err,max_phi_err,"
           "steps_per_s,realtime,lift_off\n";
      o.precision(6);
      for (const auto& r : rows) {
        const MujocoOptions& p = r.options;
        o << r.variant << "," << r.case_name << "," << p.timestep << "," << to_string(p.integrator)
          << "," << to_string(p.cone) << "," << p.condim << "," << p.impratio << ","
          << p.noslip_iterations << "," << p.solref[0] << "," << p.solimp[0] << "," << p.solimp[1]
          << "," << r.max_slip << "," << r.mean_slip << "," << r.energy_drift << ","
          << r.final_position_error << "," << r.max_position_error << "," << r.max_angle_error
          << "," << r.max_phi_error << "," << r.steps_per_second << "," << r.realtime_factor
          << "," << (r.lift_off ? 1 : 0) << "\n";
      }
    });
    if (a->json) {
      std::cout << j.dump(2) << "\n";
      return;
    }
    std::cout << std::left << std::setw(26) << "variant" << std::setw(12) << "case" << std::right
              << std::setw(11) << "max_slip" << std::setw(11) << "E_drift" << std::setw(11)
              << "pos_err" << std::setw(11) << "ang_err" << std::setw(11) << "phi_err"
              << std::setw(11) << "steps/s" << "\n";
    for (const auto& r : rows) {
      std::cout << std::left << std::setw(26) << r.variant << std::setw(12) << r.case_name
                << std::right << std::scientific << std::setprecision(2) << std::setw(11)
                << r.max_slip << std::setw(11) << r.energy_drift << std::setw(11)
                << r.max_position_error << std::setw(11) << r.max_angle_error << std::setw(11)
                << r.max_phi_error << std::fixed << std::setprecision(0) << std::setw(11)
                << r.steps_per_second << "\n";
    }
  });
}

void add_trajectories(CLI::App& parent) {
  auto* cmd = parent.add_subcommand("trajectories", "Both backends from identical states: errors vs horizon, flagged cases, analytic convergence");
  struct Args {
    std::string design = "original", out = ".";
    double duration = 10.0;
    std::uint64_t seed = 1;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--design", a->design, "Preset or design JSON file")->capture_default_str();
  cmd->add_option("--duration", a->duration, "Horizon, s")->capture_default_str()->check(CLI::Range(0.1, 60.0));
  cmd->add_option("--seed", a->seed, "Seed of the random command schedule")->capture_default_str();
  cmd->add_option("--out", a->out, "Folder for trajectories.csv, convergence.csv, trajectories.json")
      ->capture_default_str();
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  cmd->callback([a] {
    require_folder(a->out);
    const Design design = load_design_arg(a->design);
    const TrajectoryStudy s = run_trajectory_study(design, a->seed, a->duration, MujocoOptions{});
    write_file_atomic(path_in(a->out, "trajectories.csv"),
                      [&](std::ostream& o) { write_trajectory_csv(o, s); });
    write_file_atomic(path_in(a->out, "convergence.csv"),
                      [&](std::ostream& o) { write_convergence_csv(o, s); });
    const nlohmann::json j = to_json(s);
    write_json_atomic(path_in(a->out, "trajectories.json"), j);
    std::cout << (a->json ? j.dump(2) : brief_report(s)) << "\n";
  });
}

void add_stats(CLI::App& parent) {
  auto* cmd = parent.add_subcommand("stats", "VMC on original and optimized, both backends: success rate and median time with CIs");
  auto a = std::make_shared<StatsOptions>();
  auto out = std::make_shared<std::string>(".");
  auto json = std::make_shared<bool>(false);
  cmd->add_option("--trials", a->trials, "Trials per design and backend")
      ->capture_default_str()->check(CLI::Range(10, 100000));
  cmd->add_option("--seed", a->seed, "Seed of the trial set (shared by both backends)")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Worker threads (0: all cores)")->capture_default_str();
  cmd->add_option("--bootstrap", a->bootstrap, "Bootstrap resamples for the median CI")
      ->capture_default_str()->check(CLI::Range(100, 100000));
  cmd->add_option("--out", *out, "Folder for stats.json")->capture_default_str();
  cmd->add_flag("--json", *json, "Print as JSON");
  cmd->callback([a, out, json] {
    require_folder(*out);
    const nlohmann::json j = run_stats_study(*a);
    write_json_atomic(path_in(*out, "stats.json"), j);
    std::cout << (*json ? j.dump(2) : stats_report(j)) << "\n";
  });
}

void add_sensitivity(CLI::App& parent) {
  auto* cmd = parent.add_subcommand("sensitivity", "VMC on `original` (analytic) across tau_max, no_load_speed and the ideal source");
  auto a = std::make_shared<SensitivityOptions>();
  auto out = std::make_shared<std::string>(".");
  auto json = std::make_shared<bool>(false);
  cmd->add_option("--trials", a->trials, "Trials per motor setting")
      ->capture_default_str()->check(CLI::Range(10, 100000));
  cmd->add_option("--seed", a->seed, "Seed of the trial set")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Worker threads (0: all cores)")->capture_default_str();
  cmd->add_option("--out", *out, "Folder for sensitivity.json / .csv")->capture_default_str();
  cmd->add_flag("--json", *json, "Print as JSON");
  cmd->callback([a, out, json] {
    require_folder(*out);
    const nlohmann::json j = run_sensitivity_study(*a);
    write_json_atomic(path_in(*out, "sensitivity.json"), j);
    std::cout << (*json ? j.dump(2) : sensitivity_report(j)) << "\n";
  });
}

}  // namespace

void add_validate_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("validate", "Cross-validate the analytic model against MuJoCo (docs/validation.md)");
  cmd->require_subcommand(1);
  add_sweep(*cmd);
  add_trajectories(*cmd);
  add_stats(*cmd);
  add_sensitivity(*cmd);
}

}  // namespace fizzy::apps
