// fizzy validate sweep|trajectories|stats|sensitivity: the MuJoCo cross-validation
// (docs/validation.md). Each writes CSV/JSON into --out for scripts/plot_validation.py.
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "apps/commands.hpp"
#include "apps/common_options.hpp"
#include "common/error.hpp"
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
    SweepOptions o;
    o.design = load_design_arg(a->design);
    o.seed = a->seed;
    o.duration = a->duration;
    const SweepStudy s = run_sweep_study(o);
    write_outputs(s, a->out);
    std::cout << (a->json ? to_json(s).dump(2) + "\n" : brief_report(s));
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
    write_outputs(s, a->out);
    std::cout << (a->json ? to_json(s).dump(2) : brief_report(s)) << "\n";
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
  auto contact = std::make_shared<std::string>(to_string(a->contact));
  add_contact_option(*cmd, *contact);
  cmd->add_flag("--json", *json, "Print as JSON");
  cmd->callback([a, out, json, contact] {
    a->contact = parse_contact_model(*contact);  // before anything is written
    require_folder(*out);
    const StatsStudy s = run_stats_study(*a);
    write_outputs(s, *out);
    std::cout << (*json ? to_json(s).dump(2) : brief_report(s)) << "\n";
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
  cmd->add_option("--out", *out, "Folder for sensitivity.json")->capture_default_str();
  auto contact = std::make_shared<std::string>(to_string(a->contact));
  add_contact_option(*cmd, *contact);
  cmd->add_flag("--json", *json, "Print as JSON");
  cmd->callback([a, out, json, contact] {
    a->contact = parse_contact_model(*contact);  // before anything is written
    require_folder(*out);
    const SensitivityStudy s = run_sensitivity_study(*a);
    write_outputs(s, *out);
    std::cout << (*json ? to_json(s).dump(2) : brief_report(s)) << "\n";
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
