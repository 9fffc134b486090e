#include "experiments/design_search_run.hpp"

#include <algorithm>
#include <cstdio>
#include <thread>

#include "common/error.hpp"
#include "common/folder_lock.hpp"
#include "common/io.hpp"
#include "controllers/constants.hpp"
#include "dynamics/simulator.hpp"
#include "experiments/design_objectives.hpp"
#include "experiments/figures.hpp"
#include "learning/design_training.hpp"
#include "optimize/vmc_objective.hpp"

namespace fizzy::experiments {

namespace fs = std::filesystem;

bool DesignSearchRunOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (dir.empty()) return fail("dir must name the run folder");
  if (trials && *trials < 1) return fail("trials must be >= 1");
  if (threads < 0) return fail("threads must be >= 0 (0: all cores)");
  if (objective && *objective != "vmc" && *objective != "ppo") {
    return fail("objective must be vmc or ppo (got '" + *objective + "')");
  }
  if (stop_after < 0) return fail("stop_after must be >= 0");
  return true;
}

nlohmann::json table_ii(const DesignParams& found) {
  const DesignParams orig = design_params(preset_design("original"));
  const DesignParams paper = design_params(preset_design("optimized"));
  nlohmann::json t = nlohmann::json::object();
  for (int i = 0; i < kNumDesignParams; ++i) {
    const bool mass = i < 3;
    const double k = mass ? 1000.0 : 100.0;
    t[kDesignParamNames[i]] = {{"unit", mass ? "g" : "cm"},
                               {"original", orig[i] * k},
                               {"paper_optimized", paper[i] * k},
                               {"found", found[i] * k}};
  }
  return t;
}

std::string table_ii_text(const nlohmann::json& t) {
  char line[160];
  std::snprintf(line, sizeof line, "%-10s %10s %16s %10s\n", "parameter", "original",
                "paper optimized", "found");
  std::string out = std::string("Table II (design parameters)\n") + line;
  for (int i = 0; i < kNumDesignParams; ++i) {
    const auto& r = t.at(kDesignParamNames[i]);
    const std::string name =
        std::string(kDesignParamNames[i]) + " (" + r.at("unit").get<std::string>() + ")";
    std::snprintf(line, sizeof line, "%-10s %10.2f %16.2f %10.2f\n", name.c_str(),
                  r.at("original").get<double>(), r.at("paper_optimized").get<double>(),
                  r.at("found").get<double>());
    out += line;
  }
  return out;
}

namespace {

// The search options, proxy and PPO settings of a run, all checked.
struct ResolvedRun {
  optimize::DesignSearchOptions search;
  optimize::ProxyOptions proxy;
  std::string objective = "vmc";
  learning::DesignTrainingOptions ppo;
};

ResolvedRun resolve(const DesignSearchRunOptions& a) {
  ResolvedRun run;
  optimize::DesignSearchOptions& o = run.search;
  optimize::ProxyOptions& proxy = run.proxy;
  learning::DesignTrainingOptions& ppo = run.ppo;
  if (a.resume) {
    const nlohmann::json ckpt = optimize::read_checkpoint(a.dir);
    o = optimize::options_from_checkpoint(ckpt);
    const nlohmann::json& info = o.objective_info;
    run.objective = info.is_object() && info.value("name", std::string()) == "ppo" ? "ppo" : "vmc";
    if (a.objective && *a.objective != run.objective) {
      throw InputError("--resume: --objective " + *a.objective + " conflicts with the checkpoint's " + run.objective);
    }
    // A malformed "contact" named with its file first (the readers below know the record only).
    const bool training = run.objective == "ppo" && info.contains("training");
    recorded_contact(training ? info.at("training") : info,
                     resume_record_where(a.dir / "checkpoint.json",
                                         training ? "settings.objective.training" : "settings.objective"));
    if (run.objective == "ppo") {
      ppo = learning::DesignTrainingOptions::FromJson(info.at("training"));
    } else if (!info.is_object() || !info.contains("trials") || !info.at("trials").is_number_integer()) {
      throw InputError("--resume: checkpoint does not describe a VMC-proxy objective");
    } else {
      proxy.n_trials = info.at("trials").get<int>();
      // The checkpoint's VMC constants (another --constants is named by the diff below) and
      // contact model (absent: rolling), read once.
      const optimize::ProxyOptions recorded = optimize::proxy_options_from_info(info);
      proxy.vmc = recorded.vmc;
      proxy.integrator.contact = recorded.integrator.contact;
    }
    // The model first, in its own line: a resume never changes model midway.
    if (a.contact) {
      require_recorded_contact(parse_contact_model(*a.contact),
                               run.objective == "ppo" ? ppo.contact : proxy.integrator.contact, a.dir.string());
    }
    if (run.objective == "vmc" && a.trials && *a.trials != proxy.n_trials) {
      throw InputError("--resume: --trials " + std::to_string(*a.trials) +
                       " conflicts with the checkpoint's " + std::to_string(proxy.n_trials));
    }
  } else {
    run.objective = a.objective.value_or("vmc");
    proxy.n_trials = a.trials.value_or(proxy.n_trials);
    o.base = load_design_arg(a.design.value_or("original"), constants_preset(a.constants.value_or("spec")).motor());
    o.start = design_params(o.base);
  }
  if (a.ppo_steps) ppo.steps = *a.ppo_steps;
  if (a.ppo_trials) ppo.eval_trials = *a.ppo_trials;
  if (a.ppo_envs) ppo.envs = *a.ppo_envs;
  // Settings given override (for a resume they must agree with the checkpoint; checked by
  // run_design_search, which names the conflicting setting).
  if (a.algorithm) o.algorithm = *a.algorithm;
  if (a.seed) o.seed = *a.seed;
  if (a.population) o.population = *a.population;
  if (a.generations) o.generations = *a.generations;
  if (a.sigma0) o.sigma0 = *a.sigma0;
  if (a.fixed_trials) o.fixed_trials = *a.fixed_trials;
  if (a.active) o.active = *a.active;
  if (a.clearance) o.clearance = *a.clearance;
  if (a.constants) proxy.vmc = constants_preset(*a.constants).vmc(proxy.vmc);
  if (a.resume && a.design) {
    const Design d = load_design_arg(*a.design, constants_preset(a.constants.value_or("spec")).motor());
    if (design_to_json(d) != design_to_json(o.base)) {
      throw InputError("--resume: --design conflicts with the checkpoint's start design");
    }
  }
  o.stop_after = a.stop_after;
  std::string why;
  if (!proxy.IsValid(&why)) throw InputError("--trials: " + why);
  if (run.objective == "vmc") {
    if (a.ppo_steps) throw InputError("--ppo-steps applies to --objective ppo only");
    if (a.ppo_trials) throw InputError("--ppo-trials applies to --objective ppo only");
    if (a.ppo_envs) throw InputError("--ppo-envs applies to --objective ppo only");
    if (a.contact) proxy.integrator.contact = parse_contact_model(*a.contact);
    o.objective_info = optimize::vmc_objective_info(proxy);
  } else {
    if (a.trials) throw InputError("--trials applies to --objective vmc (use --ppo-trials)");
    if (a.contact) ppo.contact = parse_contact_model(*a.contact);
    if (!ppo.IsValid(&why)) throw InputError(why);
    o.objective_info = ppo_objective_info(ppo);
  }
  if (a.resume) {
    const std::string diff =
        settings_differences(o.objective_info, optimize::read_checkpoint(a.dir).at("settings").at("objective"));
    if (!diff.empty()) throw InputError("--resume: objective settings differ from the checkpoint's: " + diff);
  }
  if (!o.IsValid(&why)) throw InputError(why);
  if (!a.resume) {
    const fs::path& dir = a.dir;
    if (fs::exists(dir / "checkpoint.json")) {
      throw InputError("--out: '" + dir.string() + "' already holds a run; continue it with --resume " +
                       dir.string());
    }
    if (fs::exists(dir) && !fs::is_directory(dir)) {
      throw InputError("--out: '" + dir.string() + "' exists and is not a folder");
    }
    if (dir.has_parent_path() && !fs::is_directory(dir.parent_path())) {
      throw InputError("--out: parent folder of '" + dir.string() + "' does not exist");
    }
  }
  return run;
}

}  // namespace

DesignSearchRunResult run_design_search_folder(const DesignSearchRunOptions& a, JobPool& pool,
                                               std::ostream& log) {
  std::string why;
  if (!a.IsValid(&why)) throw InputError(why);
  ResolvedRun run = resolve(a);
  optimize::DesignSearchOptions& o = run.search;
  const fs::path& dir = a.dir;

  // Progress: wall time and evaluations of this generation from the previous row. Only a
  // resumed run knows its past wall time; start the progress clock from it.
  double last_wall = 0.0;
  long last_evals = 0;
  if (a.resume) {
    const nlohmann::json ckpt = optimize::read_checkpoint(dir);
    last_wall = ckpt.at("state").at("wall_s").get<double>();
    last_evals = ckpt.at("state").at("evaluations").get<long>();
  }
  o.on_generation = [&](const optimize::GenerationRecord& r, int total) {
    const double dt = r.wall_s - last_wall;
    const long evals_gen = r.evaluations - last_evals;
    last_wall = r.wall_s;
    last_evals = r.evaluations;
    char line[200];
    std::snprintf(line, sizeof line,
                  "gen %3d/%d  best %7.3f  mean %7.3f +- %6.3f  sigma %s  evals %ld  %.0f evals/s\n",
                  r.generation, total, r.best, r.mean, r.std,
                  r.sigma ? std::to_string(*r.sigma).c_str() : "-", r.evaluations,
                  dt > 0.0 ? static_cast<double>(evals_gen) / dt : 0.0);
    log << line << std::flush;
  };

  if (!a.resume) ensure_output_folder(dir, "--out");
  // One writer per run folder: a second optimize on the same --out/--resume is refused
  // while this one lives (common/folder_lock.hpp; the kernel drops the lock however we die).
  const FolderLock lock(dir, a.resume ? "--resume" : "--out");
  // If a rank dies, the launcher stops rank 0 (job_pool.hpp): say how to finish the run.
  const std::string stopped = "fizzy: the MPI run was stopped by its launcher (a rank died or the job was cancelled); ";
  pool.set_stop_advice((dir / "checkpoint.json").string(),
                       stopped + "the checkpoint in '" + dir.string() + "' is intact: continue with `fizzy optimize --resume " +
                           dir.string() + "` under any number of ranks",
                       stopped + "no generation had finished: rerun the same command" +
                           (run.objective == "ppo" ? " (designs already trained in '" + dir.string() + "' are reused)"
                                                   : std::string()));
  optimize::BatchObjective batch;
  if (run.objective == "vmc") {
    batch = pool.size() == 1 ? optimize::vmc_proxy_objective(run.proxy, a.threads)
                             : pooled_vmc_objective(o.base, run.proxy, a.threads, pool);
  } else {
    PpoObjectiveOptions po;
    po.training = run.ppo;
    po.seed = o.seed;
    po.threads = a.threads > 0 ? a.threads : static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
    po.cache_dir = dir / "designs";
    po.progress = [&log](std::size_t done, std::size_t total) {
      log << "  ppo designs " << done << "/" << total << "\n" << std::flush;
    };
    batch = ppo_objective(po, pool);
  }
  DesignSearchRunResult out;
  out.result = optimize::run_design_search(o, batch, dir, a.resume);
  const optimize::DesignSearchResult& r = out.result;
  out.options = o;
  out.options.on_generation = nullptr;  // refers to this call's locals
  if (!r.finished) {
    out.summary = {{"finished", false}, {"generations_done", r.generations_done},
                   {"evaluations", r.evaluations}, {"out", dir.string()}};
    return out;
  }
  if (a.plot) {
    draw_figure_or_warn("Figure 3", "plot_optimization.py",
                        {"--history", (dir / "history.csv").string(), "--out", (dir / "figure3.png").string()});
  }
  out.table_ii = table_ii(r.best);
  const auto& stats = pool.stats();
  out.summary = {{"algorithm", o.algorithm},
                 {"seed", o.seed},
                 {"population", o.population},
                 {"generations", o.generations},
                 {"objective", o.objective_info},
                 {"ranks", pool.size()},
                 {"bytes_per_generation", r.generations_done > 0 ? static_cast<double>(stats.bytes_sent + stats.bytes_received) / r.generations_done : 0.0},
                 {"evaluations", r.evaluations},
                 {"best_score", r.best_score},
                 {"best_generation", r.best_generation},
                 {"best_design", design_to_json(with_design_params(o.base, r.best))},
                 {"table_ii", out.table_ii},
                 {"wall_s", r.wall_s},
                 {"out", dir.string()},
                 {"finished", true}};
  return out;
}

}  // namespace fizzy::experiments
