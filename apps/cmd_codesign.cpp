// fizzy codesign --route proxy|learner --budget quick|full --seed S --out DIR [--threads T]
//                [--contact rolling|hybrid] [size overrides] [--json]
// fizzy codesign --resume DIR [same flags, which must agree with the run's]
//
// Co-design of body and controller, either route end to end, then a fresh PPO on the found
// design and 500-trial rows (issue 12 §4). The run itself is experiments/codesign.hpp; this
// file parses the flags into its options.
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "apps/commands.hpp"
#include "apps/common_options.hpp"
#include "common/error.hpp"
#include "experiments/codesign.hpp"

namespace fizzy::apps {

void add_codesign_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "codesign", "Co-design body and controller: CMA-ES over the VMC proxy, or one design-conditioned PPO");
  struct Args {
    std::string route, budget, out, resume, contact = to_string(kTaskContactModel);
    std::optional<std::uint64_t> seed;
    int threads = 1;
    std::optional<int> population, generations, proxy_trials, envs, eval_trials, segment_iterations;
    std::optional<std::int64_t> conditioned_steps, ppo_steps;
    int stop_after = 0;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--route", a->route, "proxy (CMA-ES over the VMC proxy) or learner (design-conditioned PPO)")
      ->check(CLI::IsMember({"proxy", "learner"}));
  cmd->add_option("--budget", a->budget, "quick (<= 30 min per route on 2 cores) or full (the paper's sizes)")
      ->check(CLI::IsMember({"quick", "full"}));
  cmd->add_option("--seed", a->seed, "Seed of every random draw (default 0)");
  cmd->add_option("--out", a->out, "Output folder (created; must not hold a run)");
  cmd->add_option("--resume", a->resume, "Continue the run in this folder (its settings are kept)");
  CLI::Option* contact = add_contact_option(*cmd, a->contact);
  contact->description(contact->get_description() + "; on --resume the run's own (rolling if it names none)");
  cmd->add_option("--threads", a->threads, "Worker threads (results do not depend on it)")
      ->capture_default_str()->check(CLI::Range(1, 1024));
  cmd->add_option("--population", a->population, "proxy: CMA-ES population")->check(CLI::Range(4, 100000));
  cmd->add_option("--generations", a->generations, "proxy: CMA-ES generations")->check(CLI::Range(1, 100000));
  cmd->add_option("--proxy-trials", a->proxy_trials, "proxy: VMC trials per design")->check(CLI::Range(1, 100000));
  cmd->add_option("--conditioned-steps", a->conditioned_steps, "learner: design-conditioned PPO steps")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000000000}));
  cmd->add_option("--ppo-steps", a->ppo_steps, "Fresh PPO steps on the found design")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000000000}));
  cmd->add_option("--envs", a->envs, "Vector-environment lanes")->check(CLI::Range(1, 4096));
  cmd->add_option("--eval-trials", a->eval_trials, "Trials of the Table I rows")->check(CLI::Range(1, 1000000));
  cmd->add_option("--segment-iterations", a->segment_iterations, "learner: PPO iterations between checkpoints")
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--stop-after", a->stop_after, "Stop after this many generations/segments, as if killed (testing)")
      ->check(CLI::Range(0, 1000000));
  cmd->add_flag("--json", a->json, "Print result.json");
  cmd->callback([a, cmd, contact] {
    namespace fs = std::filesystem;
    const auto given = [&](const char* f) { return cmd->count(f) > 0; };
    experiments::CodesignOptions o;
    if (!a->resume.empty()) {
      if (!a->out.empty() && fs::path(a->out) != fs::path(a->resume)) {
        throw InputError("--out and --resume name different folders; a resume writes into its own folder");
      }
      o = experiments::codesign_options_from_run(a->resume);
    } else {
      if (a->out.empty()) throw InputError("codesign: give --out DIR (or --resume DIR)");
      if (a->route.empty()) throw InputError("codesign: give --route proxy|learner");
      o.out = a->out;
      o.budget_name = a->budget.empty() ? "quick" : a->budget;
      o.budget = experiments::codesign_budget(o.budget_name);
    }
    // Flags override; on a resume run_codesign names any that differ from the run's settings.
    if (!a->route.empty()) o.route = a->route;
    if (!a->budget.empty() && a->budget != o.budget_name) {
      o.budget_name = a->budget;
      o.budget = experiments::codesign_budget(a->budget);
    }
    if (a->seed) o.seed = *a->seed;
    // A new run: the flag or the task's default; a resume: the run's model unless the flag
    // is given (run_codesign then refuses another one, naming both).
    if (a->resume.empty() || contact->count() > 0) o.contact = parse_contact_model(a->contact);
    experiments::CodesignBudget& b = o.budget;
    if (a->population) b.population = *a->population;
    if (a->generations) b.generations = *a->generations;
    if (a->proxy_trials) b.proxy_trials = *a->proxy_trials;
    if (a->conditioned_steps) b.conditioned_steps = *a->conditioned_steps;
    if (a->ppo_steps) b.ppo_steps = *a->ppo_steps;
    if (a->envs) b.envs = *a->envs;
    if (a->eval_trials) b.eval_trials = *a->eval_trials;
    if (a->segment_iterations) o.segment_iterations = *a->segment_iterations;
    const bool learner_only = given("--conditioned-steps") || given("--segment-iterations");
    const bool proxy_only = given("--population") || given("--generations") || given("--proxy-trials");
    if (o.route == "proxy" && learner_only) {
      throw InputError(std::string(given("--conditioned-steps") ? "--conditioned-steps" : "--segment-iterations") +
                       " applies to --route learner only");
    }
    if (o.route == "learner" && proxy_only) {
      throw InputError(std::string(given("--population") ? "--population"
                                   : given("--generations") ? "--generations"
                                                            : "--proxy-trials") +
                       " applies to --route proxy only");
    }
    o.threads = a->threads;
    o.stop_after_segments = a->stop_after;
    const nlohmann::json r = experiments::run_codesign(o, std::cerr);
    if (a->json) {
      std::cout << r.dump(2) << "\n";
    } else {
      std::cout << experiments::codesign_report(r);
    }
  });
}

}  // namespace fizzy::apps
