// fizzy singularity [--design D]... --trials N --seed S [--threads T] --out DIR [--json]
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "apps/commands.hpp"
#include "apps/common_options.hpp"
#include "common/io.hpp"
#include "controllers/singularity.hpp"
#include "experiments/figures.hpp"

namespace fizzy::apps {

namespace {
void write_trials_csv(std::ostream& o, const SingularityRun& r) {
  o << "trial,initial_abs_s,success,time,ticks,singular_ticks,entries,escapes,stuck_at_end\n";
  for (std::size_t i = 0; i < r.trials.size(); ++i) {
    const auto& t = r.trials[i];
    o << i << "," << t.initial_abs_s << "," << t.success << "," << t.time << "," << t.ticks << ","
      << t.singular_ticks << "," << t.entries << "," << t.escapes << "," << t.stuck_at_end << "\n";
  }
}
}  // namespace

void add_singularity_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("singularity",
                                 "Study singular configurations (axle aligned with the goal) under VMC");
  struct Args {
    std::vector<std::string> designs = {"original", "optimized"};
    std::string out;
    bool json = false;
    SingularityOptions o;
    VmcArgs vmc;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--design", a->designs, "Presets or design files (repeatable)")->capture_default_str();
  cmd->add_option("--trials", a->o.trials, "Trials per design and setting")
      ->capture_default_str()->check(CLI::Range(1, 1000000));
  cmd->add_option("--seed", a->o.seed, "Seed of the trial set")->capture_default_str();
  cmd->add_option("--threads", a->o.threads, "Worker threads (0: all cores)")
      ->capture_default_str()->check(CLI::Range(0, 1024));
  cmd->add_option("--threshold", a->o.threshold, "|s| above which a configuration counts as singular")
      ->capture_default_str()->check(CLI::Range(0.01, 0.999));
  cmd->add_option("--out", a->out, "Output folder (JSON, CSV, figure)")->required();
  cmd->add_flag("--json", a->json, "Print the results as JSON");
  add_vmc_options(*cmd, a->vmc);
  cmd->callback([a] {
    SingularityOptions o = a->o;
    o.vmc = a->vmc.options();
    std::string why;
    if (!o.IsValid(&why)) throw InputError(why);
    std::vector<std::pair<std::string, Design>> designs;
    for (const auto& d : a->designs) designs.emplace_back(d, load_design_arg(d));
    ensure_output_folder(a->out, "--out");
    nlohmann::json all = nlohmann::json::object();
    std::printf("| design | stiffening | success | median time / s | entered |s|>%.2f | escape rate | time singular | success if entered / never |\n",
                o.threshold);
    std::printf("|---|---|---|---|---|---|---|---|\n");
    for (const auto& [name, design] : designs) {
      const std::string label = std::filesystem::path(name).stem().string();
      const auto runs = singularity_study(design, o);
      nlohmann::json jr = nlohmann::json::array();
      for (const auto& r : runs) {
        jr.push_back(to_json(r));
        std::printf("| %s | %s | %.1f%% | %.2f | %.1f%% | %.1f%% | %.1f%% | %.1f%% / %.1f%% |\n", label.c_str(),
                    r.stiffen ? "on" : "off", 100 * r.success_rate, r.median_time, 100 * r.entered_rate,
                    100 * r.escape_rate, 100 * r.singular_time_share, 100 * r.success_if_entered,
                    100 * r.success_if_never);
        write_file_atomic(std::filesystem::path(a->out) /
                              ("trials_" + label + (r.stiffen ? "_stiffen" : "_plain") + ".csv"),
                          [&](std::ostream& os) { write_trials_csv(os, r); });
      }
      all[label] = {{"design", design_to_json(design)}, {"runs", jr}};
    }
    all["trials"] = o.trials;
    all["seed"] = o.seed;
    all["threshold"] = o.threshold;
    const auto json_path = std::filesystem::path(a->out) / "singularity.json";
    write_json_atomic(json_path, all);
    experiments::draw_figure_or_warn("singularity.png", "plot_singularity.py",
                                     {json_path.string(), (std::filesystem::path(a->out) / "singularity.png").string()});
    if (a->json) std::cout << all.dump(2) << "\n";
  });
}

}  // namespace fizzy::apps
