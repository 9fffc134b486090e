// fizzy study proxy-fidelity --designs N --ppo-steps S --seed K --out DIR [--resume DIR]
//                            [--trials 500] [--contact rolling|hybrid] [--threads T] [--json] [--no-plot]
// Under `mpirun -n K` the designs are spread over the ranks (experiments/job_pool.hpp).
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "apps/commands.hpp"
#include "common/error.hpp"
#include "common/io.hpp"
#include "dynamics/simulator.hpp"
#include "experiments/job_pool.hpp"
#include "experiments/jobs.hpp"
#include "experiments/proxy_fidelity.hpp"

namespace fizzy::apps {

namespace {

struct StudyArgs {
  experiments::ProxyFidelityOptions o;
  std::string out, resume;
  std::string contact = to_string(kTaskContactModel);
  bool json = false, no_plot = false;
};

void print_summary(const nlohmann::json& r, std::ostream& out) {
  const auto& s = r.at("summary");
  auto ci = [](const nlohmann::json& i) {
    auto f = [](const nlohmann::json& x) { return x.is_null() ? std::string("n/a") : std::to_string(x.get<double>()).substr(0, 6); };
    return f(i.at("estimate")) + " [" + f(i.at("ci95").at(0)) + ", " + f(i.at("ci95").at(1)) + "]";
  };
  const auto& st = r.at("settings");
  out << "proxy fidelity over " << s.at("designs") << " designs (VMC proxy vs PPO score, lower is better"
      << (st.contains("contact") ? ", contact " + st.at("contact").get<std::string>() : std::string()) << ")\n"
      << "  Spearman rho  " << ci(s.at("spearman_proxy_ppo")) << "\n"
      << "  Kendall tau_b " << ci(s.at("kendall_proxy_ppo")) << "\n"
      << "  top " << s.at("top_k") << " overlap " << s.at("top_overlap").get<double>() << " (chance "
      << s.at("top_overlap_chance").get<double>() << ")\n"
      << "  proxy's best " << s.at("proxy_best").get<std::string>() << ": PPO " << s.at("ppo_of_proxy_best").get<double>()
      << " s; PPO's best " << s.at("ppo_best").get<std::string>() << ": " << s.at("best_ppo").get<double>()
      << " s; regret " << s.at("regret_s").get<double>() << " s\n";
}

}  // namespace

void add_study_command(CLI::App& app) {
  auto* study = app.add_subcommand("study", "Studies over many designs (MPI-aware: mpirun -n K fizzy study ...)");
  study->require_subcommand(1);
  auto* cmd = study->add_subcommand(
      "proxy-fidelity", "Is the VMC proxy a faithful stand-in for PPO? Rank agreement over many designs");
  auto a = std::make_shared<StudyArgs>();
  cmd->add_option("--designs", a->o.designs, "Latin-hypercube designs over the Table III box")->capture_default_str();
  cmd->add_option("--path-designs", a->o.path_designs, "Designs along a CMA-ES/VMC search path")->capture_default_str();
  cmd->add_option("--path-population", a->o.path_population, "CMA-ES population of the path search")->capture_default_str();
  cmd->add_option("--path-generations", a->o.path_generations, "CMA-ES generations of the path search")->capture_default_str();
  cmd->add_option("--ppo-steps", a->o.ppo_steps, "PPO training budget per design (steps)")->capture_default_str();
  cmd->add_option("--ppo-envs", a->o.ppo_envs, "PPO vector-environment lanes")->capture_default_str();
  cmd->add_option("--trials", a->o.trials, "Trials of the Table I rows and the PPO score")->capture_default_str();
  cmd->add_option("--proxy-trials", a->o.proxy_trials, "Trials of the VMC proxy (the search's 20)")->capture_default_str();
  cmd->add_option("--bootstrap", a->o.bootstrap, "Bootstrap resamples of the designs")->capture_default_str();
  cmd->add_option("--seed", a->o.seed, "Seed of every random draw")->capture_default_str();
  const CLI::Option* contact_flag =
      cmd->add_option("--contact", a->contact,
                      "Analytic contact model of the proxy, the VMC rows and PPO (hybrid, the task's default | "
                      "rolling; the designs are the same under either; on --resume the study's)")
          ->capture_default_str();
  cmd->add_option("--threads", a->o.threads, "Threads per rank (results do not depend on it)")->capture_default_str();
  cmd->add_option("--out", a->out, "Output folder (created)");
  cmd->add_option("--resume", a->resume, "Continue the study in this folder (finished designs are reused)");
  cmd->add_flag("--json", a->json, "Print result.json's summary as JSON");
  cmd->add_flag("--no-plot", a->no_plot, "Skip the scatter figure");
  cmd->callback([a, contact_flag] {
    namespace fs = std::filesystem;
    if (a->out.empty() && a->resume.empty()) throw InputError("study proxy-fidelity: give --out DIR (or --resume DIR)");
    if (!a->out.empty() && !a->resume.empty() && fs::path(a->out) != fs::path(a->resume)) {
      throw InputError("--out and --resume name different folders; a resume writes into its own folder");
    }
    if (a->o.threads == 0) a->o.threads = 1;
    a->o.contact = parse_contact_model(a->contact);  // InputError naming the allowed values
    std::string why;
    if (!a->o.IsValid(&why)) throw InputError(why);
    const bool resume = !a->resume.empty();
    const fs::path dir = resume ? fs::path(a->resume) : fs::path(a->out);
    // A resume without --contact continues under the study's own model (absent from its
    // settings: rolling, as every study from before the hybrid default), not the new default.
    if (resume && contact_flag->count() == 0 && fs::exists(dir / "study.json")) {
      try {
        const nlohmann::json then = read_json_file(dir / "study.json");
        a->o.contact = recorded_contact(then.at("settings"), "study.json settings");
      } catch (const std::exception&) {
        // unreadable, not a study or a malformed "contact": run_proxy_fidelity refuses it
        // naming the file
      }
    }
    experiments::run_with_ranks(experiments::run_job, [&](experiments::JobPool& pool) {
      const nlohmann::json r = experiments::run_proxy_fidelity(a->o, dir, resume, !a->no_plot, pool, std::cerr);
      if (a->json) {
        std::cout << r.at("summary").dump(2) << "\n";
      } else {
        print_summary(r, std::cout);
      }
    });
  });
}

}  // namespace fizzy::apps
