#include "experiments/reproduce.hpp"

#include <algorithm>
#include <map>
#include <ostream>
#include <sstream>
#include <vector>

#include "common/checkpoint.hpp"
#include "common/error.hpp"
#include "common/io.hpp"
#include "common/paper.hpp"
#include "common/parallel.hpp"
#include "controllers/constants.hpp"
#include "dynamics/design.hpp"
#include "experiments/figures.hpp"
#include "experiments/report.hpp"
#include "experiments/stage_engine.hpp"
#include "experiments/stage_seconds.hpp"

namespace fizzy::experiments {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The training checkpoint `fizzy train` writes (learning/train.hpp).
const checkpoint::Format kTrainCheckpoint{"fizzy-checkpoint", 1};

// True when a train stage's folder holds the final checkpoint of a run of `steps` steps; its
// companions (policy.json, progress.csv) are then restored from it, as they were at the commit.
bool training_finished(const fs::path& dir, long steps) {
  try {
    const json ck = checkpoint::read_checkpoint(dir / "checkpoint.json", kTrainCheckpoint, {"trainer"});
    if (!ck.value("complete", false) || ck.at("trainer").at("steps").get<long>() < steps) return false;
    if (checkpoint::companion_text(ck, "policy.json").empty()) return false;  // an older format
    checkpoint::restore_files(dir, ck);
    return true;
  } catch (const std::exception&) {
    return false;  // unreadable: the stage resumes or reruns and says why
  }
}

json paper_row(const paper::TableIRow& r) {
  return {r.success_rate, r.median_time_s, r.p05_time_s, r.p95_time_s};
}

// Default ostream text of a double ("2.45", "20"), as the paper's cells print.
std::string plain(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

}  // namespace

bool ReproduceBudget::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (eval_trials < 1) return fail("eval_trials must be >= 1");
  if (population < 2) return fail("population must be >= 2");
  if (generations < 1) return fail("generations must be >= 1");
  if (design_trials < 1) return fail("design_trials must be >= 1");
  if (ppo_steps < 1 || sac_steps < 1) return fail("ppo_steps and sac_steps must be >= 1");
  if (fig2_per_goal < 1 || fig5_per_goal < 1) return fail("fig2_per_goal and fig5_per_goal must be >= 1");
  if (validation_trials < 0) return fail("validation_trials must be >= 0 (0: skip)");
  if (study_designs < 3) return fail("study_designs must be >= 3");
  if (study_ppo_steps < 1) return fail("study_ppo_steps must be >= 1");
  return true;
}

ReproduceBudget reproduce_budget(const std::string& name) {
  ReproduceBudget b;
  if (name == "paper") return b;
  if (name == "quick") {
    // Sized for about 10 minutes on an idle 2-core machine (README; measured: PPO ~33,000
    // steps/s, SAC ~1,700 steps/s on Fizzy): PPO gets 80 % of the paper's 5M steps, SAC
    // 4 %, which REPORT.md says.
    b.population = 100;
    b.generations = 20;
    b.design_trials = 20;
    b.ppo_steps = 4'000'000;
    b.sac_steps = 200'000;
    b.fig5_per_goal = 20;
    b.validation_trials = 100;
    return b;
  }
  throw InputError("--budget: '" + name + "' (allowed: quick, paper)");
}

bool ReproduceOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!budget.IsValid(why)) return false;
  if (threads < 0) return fail("threads must be >= 0 (0: all cores)");
  if (out.empty()) return fail("out is required");
  if (exe.empty()) return fail("exe (the fizzy executable) is required");
  if (constants.empty()) return fail("constants must name a preset or a file");
  return true;
}

ReproduceSummary run_reproduce(const ReproduceOptions& o, std::ostream& log) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("reproduce: " + why);
  // Checked before anything is written (a bad name is an input error); a file is passed to
  // the stages by its absolute path, since they run in their own folders.
  (void)constants_preset(o.constants);
  const ContactModel contact = parse_contact_model(o.contact);
  const ReproduceBudget& b = o.budget;
  const fs::path out = fs::absolute(o.out);
  if (fs::exists(out) && !fs::is_directory(out)) throw InputError("--out: '" + o.out.string() + "' is a file");
  fs::create_directories(out / "stages");
  fs::create_directories(out / "figures");

  const std::string seed = std::to_string(o.seed), threads = std::to_string(o.threads);
  const std::string train_threads = std::to_string(resolve_threads(o.threads));
  std::vector<std::string> constants_args;
  if (o.constants != "spec") {
    const bool file = o.constants != "paper-calibrated";
    constants_args = {"--constants", file ? fs::absolute(o.constants).string() : o.constants};
  }
  // Explicit for either model (the keys of a pre-hybrid-default cache had no flag and were
  // rolling; they now differ, so such a cache reruns instead of passing for hybrid).
  const std::vector<std::string> contact_args = {"--contact", to_string(contact)};
  auto add_model_args = [&](Stage& s) {
    s.args.insert(s.args.end(), constants_args.begin(), constants_args.end());
    s.args.insert(s.args.end(), contact_args.begin(), contact_args.end());
  };
  EngineOptions eo;
  eo.root = out;
  eo.exe = o.exe;
  eo.key_salt = "fizzy-" + o.version;
  eo.log = &log;
  StageEngine p(eo);
  const std::string found = "{stages}/optimize/best_design.json";
  const std::map<std::string, std::string> designs = {{"original", "original"}, {"found", found}};
  auto design_deps = [](const std::string& body) {
    return body == "found" ? std::vector<std::string>{"optimize"} : std::vector<std::string>{};
  };

  auto eval_stage = [&](const std::string& ctrl, const std::string& body, int trials) {
    Stage s;
    s.name = "eval_" + ctrl + "_" + body;
    s.args = {"evaluate", "--design", designs.at(body), "--trials", std::to_string(trials),
              "--seed", seed, "--threads", threads, "--json"};
    add_model_args(s);
    s.args.push_back("--controller");
    s.deps = design_deps(body);
    if (ctrl == "vmc") {
      s.args.push_back("vmc");
    } else {
      s.args.push_back("{stages}/train_" + ctrl + "_" + body);
      s.deps.push_back("train_" + ctrl + "_" + body);
    }
    s.json_stdout = true;
    s.weight = ctrl == "vmc" ? 0.3 : 1.0;
    return s;
  };
  auto figure_stage = [&](const std::string& fig, const std::string& ctrl, const std::string& body, int goals,
                          int per_goal) {
    Stage s = eval_stage(ctrl, body, per_goal);
    s.name = fig + "_" + ctrl + "_" + body;
    s.args.insert(s.args.end(), {"--goals", std::to_string(goals), "--trajectories", "{dir}/trajectories.csv"});
    s.outputs = {"trajectories.csv"};
    s.weight = 0.3;
    return s;
  };

  p.add(eval_stage("vmc", "original", b.eval_trials));
  {
    Stage s;
    s.name = "optimize";
    s.args = {"optimize", "--algorithm", "cmaes", "--population", std::to_string(b.population),
              "--generations", std::to_string(b.generations), "--trials", std::to_string(b.design_trials),
              "--seed", seed, "--threads", threads, "--out", "{dir}", "--json"};
    add_model_args(s);
    s.resumable = true;
    s.json_stdout = true;
    s.outputs = {"best_design.json"};
    s.weight = proxy_search_seconds(b.population, b.generations, b.design_trials);
    p.add(s);
  }
  const std::vector<std::pair<std::string, long>> learners = {{"ppo", b.ppo_steps}, {"sac", b.sac_steps}};
  for (const auto& body : {"original", "found"}) {
    for (const auto& [algo, steps] : learners) {
      Stage s;
      s.name = std::string("train_") + algo + "_" + body;
      s.args = {"train", "--algorithm", algo, "--env", "fizzy", "--design", designs.at(body),
                "--steps", std::to_string(steps), "--seed", seed, "--threads", train_threads,
                "--checkpoint-every", std::to_string(std::max(1000L, steps / 10)), "--out", "{dir}"};
      // PPO anneals its learning rate to 0 at the budget (docs/learning.md: 89 % vs 70-81 %
      // success on `original` at 6M steps with the constant rate).
      if (algo == "ppo") s.args.insert(s.args.end(), {"--lr-schedule", "linear"});
      add_model_args(s);
      s.deps = design_deps(body);
      s.resumable = true;
      s.outputs = {"policy.json", "progress.csv"};
      s.finished = [steps = steps](const fs::path& d) { return training_finished(d, steps); };
      s.weight = algo == "ppo" ? ppo_training_seconds(steps, contact) : sac_training_seconds(steps);
      p.add(s);
    }
  }
  for (const auto& body : {"original", "found"}) {
    for (const auto& ctrl : {"vmc", "ppo", "sac"}) {
      if (std::string(ctrl) == "vmc" && std::string(body) == "original") continue;
      p.add(eval_stage(ctrl, body, b.eval_trials));
    }
  }
  for (const auto& body : {"original", "found"}) {
    for (const auto& ctrl : {"ppo", "sac", "vmc"}) {
      p.add(figure_stage("fig2", ctrl, body, paper::kFigure2Goals, b.fig2_per_goal));
      p.add(figure_stage("fig5", ctrl, body, paper::kFigure5Goals, b.fig5_per_goal));
    }
  }
  if (b.validation_trials > 0) {
    Stage s;
    s.name = "validation";
    s.args = {"validate", "stats", "--trials", std::to_string(b.validation_trials), "--seed", seed,
              "--threads", threads, "--out", "{dir}", "--json"};
    s.args.insert(s.args.end(), contact_args.begin(), contact_args.end());  // of the analytic side
    s.json_stdout = true;
    s.weight = 0.13 * b.validation_trials;
    p.add(s);
  }

  if (o.study) {
    // Resumable: the study writes study.json (its settings) before any design, and a rerun
    // with --resume reuses every design record already in the folder. ~30 min at the quick
    // sizes, so a kill must not lose it.
    Stage s;
    s.name = "study";
    s.args = {"study", "proxy-fidelity", "--designs", std::to_string(b.study_designs), "--ppo-steps",
              std::to_string(b.study_ppo_steps), "--seed", seed, "--threads", train_threads, "--out", "{dir}",
              "--json"};
    s.resumable = true;
    s.resume_marker = "study.json";
    s.json_stdout = true;
    s.outputs = {"result.json"};
    s.weight = (b.study_designs + 8.0) * b.study_ppo_steps / 33000.0;
    p.add(s);
  }
  if (o.learner) {
    // The co-design run keeps its settings in checkpoint.json: a killed stage resumes.
    Stage s;
    s.name = "codesign_learner";
    s.args = {"codesign", "--route", "learner", "--budget", o.budget_name == "quick" ? "quick" : "full",
              "--seed", seed, "--threads", train_threads, "--out", "{dir}", "--json"};
    s.args.insert(s.args.end(), contact_args.begin(), contact_args.end());  // co-design's model too
    s.resumable = true;
    s.json_stdout = true;
    s.weight = o.budget_name == "quick" ? 3.0e6 / 33000.0 : 15.0e6 / 33000.0;
    p.add(s);
  }

  p.run();

  // ---- Report --------------------------------------------------------------------
  json report;
  report["budget"] = o.budget_name;
  report["seed"] = o.seed;
  report["contact"] = to_string(contact);
  report["sizes"] = {{"eval_trials", b.eval_trials}, {"population", b.population},
                     {"generations", b.generations}, {"design_trials", b.design_trials},
                     {"ppo_steps", b.ppo_steps},     {"sac_steps", b.sac_steps},
                     {"validation_trials", b.validation_trials}};
  const std::map<std::string, std::map<std::string, paper::TableIRow>> paper_table1 = {
      {"original", {{"ppo", paper::kTableIOriginalPpo}, {"sac", paper::kTableIOriginalSac}, {"vmc", paper::kTableIOriginalVmc}}},
      {"found", {{"ppo", paper::kTableIFoundPpo}, {"sac", paper::kTableIFoundSac}, {"vmc", paper::kTableIFoundVmc}}}};
  for (const auto& [body, rows] : paper_table1) {
    for (const auto& [ctrl, row] : rows) report["paper"]["table1"][body][ctrl] = paper_row(row);
  }
  std::ostringstream md;
  md << "# Fizzy pipeline report (`--budget " << o.budget_name << "`, seed " << o.seed << ")\n\n"
     << "Every number here is also in `report.json`; each stage's own output is in `stages/`.\n"
     << "Contact model of every analytic simulation: `" << to_string(contact) << "`"
     << (contact == ContactModel::kHybrid ? " (rolls, slides and flies; the task's default)"
                                          : " (the reduced rolling model; lift-off and slip only flagged)")
     << ", docs/dynamics.md §12.\n"
     << "Sizes: " << b.eval_trials << " trials per Table I row; CMA-ES " << b.population << " x "
     << b.generations << " x " << b.design_trials << " trials; PPO " << b.ppo_steps << " and SAC "
     << b.sac_steps << " environment steps per agent (the paper: " << paper::kTableITrials << "; "
     << paper::kCmaesPopulation << " x " << paper::kCmaesGenerations << " x " << paper::kProxyTrials << "; "
     << paper::kTrainingSteps / 1'000'000 << "M).\n\n";
  MarkdownTable t1({"controller", "original: success", "time to target / s", "paper", "found: success",
                    "time to target / s", "paper (optimized)"});
  for (const auto& ctrl : {"ppo", "sac", "vmc"}) {
    std::vector<std::string> cells = {ctrl};
    for (const auto& body : {"original", "found"}) {
      const json r = p.result(std::string("eval_") + ctrl + "_" + body);
      report["table1"][body][ctrl] = r;
      const paper::TableIRow& pp = paper_table1.at(body).at(ctrl);
      cells.push_back(percent(r["success_rate"]));
      cells.push_back(fixed(r["median_time_s"]) + " [" + fixed(r["p05_time_s"]) + ", " + fixed(r["p95_time_s"]) + "]");
      cells.push_back(percent(pp.success_rate) + ", " + fixed(pp.median_time_s, 1) + " [" + plain(pp.p05_time_s) +
                      ", " + plain(pp.p95_time_s) + "]");
    }
    t1.row(cells);
  }
  md << "## Table I: controllers on both bodies\n\n" << t1.str();

  const json best = read_json_file(p.dir("optimize") / "best_design.json");
  const json found_design = best.contains("design") ? best["design"] : best;
  report["table2"] = {{"found", found_design}};
  const DesignParams orig = design_params(preset_design("original"));
  const DesignParams paper_opt = design_params(preset_design("optimized"));
  DesignParams found_params{};
  for (int i = 0; i < kNumDesignParams; ++i) found_params[i] = found_design.at(kDesignParamNames[i]).get<double>();
  MarkdownTable t2({"", "m_s / g", "m_a / g", "m_b / g", "a / cm", "r / cm", "b / cm"});
  auto row = [&](const std::string& label, const DesignParams& v) {
    std::vector<std::string> cells = {label};
    for (int i = 0; i < kNumDesignParams; ++i) cells.push_back(fixed((i < 3 ? 1000.0 : 100.0) * v[i], i < 3 ? 1 : 2));
    t2.row(cells);
  };
  row("original", orig);
  row("found (this run)", found_params);
  row("paper optimized", paper_opt);
  md << "\n## Table II: original and found design\n\n" << t2.str();
  md << "\nSame direction as the paper (original -> optimized): ";
  int agree = 0;
  for (int i = 0; i < kNumDesignParams; ++i) {
    const bool same = (found_params[i] - orig[i]) * (paper_opt[i] - orig[i]) > 0;
    agree += same;
    md << kDesignParamNames[i] << (same ? " yes" : " no") << (i < kNumDesignParams - 1 ? ", " : ".\n");
  }
  report["table2"]["same_direction_as_paper"] = agree;

  // Figures.
  std::vector<std::string> fig2{"--mode", "paths", "--columns", "3", "--out", (out / "figures/fig2.png").string()};
  std::vector<std::string> fig5{"--mode", "finals", "--columns", "3", "--out", (out / "figures/fig5.png").string()};
  for (const auto& body : {"original", "found"}) {
    for (const auto& ctrl : {"ppo", "sac", "vmc"}) {
      const std::string title = std::string(ctrl) + ", " + body;
      fig2.insert(fig2.end(), {"--panel", title + "=" + (p.dir(std::string("fig2_") + ctrl + "_" + body) / "trajectories.csv").string()});
      fig5.insert(fig5.end(), {"--panel", title + "=" + (p.dir(std::string("fig5_") + ctrl + "_" + body) / "trajectories.csv").string()});
    }
  }
  const bool drew2 = draw_figure_or_warn("Figure 2", "plot_trajectories.py", fig2);
  const bool drew5 = draw_figure_or_warn("Figure 5", "plot_trajectories.py", fig5);
  // Animation (docs/viewer.md): VMC and PPO on both bodies, four of the Figure 2 trials
  // from above, each body drawn with its own geometry.
  std::vector<std::string> anim;
  const std::map<std::string, Design> bodies = {{"original", preset_design("original")},
                                                {"found", design_from_json(found_design)}};
  for (const auto& body : {"original", "found"}) {
    for (const auto& ctrl : {"vmc", "ppo"}) {
      anim.push_back((p.dir(std::string("fig2_") + ctrl + "_" + body) / "trajectories.csv").string());
      const Design& d = bodies.at(body);
      std::ostringstream g;
      g.precision(9);
      g << d.R << "," << d.a << "," << d.b << "," << d.r;
      anim.insert(anim.end(), {"--label", std::string(ctrl) + ", " + body, "--geometry", g.str()});
    }
  }
  anim.insert(anim.end(), {"--columns", "2", "--trials", "4", "--fps", "8", "--max-seconds", "12",
                           "--out", (out / "figures/animation.gif").string()});
  const bool animated = draw_figure_or_warn("Animation", "animate_trajectories.py", anim);
  const bool drew3 = fs::exists(p.dir("optimize") / "figure3.png");
  if (drew3) {
    fs::copy_file(p.dir("optimize") / "figure3.png", out / "figures/fig3.png", fs::copy_options::overwrite_existing);
  }
  std::vector<std::string> fig4;
  for (const auto& body : {"original", "found"}) {
    for (const auto& algo : {"ppo", "sac"}) {
      fig4.push_back((p.dir(std::string("train_") + algo + "_" + body) / "progress.csv").string());
    }
  }
  for (const auto& l : {"PPO original", "SAC original", "PPO found", "SAC found"}) fig4.insert(fig4.end(), {"--label", l});
  fig4.insert(fig4.end(), {"--metric", "success_rate", "-o", (out / "figures/fig4.png").string()});
  const bool drew4 = draw_figure_or_warn("Figure 4", "plot_training.py", fig4);
  // A figure this run could not draw is named as such, not linked: a file of that name
  // left by an earlier run would otherwise pass for this run's.
  const auto figure = [](bool drawn, const std::string& name) {
    return drawn ? "![" + name + "](figures/" + name + ".png)"
                 : std::string("not drawn (the warning on stderr says why; the data are in stages/)");
  };
  md << "\n## Figures\n\n"
     << "Fig. 2 (4 goals x " << b.fig2_per_goal << " starts): " << figure(drew2, "fig2") << "\n\n"
     << "Fig. 3 (CMA-ES, mean +- std of the population's VMC time to target): " << figure(drew3, "fig3") << "\n\n"
     << "Fig. 4 (training curves): " << figure(drew4, "fig4") << "\n\n"
     << "Fig. 5 (8 goals x " << b.fig5_per_goal << " starts, final positions): " << figure(drew5, "fig5") << "\n\n";
  report["figures_drawn"] = {{"fig2", drew2}, {"fig3", drew3}, {"fig4", drew4}, {"fig5", drew5}, {"animation", animated}};
  if (animated) {
    md << "Animation (VMC and PPO on both bodies, 4 of the Fig. 2 trials from above, the first 12 s at 2x):"
          " ![animation](figures/animation.gif)\n\n";
  }

  if (b.validation_trials > 0) {
    const json v = p.result("validation");
    report["validation"] = v;
    MarkdownTable tv({"design", "backend", "success [95% CI]", "median time / s [95% CI]", "contact flags"});
    for (const auto& [design, by_backend] : v.at("designs").items()) {
      for (const char* backend : {"analytic", "mujoco"}) {
        const json& r = by_backend.at(backend);
        tv.row({design, backend,
                percent(r.at("success_rate")) + " [" + percent(r.at("success_ci95")[0]) + ", " +
                    percent(r.at("success_ci95")[1]) + "]",
                fixed(r.at("median_time_s")) + " [" + fixed(r.at("median_time_ci95")[0]) + ", " +
                    fixed(r.at("median_time_ci95")[1]) + "]",
                percent(r.value("contact_flag_rate", 0.0))});
      }
    }
    md << "## Validation: analytic model (" << to_string(contact) << ") vs MuJoCo (VMC, " << b.validation_trials
       << " paired trials per design)\n\n"
       << tv.str() << "\nPaired comparison and every setting: `report.json` (`validation`).\n\n";
  }
  if (o.study) {
    const json st = p.result("study");
    report["study"] = st;
    auto ci = [](const json& i) {
      auto f = [](const json& x) { return x.is_null() ? std::string("n/a") : fixed(x, 2); };
      return f(i.at("estimate")) + " [" + f(i.at("ci95").at(0)) + ", " + f(i.at("ci95").at(1)) + "]";
    };
    md << "## Optional: is the VMC proxy faithful to PPO? (`fizzy study proxy-fidelity`)\n\n"
       << st.at("designs").get<long>() << " designs, PPO " << b.study_ppo_steps
       << " steps each. Rank agreement of the VMC proxy with the PPO score: Spearman rho "
       << ci(st.at("spearman_proxy_ppo")) << ", Kendall tau_b " << ci(st.at("kendall_proxy_ppo"))
       << "; regret of the proxy's best design " << fixed(st.at("regret_s"), 2)
       << " s (docs/proxy_fidelity.md).\n\n";
  }
  if (o.learner) {
    const json c = p.result("codesign_learner");
    report["codesign_learner"] = c;
    MarkdownTable tc({"controller on the learner route's design", "success", "time to target / s", "mean / s"});
    for (const auto& [name, r] : c.at("rows").items()) {
      tc.row({name, percent(r.at("success_rate")),
              fixed(r.at("median_time_s")) + " [" + fixed(r.at("p05_time_s")) + ", " + fixed(r.at("p95_time_s")) + "]",
              fixed(r.at("score"))});
    }
    md << "## Optional: co-design with the learner in the loop (`fizzy codesign --route learner`)\n\n"
       << "One design-conditioned PPO, its design distribution's mode as the body, then a fresh PPO\n"
          "on that body (docs/codesign.md); " << c.at("rows").at("fresh_ppo").at("trials").get<long>()
       << " trials per row.\n\n" << tc.str() << "\n";
  }
  MarkdownTable tt({"stage", "seconds"});
  double total = 0.0;
  for (const auto& s : p.stages()) {
    tt.row({s.name, fixed(p.seconds(s.name), 1)});
    report["seconds"][s.name] = p.seconds(s.name);
    total += p.seconds(s.name);
  }
  tt.row({"**total**", fixed(total, 1)});
  md << "## Time per stage (this machine)\n\n" << tt.str();
  report["seconds_total"] = total;
  if (o.budget_name == "quick") {
    md << "\nThe `quick` budget trains PPO for " << b.ppo_steps << " and SAC for " << b.sac_steps
       << " of the paper's 5M steps per agent, so the SAC rows in particular show the pipeline\n"
          "working, not converged controllers; `--budget paper` runs the paper's sizes\n"
          "(docs/learning.md has converged runs).\n";
  }
  write_report(out, md.str(), report);
  log << "reproduce: wrote " << (out / "REPORT.md").string() << "\n";
  return {report, out / "REPORT.md"};
}

}  // namespace fizzy::experiments
