#include "experiments/codesign.hpp"

#include <cmath>
#include <cstdio>
#include <iomanip>
#include <memory>
#include <ostream>
#include <sstream>

#include "common/checkpoint.hpp"
#include "common/csv.hpp"
#include "common/error.hpp"
#include "common/io.hpp"
#include "common/random.hpp"
#include "common/run_clock.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/model.hpp"
#include "dynamics/simulator.hpp"
#include "experiments/stage_engine.hpp"
#include "experiments/stage_seconds.hpp"
#include "learning/design_env.hpp"
#include "learning/design_training.hpp"
#include "learning/policy_controller.hpp"
#include "learning/thread_pool.hpp"
#include "learning/train.hpp"
#include "learning/vec_env.hpp"
#include "optimize/design_search.hpp"
#include "optimize/vmc_objective.hpp"

namespace fizzy::experiments {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const checkpoint::Format kLearnerFormat{"fizzy-codesign-learner", 1};
const checkpoint::Format kRunFormat{"fizzy-codesign", 1};
// Sub-streams of the run seed (header).
constexpr std::uint64_t kConditionedStream = 31, kFreshStream = 32, kEvalStream = 33;
// The environment stream of learning/train.cpp: lanes draw episodes from
// derive_seed(derive_seed(seed, 0), steps done), as a resumed `fizzy train` does.
constexpr std::uint64_t kEnvStream = 0;

json params_json(const DesignParams& p) { return json(std::vector<double>(p.begin(), p.end())); }

DesignParams params_from(const json& j) {
  DesignParams p{};
  for (int k = 0; k < kNumDesignParams; ++k) p[k] = j.at(k).get<double>();
  return p;
}

}  // namespace

// --------------------------------------------------------------------------- budgets

bool CodesignBudget::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (population < 4) return fail("budget: population must be >= 4");
  if (generations < 1) return fail("budget: generations must be >= 1");
  if (proxy_trials < 1) return fail("budget: proxy_trials must be >= 1");
  if (conditioned_steps < 1) return fail("budget: conditioned_steps must be >= 1");
  if (ppo_steps < 1) return fail("budget: ppo_steps must be >= 1");
  if (envs < 1 || envs > 4096) return fail("budget: envs must be in [1, 4096]");
  if (eval_trials < 1) return fail("budget: eval_trials must be >= 1");
  return true;
}

json CodesignBudget::ToJson() const {
  return {{"population", population},         {"generations", generations}, {"proxy_trials", proxy_trials},
          {"conditioned_steps", conditioned_steps}, {"ppo_steps", ppo_steps}, {"envs", envs},
          {"eval_trials", eval_trials}};
}

CodesignBudget codesign_budget(const std::string& name) {
  CodesignBudget b;
  if (name == "quick") return b;  // the defaults: ≤ 30 min per route with --threads 1 here (docs/codesign.md)
  if (name == "full") {
    // The paper's search (SPEC §6) and per-agent PPO budget (SPEC §5); the conditioned policy
    // gets twice the per-agent budget, as it must learn every body of the distribution.
    b.population = 200;
    b.generations = 50;
    b.conditioned_steps = 10'000'000;
    b.ppo_steps = 5'000'000;
    return b;
  }
  throw InputError("--budget: '" + name + "' is not a budget (quick, full)");
}

// --------------------------------------------------------------------------- learner route

ConditionedTrainingOptions::ConditionedTrainingOptions()
    : ppo(learning::measured_ppo_recipe()), start(preset_design("original")) {}

bool ConditionedTrainingOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (steps < 1) return fail("conditioned training: steps must be >= 1");
  if (envs < 1 || envs > 4096) return fail("conditioned training: envs must be in [1, 4096]");
  if (!(warmup_fraction >= 0 && warmup_fraction < 1)) return fail("conditioned training: warmup_fraction must be in [0, 1)");
  if (segment_iterations < 1) return fail("conditioned training: segment_iterations must be >= 1");
  if (!(std::isfinite(clearance) && clearance >= 0)) return fail("conditioned training: clearance must be >= 0");
  std::string sub;
  if (!ppo.IsValid(&sub)) return fail("PPO options: " + sub);
  if (!distribution.IsValid(&sub)) return fail(sub);
  if (!task.IsValid(&sub)) return fail("task options: " + sub);
  return true;
}

json ConditionedTrainingOptions::ToJson() const {
  json j = {{"steps", steps},
          {"envs", envs},
          {"ppo", ppo.ToJson()},
          {"distribution", distribution.ToJson()},
          {"warmup_fraction", warmup_fraction},
          {"segment_iterations", segment_iterations},
          {"start", design_to_json(start)},
          {"clearance", clearance},
          {"time_limit_s", task.time_limit}};
  if (contact != ContactModel::kRolling) j["contact"] = to_string(contact);  // absent: rolling
  return j;
}

double penalty_return(const TaskOptions& task) {
  return -task.time_penalty * std::round(task.time_limit / task.control_dt);
}

namespace {

std::string history_row(long update, std::int64_t steps, const std::vector<learning::DesignEpisode>& batch,
                        const learning::DesignDistribution& d, double wall) {
  long penalized = 0, success = 0;
  double ret = 0.0;
  for (const auto& e : batch) {
    penalized += e.penalized ? 1 : 0;
    success += e.success ? 1 : 0;
    ret += e.ret;
  }
  const double n = static_cast<double>(batch.size());
  std::ostringstream s;
  s << update << "," << steps << "," << batch.size() << "," << penalized << "," << csv_number(ret / n) << ","
    << csv_number(static_cast<double>(success) / n);
  for (double m : d.mean()) s << "," << csv_number(m);
  for (double x : d.sigma()) s << "," << csv_number(x);
  s << "," << csv_number(wall) << "\n";
  return s.str();
}

json episodes_json(const std::vector<learning::DesignEpisode>& v) {
  json a = json::array();
  for (const auto& e : v) {
    a.push_back({{"z", params_json(e.z)}, {"eps", params_json(e.eps)}, {"ret", e.ret}, {"success", e.success},
                 {"penalized", e.penalized}});
  }
  return a;
}

std::vector<learning::DesignEpisode> episodes_from(const json& a) {
  std::vector<learning::DesignEpisode> v;
  for (const auto& j : a) {
    learning::DesignEpisode e;
    e.z = params_from(j.at("z"));
    e.eps = params_from(j.at("eps"));
    e.ret = j.at("ret").get<double>();
    e.success = j.at("success").get<bool>();
    e.penalized = j.at("penalized").get<bool>();
    v.push_back(e);
  }
  return v;
}

json found_design_json(const Design& d, const DesignParams& z, const std::string& route) {
  return {{"design", design_to_json(d)}, {"z", params_json(z)}, {"route", route}};
}

}  // namespace

ConditionedTrainingResult train_design_conditioned(const ConditionedTrainingOptions& o, std::uint64_t seed,
                                                   int threads, const fs::path& dir, bool resume, std::ostream& log,
                                                   int stop_after_segments) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError(why);
  json settings = o.ToJson();
  settings["seed"] = seed;
  const Design start = o.start;
  const double clearance = o.clearance;
  const learning::DesignBody body = [start, clearance](const DesignParams& z) -> std::optional<Design> {
    const std::optional<Model> m = optimize::admissible_model(start, optimize::denormalize_design(z), clearance);
    if (!m) return std::nullopt;
    return m->design();
  };
  const DesignParams z0 = optimize::normalize_design(design_params(start));
  if (!body(z0)) throw InputError("conditioned training: the start design is penalized by the clearance rule");

  learning::DesignDistribution dist(o.distribution, z0);
  json trainer_state;  // null: a fresh trainer
  std::vector<learning::DesignEpisode> pending;
  std::string history = std::string(kConditionedHistoryHeader) + "\n";
  long episodes = 0, penalized = 0;
  double wall_before = 0.0;
  std::int64_t steps = 0;
  const fs::path ck_file = dir / "checkpoint.json";
  if (resume) {
    const json ck = checkpoint::read_checkpoint(ck_file, kLearnerFormat,
                                                {"settings", "trainer", "distribution", "pending", "episodes",
                                                 "penalized", "wall_seconds", "complete"});
    checkpoint::require_same_settings(ck.at("settings"), settings);
    try {
      dist = learning::DesignDistribution::FromJson(ck.at("distribution"));
      trainer_state = ck.at("trainer");
      steps = trainer_state.at("steps").get<std::int64_t>();
      pending = episodes_from(ck.at("pending"));
      episodes = ck.at("episodes").get<long>();
      penalized = ck.at("penalized").get<long>();
      wall_before = ck.at("wall_seconds").get<double>();
    } catch (const json::exception& e) {
      throw InputError(std::string("--resume: malformed checkpoint: ") + e.what());
    }
    history = checkpoint::companion_text(ck, "history.csv");
    if (history.rfind(kConditionedHistoryHeader, 0) != 0) {
      throw InputError("--resume: checkpoint field 'files.history.csv' is not a conditioned-training history");
    }
    checkpoint::restore_files(dir, ck);
  }
  const RunClock clock(wall_before);
  const double penalty = penalty_return(o.task);
  const auto warmup_steps = static_cast<std::int64_t>(std::llround(o.warmup_fraction * static_cast<double>(o.steps)));
  ConditionedTrainingResult r;
  int segments = 0;
  bool complete = steps >= o.steps;
  while (!complete) {
    // One segment: lanes and trainer rebuilt from the checkpointed state, exactly as a resume
    // rebuilds them (new episodes in every lane, streams re-derived from the steps done).
    std::vector<std::unique_ptr<learning::Env>> envs;
    std::vector<learning::DesignConditionedEnv*> lanes;
    for (int i = 0; i < o.envs; ++i) {
      auto e = std::make_unique<learning::DesignConditionedEnv>(dist, body, z0, o.task, penalty, o.contact);
      lanes.push_back(e.get());
      envs.push_back(std::move(e));
    }
    learning::ThreadPool pool(threads < 1 ? 1 : threads);
    learning::VecEnv venv(std::move(envs), derive_seed(derive_seed(seed, kEnvStream), static_cast<std::uint64_t>(steps)),
                          pool);
    learning::PpoTrainer trainer(o.ppo, venv, seed);
    trainer.set_schedule_horizon(o.steps);
    if (!trainer_state.is_null()) trainer.LoadState(trainer_state);
    for (int it = 0; it < o.segment_iterations && trainer.steps() < o.steps; ++it) {
      trainer.iterate();
      trainer.take_episodes();  // the lanes keep their own records, with the design
      const bool learning_designs = trainer.steps() > warmup_steps;
      for (auto* lane : lanes) {
        for (const auto& e : lane->take_episodes()) {
          ++episodes;
          penalized += e.penalized ? 1 : 0;
          if (learning_designs) pending.push_back(e);
        }
      }
      if (static_cast<int>(pending.size()) >= o.distribution.batch_episodes) {
        std::vector<learning::DesignSample> batch;
        for (const auto& e : pending) batch.push_back({e.eps, e.ret});
        // Annealed with the PPO learning rate (Schaff et al.): late updates fine-tune the mode.
        const double scale = 1.0 - static_cast<double>(trainer.steps()) / static_cast<double>(o.steps);
        dist.update(batch, std::max(0.0, scale));
        history += history_row(dist.updates(), trainer.steps(), pending, dist, clock.total());
        pending.clear();
      }
    }
    steps = trainer.steps();
    trainer_state = trainer.SaveState();
    complete = steps >= o.steps;
    std::vector<checkpoint::Companion> companions = {{"history.csv", history}};
    r.mode_z = dist.mode();
    r.found = with_design_params(start, optimize::denormalize_design(r.mode_z));
    if (complete) {
      companions.push_back({"policy.json", trainer.policy("fizzy-design").ToJson().dump() + "\n"});
      companions.push_back({"found_design.json", found_design_json(r.found, r.mode_z, "learner").dump(2) + "\n"});
    }
    json ck = {{"format", kLearnerFormat.name}, {"version", kLearnerFormat.version},
               {"settings", settings},          {"wall_seconds", clock.total()},
               {"trainer", trainer_state},      {"distribution", dist.ToJson()},
               {"pending", episodes_json(pending)},
               {"episodes", episodes},          {"penalized", penalized},
               {"complete", complete}};
    checkpoint::write_checkpoint(dir, std::move(ck), companions);
    char line[256];
    std::snprintf(line, sizeof line, "conditioned: steps %lld/%lld  updates %ld  episodes %ld  sigma %.3f  %.0f s\n",
                  static_cast<long long>(steps), static_cast<long long>(o.steps), dist.updates(), episodes,
                  dist.sigma()[0], clock.total());
    log << line << std::flush;
    ++segments;
    if (!complete && stop_after_segments > 0 && segments >= stop_after_segments) break;
  }
  r.mode_z = dist.mode();
  r.sigma = dist.sigma();
  r.found = with_design_params(start, optimize::denormalize_design(r.mode_z));
  r.steps = steps;
  r.episodes = episodes;
  r.penalized = penalized;
  r.updates = dist.updates();
  r.finished = complete;
  r.wall_s = clock.total();
  return r;
}

// --------------------------------------------------------------------------- the run

bool CodesignOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (route != "proxy" && route != "learner") return fail("--route: '" + route + "' is not a route (proxy, learner)");
  if (threads < 1 || threads > 1024) return fail("--threads must be in [1, 1024]");
  if (out.empty()) return fail("--out is required");
  if (stop_after_segments < 0) return fail("--stop-after must be >= 0");
  if (!budget.IsValid(why)) return false;
  ConditionedTrainingOptions c;
  c.distribution = distribution;
  c.warmup_fraction = warmup_fraction;
  c.segment_iterations = segment_iterations;
  return c.IsValid(why);
}

json CodesignOptions::settings() const {
  json s = {{"route", route}, {"budget", budget_name}, {"sizes", budget.ToJson()}, {"seed", seed}};
  if (route == "learner") {
    s["distribution"] = distribution.ToJson();
    s["warmup_fraction"] = warmup_fraction;
    s["segment_iterations"] = segment_iterations;
  }
  if (contact != ContactModel::kRolling) s["contact"] = to_string(contact);  // absent: rolling
  return s;
}

CodesignOptions codesign_options_from_run(const fs::path& dir) {
  const json saved = checkpoint::read_checkpoint(dir / "checkpoint.json", kRunFormat, {"settings"});
  CodesignOptions o;
  try {
    const json& s = saved.at("settings");
    o.route = s.at("route").get<std::string>();
    o.budget_name = s.at("budget").get<std::string>();
    const json& z = s.at("sizes");
    CodesignBudget& b = o.budget;
    b.population = z.at("population").get<int>();
    b.generations = z.at("generations").get<int>();
    b.proxy_trials = z.at("proxy_trials").get<int>();
    b.conditioned_steps = z.at("conditioned_steps").get<std::int64_t>();
    b.ppo_steps = z.at("ppo_steps").get<std::int64_t>();
    b.envs = z.at("envs").get<int>();
    b.eval_trials = z.at("eval_trials").get<int>();
    o.seed = s.at("seed").get<std::uint64_t>();
    if (s.contains("distribution")) o.distribution = learning::DesignDistributionOptions::FromJson(s.at("distribution"));
    if (s.contains("warmup_fraction")) o.warmup_fraction = s.at("warmup_fraction").get<double>();
    if (s.contains("segment_iterations")) o.segment_iterations = s.at("segment_iterations").get<int>();
    // Absent: rolling, every run from before the flag.
    o.contact = recorded_contact(s, resume_record_where(dir / "checkpoint.json", "settings"));
  } catch (const json::exception& e) {
    throw InputError("--resume: malformed checkpoint.json: " + std::string(e.what()));
  }
  o.out = dir;
  o.resume = true;
  return o;
}

namespace {

json row_json(const EvaluationSummary& s, double time_limit, const std::vector<TrialResult>& results) {
  json j = to_json(s);
  j["score"] = learning::mean_time_to_target(results, time_limit);
  j["table_row"] = table_row(s);
  return j;
}

}  // namespace

std::array<double, 3> codesign_stage_seconds(const CodesignOptions& o) {
  const CodesignBudget& b = o.budget;
  const bool proxy = o.route == "proxy";
  // The design-conditioned lanes step one at a time under either model: ~12,000 steps/s
  // (session 11, hybrid, quick budget: 2M steps in 167 s). A row: ~3 ms per trial.
  const double route = proxy ? proxy_search_seconds(b.population, b.generations, b.proxy_trials)
                             : static_cast<double>(b.conditioned_steps) / 12000.0;
  const double rows = proxy ? 2.0 : 3.0;
  return {route, ppo_training_seconds(b.ppo_steps, o.contact), 3e-3 * rows * b.eval_trials};
}

json run_codesign(const CodesignOptions& o, std::ostream& log) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError(why);
  const fs::path settings_file = o.out / "checkpoint.json";
  const json settings = o.settings();
  if (o.resume) {
    const json saved = checkpoint::read_checkpoint(settings_file, kRunFormat, {"settings"});
    // The model first: a resume never changes model midway.
    require_resumed_contact(o.contact, saved.at("settings"), settings_file, o.out.string());
    checkpoint::require_same_settings(saved.at("settings"), settings);
  } else {
    if (fs::exists(settings_file)) {
      throw InputError("--out: '" + o.out.string() + "' already holds a run; continue it with --resume " +
                       o.out.string());
    }
    if (fs::exists(o.out) && !fs::is_directory(o.out)) {
      throw InputError("--out: '" + o.out.string() + "' exists and is not a folder");
    }
    ensure_output_folder(o.out, "--out");
    write_json_atomic(settings_file, {{"format", kRunFormat.name}, {"version", kRunFormat.version}, {"settings", settings}});
  }
  const CodesignBudget& b = o.budget;
  const Design start = preset_design("original");  // the paper's start, with the presets' DC motor
  const TaskOptions task;
  const std::string route_stage = o.route == "proxy" ? "search" : "conditioned";
  const std::array<double, 3> seconds = codesign_stage_seconds(o);
  const int stop = o.stop_after_segments;
  auto stopped = std::make_shared<bool>(false);
  StageEngine engine({.root = o.out, .exe = "", .key_salt = "fizzy-codesign-1", .log_prefix = "codesign", .log = &log});

  if (o.route == "proxy") {
    optimize::DesignSearchOptions so;
    so.base = start;
    so.start = design_params(start);
    so.population = b.population;
    so.generations = b.generations;
    so.seed = o.seed;
    so.stop_after = stop;
    optimize::ProxyOptions proxy;
    proxy.n_trials = b.proxy_trials;
    proxy.integrator.contact = o.contact;  // recorded in objective_info (the stage key) when not rolling
    so.objective_info = optimize::vmc_objective_info(proxy);
    const int threads = o.threads;
    so.on_generation = [&log](const optimize::GenerationRecord& r, int total) {
      char line[200];
      std::snprintf(line, sizeof line, "search: gen %d/%d  best %.3f  mean %.3f  sigma %.4f  %.0f s\n", r.generation,
                    total, r.best, r.mean, r.sigma ? *r.sigma : 0.0, r.wall_s);
      log << line << std::flush;
    };
    engine.add({.name = "search",
                .args = {},
                .deps = {},
                .inputs = json{{"search", so.objective_info}, {"population", so.population},
                               {"generations", so.generations}, {"seed", so.seed}}.dump(),
                .resumable = true,
                .outputs = {"found_design.json", "history.csv"},
                .finished = {},
                .run = [so, proxy, threads, start, stopped](const fs::path& dir, bool resume) {
                  const optimize::DesignSearchResult r =
                      optimize::run_design_search(so, optimize::vmc_proxy_objective(proxy, threads), dir, resume);
                  if (!r.finished) {
                    *stopped = true;
                    throw std::runtime_error("stopped");
                  }
                  const Design found = with_design_params(start, r.best);
                  json j = found_design_json(found, optimize::normalize_design(r.best), "proxy");
                  j["proxy_score"] = r.best_score;
                  j["best_generation"] = r.best_generation;
                  write_json_atomic(dir / "found_design.json", j);
                },
                .weight = seconds[0]});
  } else {
    ConditionedTrainingOptions co;
    co.steps = b.conditioned_steps;
    co.envs = b.envs;
    co.distribution = o.distribution;
    co.warmup_fraction = o.warmup_fraction;
    co.segment_iterations = o.segment_iterations;
    co.start = start;
    co.contact = o.contact;
    const std::uint64_t seed = derive_seed(o.seed, kConditionedStream);
    const int threads = o.threads;
    engine.add({.name = "conditioned",
                .args = {},
                .deps = {},
                .inputs = co.ToJson().dump(),
                .resumable = true,
                .outputs = {"found_design.json", "policy.json", "history.csv"},
                .finished = {},
                .run = [co, seed, threads, stop, stopped, &log](const fs::path& dir, bool resume) {
                  const ConditionedTrainingResult r = train_design_conditioned(co, seed, threads, dir, resume, log, stop);
                  if (!r.finished) {
                    *stopped = true;
                    throw std::runtime_error("stopped");
                  }
                },
                .weight = seconds[0]});
  }
  const fs::path found_file = engine.dir(route_stage) / "found_design.json";
  const std::uint64_t fresh_seed = derive_seed(o.seed, kFreshStream);
  const std::int64_t fresh_steps = b.ppo_steps;
  const int envs = b.envs, threads = o.threads;
  const ContactModel contact = o.contact;
  // The stages' keys name the model only when not rolling (a rolling run's caches stay valid).
  auto with_contact = [contact](json inputs) {
    if (contact != ContactModel::kRolling) inputs["contact"] = to_string(contact);
    return inputs.dump();
  };
  engine.add({.name = "fresh_ppo",
              .args = {},
              .deps = {route_stage},
              .inputs = with_contact({{"steps", fresh_steps}, {"envs", envs}, {"seed", fresh_seed},
                                      {"ppo", learning::measured_ppo_recipe().ToJson()}}),
              .resumable = true,
              .outputs = {"policy.json"},
              .finished = [](const fs::path& dir) {
                if (!fs::exists(dir / "checkpoint.json") || !fs::exists(dir / "policy.json")) return false;
                try {
                  const json ck = read_json_file(dir / "checkpoint.json");
                  return ck.value("complete", false);
                } catch (const std::exception&) {
                  return false;
                }
              },
              .run = [found_file, fresh_steps, envs, fresh_seed, threads, contact, &log](const fs::path& dir,
                                                                                         bool resume) {
                learning::TrainConfig c;
                c.algorithm = "ppo";
                c.env = "fizzy";
                c.contact = to_string(contact);
                c.design = found_file.string();
                c.steps = fresh_steps;
                c.envs = envs;
                c.seed = fresh_seed;
                c.threads = threads;
                c.out = dir;
                if (resume) c.resume = dir;
                c.options = learning::measured_ppo_recipe().ToJson();
                c.checkpoint_every = std::max<std::int64_t>(fresh_steps / 10, 1);
                const learning::TrainSummary s = learning::train(c, log);
                log << s.BriefReport() << "\n";
              },
              .weight = seconds[1]});
  const fs::path conditioned_policy = engine.dir("conditioned") / "policy.json";
  const bool learner = o.route == "learner";
  const int eval_trials = b.eval_trials;
  const std::uint64_t eval_seed = derive_seed(o.seed, kEvalStream);
  const fs::path fresh_policy = engine.dir("fresh_ppo") / "policy.json";
  engine.add({.name = "evaluate",
              .args = {},
              .deps = {route_stage, "fresh_ppo"},
              .inputs = with_contact({{"trials", eval_trials}, {"seed", eval_seed}}),
              .resumable = false,
              .json_stdout = false,
              .outputs = {"result.json"},
              .finished = {},
              .run = [=](const fs::path& dir, bool) {
                const json found = read_json_file(found_file);
                const Design design = design_from_json(found.at("design"), "design");
                const DesignParams z = params_from(found.at("z"));
                const Model model(design);
                const std::vector<TrialSpec> trials = random_trials(eval_seed, eval_trials);
                EvaluationOptions eo;
                eo.task = task;
                eo.threads = threads;
                const SimulatorFactory sim = analytic_simulator(learning::codesign_integrator(contact));
                json rows;
                const auto fresh = learning::load_policy(fresh_policy);
                const auto rf = run_trials(model, learning::policy_controller_factory(*fresh), sim, trials, eo);
                rows["fresh_ppo"] = row_json(summarize(rf), task.time_limit, rf);
                const VmcOptions vmc;
                const auto rv = run_trials(model, [vmc] { return std::make_unique<VmcController>(vmc); }, sim, trials, eo);
                rows["vmc"] = row_json(summarize(rv), task.time_limit, rv);
                if (learner) {
                  const auto cond = learning::load_policy(conditioned_policy);
                  const auto rc =
                      run_trials(model, learning::design_conditioned_controller_factory(*cond, z), sim, trials, eo);
                  rows["conditioned_ppo"] = row_json(summarize(rc), task.time_limit, rc);
                }
                write_json_atomic(dir / "result.json", rows);
              },
              .weight = seconds[2]});
  try {
    engine.run();
  } catch (const std::runtime_error&) {
    // stop_after_segments: the route's stage stopped as if killed; its record stays
    // incomplete and its checkpoint in place, so --resume continues it.
    if (!*stopped) throw;
    return {{"finished", false}, {"route", o.route}, {"out", o.out.string()}};
  }

  json found = read_json_file(found_file);
  json stage_seconds = json::object();
  double total = 0.0;
  for (const auto& s : engine.stages()) {
    stage_seconds[s.name] = {{"seconds", engine.seconds(s.name)}, {"outcome", engine.outcome(s.name)}};
    total += engine.seconds(s.name);
  }
  // Wall time of the route itself (as the paper's 139-day estimate counts it) includes a
  // resumed stage's earlier sessions: the search and training files keep their run clocks.
  double route_wall = engine.seconds(route_stage);
  try {
    if (o.route == "proxy") {
      route_wall = read_json_file(engine.dir("search") / "checkpoint.json").at("state").at("wall_s").get<double>();
    } else {
      route_wall = read_json_file(engine.dir("conditioned") / "checkpoint.json").at("wall_seconds").get<double>();
    }
  } catch (const std::exception&) {
    // a cached stage without its checkpoint: keep the recorded stage time
  }
  json result = {{"finished", true},
                 {"route", o.route},
                 {"budget", o.budget_name},
                 {"sizes", b.ToJson()},
                 {"seed", o.seed},
                 {"contact", to_string(o.contact)},
                 {"found_design", found},
                 {"rows", engine.result("evaluate")},
                 {"route_wall_s", route_wall},
                 {"stages", stage_seconds},
                 {"wall_s", total},
                 {"out", o.out.string()}};
  if (o.route == "learner") {
    const json ck = read_json_file(engine.dir("conditioned") / "checkpoint.json");
    result["distribution"] = ck.at("distribution");
    result["episodes"] = ck.at("episodes");
    result["penalized"] = ck.at("penalized");
  }
  write_json_atomic(o.out / "result.json", result);
  return result;
}

std::string codesign_report(const json& r) {
  std::ostringstream s;
  if (!r.value("finished", false)) {
    s << "codesign " << r.value("route", "") << ": stopped; continue with: fizzy codesign --resume "
      << r.value("out", "") << "\n";
    return s.str();
  }
  s << "codesign " << r.at("route").get<std::string>() << " (" << r.at("budget").get<std::string>() << ", seed "
    << r.at("seed").get<std::uint64_t>() << "): found design";
  const json& d = r.at("found_design").at("design");
  for (const char* k : {"m_s", "m_a", "m_b", "a", "r", "b"}) {
    if (d.contains(k)) s << " " << k << "=" << std::setprecision(4) << d.at(k).get<double>();
  }
  s << "\n";
  for (const auto& [name, row] : r.at("rows").items()) {
    s << "  " << std::left << std::setw(16) << name << row.at("table_row").get<std::string>() << "  mean "
      << std::setprecision(4) << row.at("score").get<double>() << " s\n";
  }
  char line[160];
  std::snprintf(line, sizeof line, "  route %.0f s, total %.0f s; results in %s\n", r.at("route_wall_s").get<double>(),
                r.at("wall_s").get<double>(), r.at("out").get<std::string>().c_str());
  s << line;
  return s.str();
}

}  // namespace fizzy::experiments
