// fizzy evaluate --controller vmc|FILE --design PRESET|FILE --trials N --seed S
//                [--backend analytic|mujoco] [--contact rolling|hybrid] [--threads T] [--json]
//                [--trajectories FILE]
//                [--goals K --goal-radius M] [--animation FILE.gif|.mp4 [--animation-trials N]]
// fizzy evaluate --env pendulum --controller FILE --episodes N [--seed S] [--json]
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "apps/commands.hpp"
#include "apps/common_options.hpp"
#include "common/error.hpp"
#include "common/io.hpp"
#include "common/run_clock.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/trajectories.hpp"
#include "controllers/vmc.hpp"
#include "experiments/figures.hpp"
#include "learning/pendulum_eval.hpp"
#include "learning/policy.hpp"
#include "learning/policy_controller.hpp"
#include "validation/backend.hpp"

namespace fizzy::apps {

namespace {
// R,a,b,r for the animation script (SPEC §2 geometry: it draws the axle and the block).
std::string animation_geometry(const Design& d) {
  std::ostringstream o;
  o.precision(9);
  o << d.R << "," << d.a << "," << d.b << "," << d.r;
  return o.str();
}
}  // namespace

void add_evaluate_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("evaluate", "Evaluate a controller on the goal-reaching task (Table I row)");
  struct Args {
    std::string controller = "vmc", design = "original", trajectories, env = "fizzy",
                backend = "analytic", animation, constants = "spec";
    int trials = 500, goals = 0, threads = 0, episodes = 100, animation_trials = 4;
    std::uint64_t seed = 0;
    double goal_radius = 2.0;
    bool json = false;
    VmcArgs vmc;
    RolloutArgs rollout;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--env", a->env, "fizzy (goal task) or pendulum (Pendulum-v1 check of a learner)")
      ->capture_default_str()->check(CLI::IsMember({"fizzy", "pendulum"}));
  cmd->add_option("--controller", a->controller, "vmc, or a trained policy (file or training folder)")
      ->capture_default_str();
  cmd->add_option("--episodes", a->episodes, "Pendulum evaluation episodes")
      ->capture_default_str()->check(CLI::Range(1, 1000000));
  cmd->add_option("--backend", a->backend, "Simulator: analytic (reduced model) or mujoco (reference)")
      ->capture_default_str();
  cmd->add_option("--design", a->design, "Preset (original, optimized) or design JSON file")->capture_default_str();
  cmd->add_option("--trials", a->trials, "Number of trials (per goal with --goals)")
      ->capture_default_str()->check(CLI::Range(1, 10000000));
  cmd->add_option("--seed", a->seed, "Seed of the trial set")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Worker threads (0: all cores)")
      ->capture_default_str()->check(CLI::Range(0, 1024));
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  cmd->add_option("--trajectories", a->trajectories, "Write every trial's full state at every tick as CSV (plot_trajectories.py, fizzy view)");
  cmd->add_option("--animation", a->animation, "With --trajectories: also a short top-view animation of a few trials (.gif or .mp4)");
  cmd->add_option("--animation-trials", a->animation_trials, "Trials in the animation (spread over the goals)")
      ->capture_default_str()->check(CLI::Range(1, 16));
  cmd->add_option("--goals", a->goals, "Fixed goals evenly spaced on a circle (paper Fig. 2: 4, Fig. 5: 8); 0: random targets")
      ->capture_default_str()->check(CLI::Range(0, 64));
  cmd->add_option("--goal-radius", a->goal_radius, "Radius of the fixed goals, m")
      ->capture_default_str()->check(CLI::Range(0.3, 10.0));
  add_vmc_options(*cmd, a->vmc);
  add_rollout_options(*cmd, a->rollout);
  add_constants_option(*cmd, a->constants);
  cmd->callback([a] {
    if (a->env == "pendulum") {
      if (a->controller == "vmc") throw InputError("--env pendulum needs --controller FILE (a trained policy)");
      learning::evaluate_pendulum_command(a->controller, a->episodes, a->seed, a->json, std::cout);
      return;
    }
    if (!a->animation.empty()) {
      if (a->trajectories.empty()) throw InputError("--animation needs --trajectories FILE (the animation is drawn from it)");
      const std::string ext = std::filesystem::path(a->animation).extension().string();
      if (ext != ".gif" && ext != ".mp4") throw InputError("--animation '" + a->animation + "': expected a .gif or .mp4 file");
    }
    const ModelConstants constants = constants_preset(a->constants);
    const Design design = load_design_arg(a->design, constants.motor());
    const Model model(design);
    SimulatorOptions so;
    so.backend = parse_backend(a->backend);
    so.analytic = a->rollout.options();
    check_contact_for_mujoco(so.backend == Backend::kMujoco, a->rollout.contact_flag, a->rollout.contact);
    std::string why;
    if (!so.IsValid(&why)) throw InputError("--backend: " + why);
    // The policy is loaded once and shared read-only by every worker's controller.
    std::unique_ptr<learning::Policy> policy;
    ControllerFactory controllers;
    if (a->controller == "vmc") {
      const VmcOptions vmc = a->vmc.options(constants);
      controllers = [vmc] { return std::make_unique<VmcController>(vmc); };
    } else {
      policy = learning::load_policy(a->controller);
      if (policy->obs_dim() != kObsDim || policy->act_dim() != 1) {
        throw InputError("--controller: '" + a->controller + "' is not a Fizzy policy (env " +
                         policy->env() + ")");
      }
      controllers = learning::policy_controller_factory(*policy);
    }
    EvaluationOptions eo;
    eo.threads = a->threads;
    // Progress at most every 2 s (short runs stay quiet).
    auto last = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
    eo.progress = [last](long done, long n) {
      const auto now = std::chrono::steady_clock::now();
      if (now - *last > std::chrono::seconds(2)) {
        *last = now;
        std::cerr << "evaluate: " << done << "/" << n << " trials\n";
      }
    };
    const std::vector<TrialSpec> trials =
        a->goals > 0 ? fixed_goal_trials(a->seed, a->goals, a->trials, a->goal_radius)
                     : random_trials(a->seed, a->trials);
    // Full states for --trajectories, through the per-tick observer.
    std::unique_ptr<TrajectoryRecorder> recorder;
    if (!a->trajectories.empty()) {
      const ContactModel contact = so.backend == Backend::kAnalytic ? so.analytic.contact : ContactModel::kRolling;
      recorder = std::make_unique<TrajectoryRecorder>(model, eo.task, trials, contact);
      eo.on_tick = recorder->observer();
    }
    const auto t0 = std::chrono::steady_clock::now();
    const auto results = run_trials(model, controllers, simulator_factory(so), trials, eo);
    const double wall = seconds_since(t0);
    const EvaluationSummary s = summarize(results);
    if (!a->trajectories.empty()) {
      write_file_atomic(a->trajectories, [&](std::ostream& o) {
        write_trajectories_csv(o, model, results, *recorder, eo.task.control_dt);
      });
      if (!a->animation.empty()) {
        experiments::draw_figure_or_warn("animation " + a->animation, "animate_trajectories.py",
                                         {a->trajectories, "--out", a->animation, "--trials",
                                          std::to_string(a->animation_trials), "--title",
                                          a->controller + " on " + a->design, "--geometry",
                                          animation_geometry(design)});
      }
    }
    std::cerr << "evaluate: " << s.trials << " trials in " << wall << " s wall\n";
    if (a->json) {
      nlohmann::json j = to_json(s);
      j["controller"] = a->controller;
      j["design"] = design_to_json(design);
      j["seed"] = a->seed;
      j["backend"] = a->backend;
      // The --constants preset's five values (the design above holds the motor used: a
      // design file's own motor fields win; for VMC an explicit --vmc-* flag wins).
      j["constants"] = constants.ToJson();
      if (so.backend == Backend::kAnalytic) j["contact"] = to_string(so.analytic.contact);
      std::cout << j.dump(2) << "\n";
    } else {
      std::cout << a->controller << " on " << a->design << ": " << table_row(s)
                << (s.has_modes ? "  (left rolling in " : "  (contact flags in ")
                << 100.0 * s.contact_flag_rate << "% of trials)\n";
      if (s.has_modes) std::cout << "  " << mode_row(s) << "\n";
    }
  });
}

}  // namespace fizzy::apps
