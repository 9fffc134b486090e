// fizzy reproduce --budget quick|paper --seed S --out DIR [size overrides] [--json]
//
// The paper's pipeline end to end (issue 7): VMC on `original` -> CMA-ES body search with
// the VMC proxy -> PPO and SAC trained on `original` and on the found design -> 500-trial
// evaluation of every controller on both bodies -> Tables I and II, Figures 2-5 -> a
// MuJoCo validation summary -> the time each stage took, in DIR/REPORT.md and
// DIR/report.json.
//
// Every stage is one run of this same executable's own subcommand (evaluate, optimize,
// train, validate) in DIR/stages/<name>/, so the pipeline exercises exactly what a user
// runs by hand. A stage is cached under a key hashed from its arguments and the keys of
// the stages it reads: a second run reuses it, a killed run resumes at the stage it was in
// (optimize and train continue from their own checkpoints), and a changed setting reruns
// only the stages that depend on it.
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>

#include "apps/commands.hpp"
#include "apps/plotting.hpp"
#include "common/error.hpp"
#include "common/io.hpp"
#include "common/parallel.hpp"

namespace fizzy::apps {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Sizes of one pipeline run.
struct Budget {
  int eval_trials = 500;       // Table I trials per controller and body
  int population = 200;        // CMA-ES
  int generations = 50;
  int design_trials = 20;      // VMC proxy trials per design
  long ppo_steps = 5'000'000;  // per agent
  long sac_steps = 5'000'000;
  int fig2_per_goal = 20;      // Fig. 2: 4 goals x 20 starts
  int fig5_per_goal = 50;      // Fig. 5: 8 goals x 50 starts
  int validation_trials = 500; // MuJoCo vs analytic VMC statistics (0: skip)
};

Budget budget_preset(const std::string& name) {
  Budget b;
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

// FNV-1a, 64 bit: a stable key for the cache (not for security).
std::uint64_t fnv1a(const std::string& s, std::uint64_t h = 0xcbf29ce484222325ULL) {
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

std::string hex(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

struct Stage {
  std::string name;
  std::vector<std::string> args;      // subcommand and its arguments; "{dir}" = stage folder
  std::vector<std::string> deps;      // stages whose results it reads
  bool resumable = false;             // optimize / train: rerun with --resume DIR
  bool json_stdout = false;           // stdout is the stage's JSON result
  double weight = 1.0;                // expected seconds on an idle 2-core machine (time left)
};

class Pipeline {
 public:
  Pipeline(fs::path out, std::string exe) : out_(std::move(out)), exe_(std::move(exe)) {}

  void add(Stage s) { stages_.push_back(std::move(s)); }

  fs::path dir(const std::string& name) const { return out_ / "stages" / name; }

  // Runs (or reuses) every stage in order; records timings.
  void run() {
    double total_weight = 0.0, done_weight = 0.0;
    for (const auto& s : stages_) total_weight += s.weight;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < stages_.size(); ++i) {
      const Stage& s = stages_[i];
      const std::string key = stage_key(s);
      keys_[s.name] = key;
      const fs::path d = dir(s.name);
      const fs::path marker = d / "stage.json";
      std::fprintf(stderr, "reproduce: [%zu/%zu] %s ", i + 1, stages_.size(), s.name.c_str());
      json m = json::object();
      if (fs::exists(marker)) m = read_json_file(marker);
      double seconds = 0.0;
      if (m.value("key", "") == key && m.value("complete", false)) {
        seconds = m.value("seconds", 0.0);
        std::fprintf(stderr, "cached (%.1f s when run)\n", seconds);
      } else {
        const bool resume = s.resumable && m.value("key", "") == key && fs::exists(d / "checkpoint.json");
        if (!resume && fs::exists(d)) fs::remove_all(d);
        fs::create_directories(d);
        write_json_atomic(marker, {{"key", key}, {"complete", false}, {"args", s.args}});
        std::fprintf(stderr, "%s\n", resume ? "resuming" : "running");
        const auto ts = std::chrono::steady_clock::now();
        execute(s, d, resume);
        seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
        write_json_atomic(marker, {{"key", key}, {"complete", true}, {"seconds", seconds}, {"args", s.args}});
      }
      seconds_[s.name] = seconds;
      done_weight += s.weight;
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double left = done_weight > 0 ? elapsed / done_weight * (total_weight - done_weight) : 0.0;
      std::fprintf(stderr, "reproduce:        %s done; elapsed %.0f s, estimated left %.0f s\n",
                   s.name.c_str(), elapsed, left);
    }
  }

  json result(const std::string& name) const { return read_json_file(dir(name) / "result.json"); }
  double seconds(const std::string& name) const { return seconds_.at(name); }
  const std::vector<Stage>& stages() const { return stages_; }

 private:
  std::string stage_key(const Stage& s) const {
    std::string text = std::string("fizzy-") + FIZZY_VERSION + "|";
    for (const auto& a : s.args) text += a + "\x1f";
    for (const auto& dep : s.deps) text += dep + "=" + keys_.at(dep) + ";";
    return hex(fnv1a(text));
  }

  void execute(const Stage& s, const fs::path& d, bool resume) const {
    std::string cmd = shell_quote(exe_);
    for (std::string a : s.args) {
      for (std::size_t p; (p = a.find("{dir}")) != std::string::npos;) a.replace(p, 5, d.string());
      for (std::size_t p; (p = a.find("{stages}")) != std::string::npos;) a.replace(p, 8, (out_ / "stages").string());
      cmd += " " + shell_quote(a);
    }
    if (resume) cmd += " --resume " + shell_quote(d.string());
    const fs::path result = d / "result.json";
    if (s.json_stdout) cmd += " > " + shell_quote((d / "result.json.part").string());
    const int rc = std::system(cmd.c_str());
    const int status = WIFEXITED(rc) ? WEXITSTATUS(rc) : 1;
    if (status != 0) {
      throw std::runtime_error("stage '" + s.name + "' failed (exit " + std::to_string(status) +
                               "): " + cmd);
    }
    if (s.json_stdout) fs::rename(d / "result.json.part", result);
  }

  fs::path out_;
  std::string exe_;
  std::vector<Stage> stages_;
  std::map<std::string, std::string> keys_;
  std::map<std::string, double> seconds_;
};

std::string pct(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f%%", 100.0 * v);
  return b;
}
std::string num(double v, int digits = 2) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

}  // namespace

void add_reproduce_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("reproduce", "Run the paper's pipeline end to end and write DIR/REPORT.md");
  struct Args {
    std::string budget = "quick", out;
    std::uint64_t seed = 0;
    int threads = 0;
    bool json = false, skip_validation = false;
    std::optional<int> eval_trials, population, generations, design_trials, validation_trials;
    std::optional<long> ppo_steps, sac_steps;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--budget", a->budget, "quick (<= 15 min on 2 cores) or paper (the paper's sizes)")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "Seed of every stage")->capture_default_str();
  cmd->add_option("--out", a->out, "Output folder (REPORT.md, report.json, figures, stages/)")->required();
  cmd->add_option("--threads", a->threads, "Worker threads for every stage (0: all cores)")
      ->capture_default_str()->check(CLI::Range(0, 1024));
  cmd->add_option("--eval-trials", a->eval_trials, "Table I trials per controller and body")->check(CLI::Range(10, 1000000));
  cmd->add_option("--population", a->population, "CMA-ES population")->check(CLI::Range(4, 100000));
  cmd->add_option("--generations", a->generations, "CMA-ES generations")->check(CLI::Range(1, 100000));
  cmd->add_option("--design-trials", a->design_trials, "VMC proxy trials per design")->check(CLI::Range(1, 100000));
  cmd->add_option("--ppo-steps", a->ppo_steps, "PPO environment steps per agent")->check(CLI::Range(1000L, 1000000000L));
  cmd->add_option("--sac-steps", a->sac_steps, "SAC environment steps per agent")->check(CLI::Range(300L, 1000000000L));
  cmd->add_option("--validation-trials", a->validation_trials, "MuJoCo-vs-analytic VMC trials per design")
      ->check(CLI::Range(10, 1000000));
  cmd->add_flag("--skip-validation", a->skip_validation, "Leave out the MuJoCo validation summary");
  cmd->add_flag("--json", a->json, "Print report.json");
  cmd->callback([a] {
    // Every option is checked before any work starts.
    Budget b = budget_preset(a->budget);
    if (a->eval_trials) b.eval_trials = *a->eval_trials;
    if (a->population) b.population = *a->population;
    if (a->generations) b.generations = *a->generations;
    if (a->design_trials) b.design_trials = *a->design_trials;
    if (a->ppo_steps) b.ppo_steps = *a->ppo_steps;
    if (a->sac_steps) b.sac_steps = *a->sac_steps;
    if (a->validation_trials) b.validation_trials = *a->validation_trials;
    if (a->skip_validation && a->validation_trials) {
      throw InputError("--skip-validation conflicts with --validation-trials");
    }
    if (a->skip_validation) b.validation_trials = 0;
    const fs::path out = fs::absolute(a->out);
    if (fs::exists(out) && !fs::is_directory(out)) throw InputError("--out: '" + a->out + "' is a file");
    fs::create_directories(out / "stages");
    fs::create_directories(out / "figures");

    const std::string exe = fs::read_symlink("/proc/self/exe").string();
    const std::string seed = std::to_string(a->seed), threads = std::to_string(a->threads);
    const std::string train_threads = std::to_string(resolve_threads(a->threads));
    Pipeline p(out, exe);
    const std::string found = "{stages}/optimize/best_design.json";
    const std::map<std::string, std::string> designs = {{"original", "original"}, {"found", found}};
    auto design_deps = [](const std::string& body) {
      return body == "found" ? std::vector<std::string>{"optimize"} : std::vector<std::string>{};
    };

    auto eval_stage = [&](const std::string& ctrl, const std::string& body, int trials) {
      Stage s;
      s.name = "eval_" + ctrl + "_" + body;
      s.args = {"evaluate", "--design", designs.at(body), "--trials", std::to_string(trials),
                "--seed", seed, "--threads", threads, "--json", "--controller"};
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
    auto figure_stage = [&](const std::string& fig, const std::string& ctrl, const std::string& body,
                            int goals, int per_goal) {
      Stage s = eval_stage(ctrl, body, per_goal);
      s.name = fig + "_" + ctrl + "_" + body;
      s.args.insert(s.args.end(), {"--goals", std::to_string(goals), "--trajectories", "{dir}/trajectories.csv"});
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
      s.resumable = true;
      s.json_stdout = true;
      s.weight = 4e-4 * b.population * b.generations * b.design_trials;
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
        if (std::string(algo) == "ppo") s.args.insert(s.args.end(), {"--lr-schedule", "linear"});
        s.deps = design_deps(body);
        s.resumable = true;
        s.weight = algo == "ppo" ? steps / 33000.0 : steps / 1700.0;  // measured steps/s, 2 cores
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
        p.add(figure_stage("fig2", ctrl, body, 4, b.fig2_per_goal));
        p.add(figure_stage("fig5", ctrl, body, 8, b.fig5_per_goal));
      }
    }
    if (b.validation_trials > 0) {
      Stage s;
      s.name = "validation";
      s.args = {"validate", "stats", "--trials", std::to_string(b.validation_trials), "--seed", seed,
                "--threads", threads, "--out", "{dir}", "--json"};
      s.json_stdout = true;
      s.weight = 0.13 * b.validation_trials;
      p.add(s);
    }

    p.run();

    // ---- Report --------------------------------------------------------------------
    json report;
    report["budget"] = a->budget;
    report["seed"] = a->seed;
    report["sizes"] = {{"eval_trials", b.eval_trials}, {"population", b.population},
                       {"generations", b.generations}, {"design_trials", b.design_trials},
                       {"ppo_steps", b.ppo_steps}, {"sac_steps", b.sac_steps},
                       {"validation_trials", b.validation_trials}};
    const json paper_table1 = {
        {"original", {{"ppo", {0.92, 9.6, 2.45, 20.0}}, {"sac", {0.93, 7.3, 1.35, 20.0}}, {"vmc", {0.46, 20.0, 1.3, 20.0}}}},
        {"found", {{"ppo", {1.0, 2.6, 1.1, 4.65}}, {"sac", {1.0, 2.3, 1.0, 4.1}}, {"vmc", {0.994, 3.2, 1.1, 7.5}}}}};
    report["paper"] = {{"table1", paper_table1}};
    std::ostringstream md;
    md << "# Fizzy pipeline report (`--budget " << a->budget << "`, seed " << a->seed << ")\n\n"
       << "Every number here is also in `report.json`; each stage's own output is in `stages/`.\n"
       << "Sizes: " << b.eval_trials << " trials per Table I row; CMA-ES " << b.population << " x "
       << b.generations << " x " << b.design_trials << " trials; PPO " << b.ppo_steps << " and SAC "
       << b.sac_steps << " environment steps per agent (the paper: 500; 200 x 50 x 20; 5M).\n\n";
    md << "## Table I: controllers on both bodies\n\n"
       << "| controller | original: success | time to target / s | paper | found: success | time to target / s | paper (optimized) |\n"
       << "|---|---|---|---|---|---|---|\n";
    for (const auto& ctrl : {"ppo", "sac", "vmc"}) {
      md << "| " << ctrl;
      for (const auto& body : {"original", "found"}) {
        const json r = p.result(std::string("eval_") + ctrl + "_" + body);
        report["table1"][body][ctrl] = r;
        const json& pp = paper_table1[body][ctrl];
        md << " | " << pct(r["success_rate"]) << " | " << num(r["median_time_s"]) << " ["
           << num(r["p05_time_s"]) << ", " << num(r["p95_time_s"]) << "] | " << pct(pp[0]) << ", "
           << num(pp[1], 1) << " [" << pp[2].get<double>() << ", " << pp[3].get<double>() << "]";
      }
      md << " |\n";
    }
    const json best = read_json_file(p.dir("optimize") / "best_design.json");
    const json found_design = best.contains("design") ? best["design"] : best;
    report["table2"] = {{"found", found_design}};
    md << "\n## Table II: original and found design\n\n"
       << "| | m_s / g | m_a / g | m_b / g | a / cm | r / cm | b / cm |\n|---|---|---|---|---|---|---|\n";
    const double orig[6] = {0.150, 0.027, 0.150, 0.0136, 0.0316, 0.0248};
    const double paper_opt[6] = {0.0569, 0.1491, 0.2765, 0.0013, 0.0487, 0.0015};
    const char* keys[6] = {"m_s", "m_a", "m_b", "a", "r", "b"};
    auto row = [&](const std::string& label, auto get) {
      md << "| " << label;
      for (int i = 0; i < 6; ++i) md << " | " << num((i < 3 ? 1000.0 : 100.0) * get(i), i < 3 ? 1 : 2);
      md << " |\n";
    };
    row("original", [&](int i) { return orig[i]; });
    row("found (this run)", [&](int i) { return found_design.at(keys[i]).get<double>(); });
    row("paper optimized", [&](int i) { return paper_opt[i]; });
    md << "\nSame direction as the paper (original -> optimized): ";
    int agree = 0;
    for (int i = 0; i < 6; ++i) {
      const bool same = (found_design.at(keys[i]).get<double>() - orig[i]) * (paper_opt[i] - orig[i]) > 0;
      agree += same;
      md << keys[i] << (same ? " yes" : " no") << (i < 5 ? ", " : ".\n");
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
    run_plot_script("plot_trajectories.py", fig2);
    run_plot_script("plot_trajectories.py", fig5);
    if (fs::exists(p.dir("optimize") / "figure3.png")) {
      fs::copy_file(p.dir("optimize") / "figure3.png", out / "figures/fig3.png", fs::copy_options::overwrite_existing);
    }
    std::vector<std::string> fig4;
    for (const auto& body : {"original", "found"}) {
      for (const auto& algo : {"ppo", "sac"}) {
        fig4.push_back((p.dir(std::string("train_") + algo + "_" + body) / "progress.csv").string());
      }
    }
    for (const auto& l : {"PPO original", "SAC original", "PPO found", "SAC found"}) {
      fig4.insert(fig4.end(), {"--label", l});
    }
    fig4.insert(fig4.end(), {"--metric", "success_rate", "-o", (out / "figures/fig4.png").string()});
    run_plot_script("plot_training.py", fig4);
    md << "\n## Figures\n\n"
       << "Fig. 2 (4 goals x " << b.fig2_per_goal << " starts): ![fig2](figures/fig2.png)\n\n"
       << "Fig. 3 (CMA-ES, mean +- std of the population's VMC time to target): ![fig3](figures/fig3.png)\n\n"
       << "Fig. 4 (training curves): ![fig4](figures/fig4.png)\n\n"
       << "Fig. 5 (8 goals x " << b.fig5_per_goal << " starts, final positions): ![fig5](figures/fig5.png)\n\n";

    if (b.validation_trials > 0) {
      const json v = p.result("validation");
      report["validation"] = v;
      md << "## Validation: analytic model vs MuJoCo (VMC, " << b.validation_trials
         << " paired trials per design)\n\n"
         << "| design | backend | success [95% CI] | median time / s [95% CI] | contact flags |\n"
         << "|---|---|---|---|---|\n";
      for (const auto& [design, by_backend] : v.at("designs").items()) {
        for (const char* backend : {"analytic", "mujoco"}) {
          const json& r = by_backend.at(backend);
          md << "| " << design << " | " << backend << " | " << pct(r.at("success_rate")) << " ["
             << pct(r.at("success_ci95")[0]) << ", " << pct(r.at("success_ci95")[1]) << "] | "
             << num(r.at("median_time_s")) << " [" << num(r.at("median_time_ci95")[0]) << ", "
             << num(r.at("median_time_ci95")[1]) << "] | " << pct(r.value("contact_flag_rate", 0.0)) << " |\n";
        }
      }
      md << "\nPaired comparison and every setting: `report.json` (`validation`).\n\n";
    }
    md << "## Time per stage (this machine)\n\n| stage | seconds |\n|---|---|\n";
    double total = 0.0;
    for (const auto& s : p.stages()) {
      md << "| " << s.name << " | " << num(p.seconds(s.name), 1) << " |\n";
      report["seconds"][s.name] = p.seconds(s.name);
      total += p.seconds(s.name);
    }
    md << "| **total** | " << num(total, 1) << " |\n";
    report["seconds_total"] = total;
    if (a->budget == "quick") {
      md << "\nThe `quick` budget trains PPO for " << b.ppo_steps << " and SAC for " << b.sac_steps
         << " of the paper's 5M steps per agent, so the SAC rows in particular show the pipeline\n"
            "working, not converged controllers; `--budget paper` runs the paper's sizes\n"
            "(docs/learning.md has converged runs).\n";
    }
    write_json_atomic(out / "report.json", report);
    write_text_atomic(out / "REPORT.md", md.str());
    std::cerr << "reproduce: wrote " << (out / "REPORT.md").string() << "\n";
    if (a->json) std::cout << report.dump(2) << "\n";
  });
}

}  // namespace fizzy::apps
