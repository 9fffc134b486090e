// fizzy train --algorithm ppo|sac --env pendulum|fizzy [--design PRESET|FILE] --steps N
//             [--envs 16] [--seed S] [--threads T] --out DIR [--resume DIR]
//             [--options FILE] [--lr-schedule constant|linear] [--log-every N]
//             [--checkpoint-every N]
//             [--eval-every N --eval-episodes K] [--contact rolling|hybrid] [--no-plot]
#include <iostream>
#include <memory>
#include <string>

#include "apps/commands.hpp"
#include "common/error.hpp"
#include "common/io.hpp"
#include "experiments/figures.hpp"
#include "learning/train.hpp"

namespace fizzy::apps {

void add_train_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("train", "Train a PPO or SAC policy (Pendulum-v1 or the Fizzy goal task)");
  struct Args {
    learning::TrainConfig config;
    std::string out, resume, options_file, lr_schedule;
    bool no_plot = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--algorithm", a->config.algorithm, "ppo or sac")->capture_default_str();
  cmd->add_option("--env", a->config.env, "pendulum or fizzy")->capture_default_str();
  cmd->add_option("--design", a->config.design, "fizzy: preset (original, optimized) or design JSON file")
      ->capture_default_str();
  // At most 1e12 steps (decades at this machine's ~40k steps/s): a larger count is a typo.
  cmd->add_option("--steps", a->config.steps, "Total environment steps (all envs together)")
      ->required()
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000000000}));
  cmd->add_option("--envs", a->config.envs, "Parallel environments (0: fizzy 16; pendulum PPO 4, SAC 1)")
      ->capture_default_str();
  cmd->add_option("--seed", a->config.seed, "Seed of the run")->capture_default_str();
  cmd->add_option("--threads", a->config.threads, "Env-stepping threads (results do not depend on it)")
      ->capture_default_str();
  cmd->add_option("--out", a->out, "Output folder (policy.json, checkpoint.json, progress.csv, training.png)")
      ->required();
  cmd->add_option("--resume", a->resume, "Continue the run saved in this folder (its configuration is kept)");
  cmd->add_option("--options", a->options_file,
                  "JSON file of algorithm options overriding the defaults (SPEC §5 for fizzy)");
  cmd->add_option("--lr-schedule", a->lr_schedule,
                  "PPO learning rate: constant (SB3 default) or linear to 0 at --steps (overrides --options)")
      ->check(CLI::IsMember({"constant", "linear"}));
  cmd->add_option("--log-every", a->config.log_every, "Steps between progress rows (0: automatic)")
      ->capture_default_str();
  cmd->add_option("--checkpoint-every", a->config.checkpoint_every, "Steps between checkpoints (0: at the end)")
      ->capture_default_str();
  cmd->add_option("--eval-every", a->config.eval_every,
                  "Steps between deterministic evaluations (0: none; needs --eval-episodes)")
      ->capture_default_str();
  cmd->add_option("--eval-episodes", a->config.eval_episodes,
                  "Episodes (pendulum) or goal-task trials (fizzy) per evaluation, also run at the end")
      ->capture_default_str();
  cmd->add_option("--contact", a->config.contact,
                  "fizzy: analytic contact model, hybrid (default, the task's) or rolling (docs/dynamics.md §12); "
                  "on --resume the checkpoint's (rolling for a checkpoint from before the option), and another "
                  "is refused");
  cmd->add_option("--constants", a->config.constants,
                  "fizzy: unpublished motor constants of a preset design: spec (default), paper-calibrated "
                  "(docs/calibration.md) or a JSON file; on --resume the checkpoint's, and another is refused");
  cmd->add_flag("--no-plot", a->no_plot, "Do not draw training.png (scripts/plot_training.py)");
  cmd->callback([a] {
    learning::TrainConfig c = a->config;
    c.out = a->out;
    c.resume = a->resume;
    if (!a->options_file.empty()) c.options = read_json_file(a->options_file);
    if (!a->lr_schedule.empty()) {
      if (learning::algorithm_named(c.algorithm) != learning::Algorithm::kPpo) throw InputError("--lr-schedule applies to --algorithm ppo only");
      if (!c.options.is_null() && !c.options.is_object()) {
        throw InputError("--options: '" + a->options_file + "' must hold a JSON object");
      }
      c.options["lr_schedule"] = a->lr_schedule;
    }
    const learning::TrainSummary s = learning::train(c, std::cerr);
    std::cerr << s.BriefReport() << "\n";
    if (!a->no_plot) {
      // The figure is a convenience: a missing matplotlib only warns.
      experiments::draw_figure_or_warn((c.out / "training.png").string(), "plot_training.py",
                                       {(c.out / "progress.csv").string(), "--label", c.algorithm + " " + c.env,
                                        "-o", (c.out / "training.png").string()});
    }
  });
}

}  // namespace fizzy::apps
