#include "learning/train.hpp"

#include <chrono>
#include <cmath>
#include <deque>
#include <iomanip>
#include <ostream>
#include <sstream>
#include <variant>

#include "common/checkpoint.hpp"
#include "common/checks.hpp"
#include "common/csv.hpp"
#include "common/error.hpp"
#include "common/folder_lock.hpp"
#include "common/io.hpp"
#include "common/random.hpp"
#include "dynamics/design.hpp"
#include "dynamics/model.hpp"
#include "dynamics/simulator.hpp"
#include "learning/fizzy_env.hpp"
#include "controllers/constants.hpp"
#include "controllers/evaluation.hpp"
#include "learning/pendulum.hpp"
#include "learning/pendulum_eval.hpp"
#include "learning/policy_controller.hpp"
#include "learning/ppo.hpp"
#include "learning/sac.hpp"
#include "learning/thread_pool.hpp"
#include "learning/vec_env.hpp"

namespace fizzy::learning {

namespace {

constexpr std::uint64_t kEnvStream = 0;  // learners use streams 1..3
constexpr std::uint64_t kEvalStream = 7;
constexpr std::size_t kEpisodeWindow = 100;  // SB3's ep_info_buffer
// checkpoint.json (common/checkpoint.hpp): the learner's state, the run's configuration,
// and policy.json and progress.csv as companions; "complete" marks the final one.
const checkpoint::Format kCheckpointFormat{"fizzy-checkpoint", 1};

// The two learners behind one interface for the driver.
class Learner {
 public:
  virtual ~Learner() = default;
  virtual void iterate() = 0;
  virtual std::int64_t steps() const = 0;
  virtual std::int64_t iteration_steps() const = 0;
  virtual const TrainerTimes& times() const = 0;
  virtual std::vector<EpisodeRecord> take_episodes() = 0;
  virtual Policy policy(const std::string& env) const = 0;
  virtual nlohmann::json SaveState() const = 0;
  virtual void LoadState(const nlohmann::json& j) = 0;
  virtual nlohmann::json options() const = 0;
};

template <class Trainer, class Options>
class LearnerOf final : public Learner {
 public:
  LearnerOf(const Options& o, VecEnv& env, std::uint64_t seed, std::int64_t iteration)
      : t_(o, env, seed), iteration_(iteration) {}
  void iterate() override { t_.iterate(); }
  std::int64_t steps() const override { return t_.steps(); }
  std::int64_t iteration_steps() const override { return iteration_; }
  const TrainerTimes& times() const override { return t_.times(); }
  std::vector<EpisodeRecord> take_episodes() override { return t_.take_episodes(); }
  Policy policy(const std::string& env) const override { return t_.policy(env); }
  nlohmann::json SaveState() const override { return t_.SaveState(); }
  void LoadState(const nlohmann::json& j) override { t_.LoadState(j); }
  nlohmann::json options() const override { return t_.options().ToJson(); }
  Trainer& trainer() { return t_; }

 private:
  Trainer t_;
  std::int64_t iteration_;
};

// The learner's options, read once from the configuration: the alternative held is the
// algorithm, and what differs between PPO and SAC below is an overload on it.
using LearnerOptions = std::variant<PpoOptions, SacOptions>;

LearnerOptions learner_options(Algorithm a, const nlohmann::json& overrides, bool pendulum) {
  if (a == Algorithm::kPpo) {
    return PpoOptions::FromJson(overrides, pendulum ? PpoOptions::Pendulum() : PpoOptions{});
  }
  return SacOptions::FromJson(overrides, pendulum ? SacOptions::Pendulum() : SacOptions{});
}

// Pendulum envs for --envs 0 (SB3's: PPO 4, SAC 1; fizzy is always 16).
int pendulum_envs(const PpoOptions&) { return 4; }
int pendulum_envs(const SacOptions&) { return 1; }

// The rollout (PPO: n_steps x envs transitions) or replay buffer (SAC) is allocated at
// once: refused up front, before anything is written, when it cannot fit.
void check_memory(const PpoOptions& o, int envs, double per_transition) {
  check_fits_in_memory("the PPO rollout (n_steps x envs)", static_cast<double>(o.n_steps) * envs * per_transition);
}
void check_memory(const SacOptions& o, int, double per_transition) {
  check_fits_in_memory("the SAC replay buffer (buffer_size)", static_cast<double>(o.buffer_size) * per_transition);
}

// PPO iterates over n_steps x envs steps, its learning-rate schedule spans the budget;
// SAC iterates one vector step.
std::unique_ptr<Learner> make_learner(const PpoOptions& o, VecEnv& venv, const TrainConfig& c) {
  auto l = std::make_unique<LearnerOf<PpoTrainer, PpoOptions>>(o, venv, c.seed,
                                                               static_cast<std::int64_t>(o.n_steps) * c.envs);
  l->trainer().set_schedule_horizon(c.steps);
  return l;
}
std::unique_ptr<Learner> make_learner(const SacOptions& o, VecEnv& venv, const TrainConfig& c) {
  return std::make_unique<LearnerOf<SacTrainer, SacOptions>>(o, venv, c.seed, c.envs);
}

struct Window {
  std::deque<EpisodeRecord> eps;
  long total = 0;
  void add(const EpisodeRecord& e) {
    eps.push_back(e);
    ++total;
    if (eps.size() > kEpisodeWindow) eps.pop_front();
  }
  double mean_return() const {
    double s = 0;
    for (const auto& e : eps) s += e.ret;
    return eps.empty() ? std::nan("") : s / static_cast<double>(eps.size());
  }
  double mean_length() const {
    double s = 0;
    for (const auto& e : eps) s += e.length;
    return eps.empty() ? std::nan("") : s / static_cast<double>(eps.size());
  }
  double success_rate() const {
    double s = 0;
    for (const auto& e : eps) s += e.success ? 1.0 : 0.0;
    return eps.empty() ? std::nan("") : s / static_cast<double>(eps.size());
  }
};

const char* kCsvHeader =
    "steps,wall_s,episodes,ep_return_mean,ep_length_mean,success_rate,steps_per_s,"
    "rollout_steps_per_s,eval_return,eval_success_rate,eval_median_time_s\n";

struct EvalResult {
  double mean_return = std::nan(""), success_rate = std::nan(""), median_time = std::nan("");
};

// Deterministic policy on a fixed episode set; fizzy goes through the evaluation harness
// (the same code path as `fizzy evaluate`).
EvalResult evaluate_policy(const Policy& policy, const TrainConfig& c, const Model* model) {
  EvalResult r;
  const std::uint64_t seed = derive_seed(c.seed, kEvalStream);
  if (c.env == "pendulum") {
    r.mean_return = evaluate_pendulum(policy, c.eval_episodes, seed).mean_return;
    return r;
  }
  EvaluationOptions eo;
  eo.threads = c.threads;
  IntegratorOptions io = rollout_integrator();
  io.contact = c.contact.empty() ? kTaskContactModel : parse_contact_model(c.contact);
  const auto results = run_trials(*model, policy_controller_factory(policy),
                                  analytic_simulator(io),
                                  random_trials(seed, c.eval_episodes), eo);
  const EvaluationSummary s = summarize(results);
  r.mean_return = s.mean_return;
  r.success_rate = s.success_rate;
  r.median_time = s.median_time;
  return r;
}

}  // namespace

std::optional<Algorithm> algorithm_named(const std::string& name) {
  if (name == "ppo") return Algorithm::kPpo;
  if (name == "sac") return Algorithm::kSac;
  return std::nullopt;
}

namespace {
// A --constants given to a Pendulum-v1 run would be silently ignored: the pendulum has no
// motor or VMC to take them.
constexpr const char* kConstantsFizzyOnly =
    "--constants applies to --env fizzy only (Pendulum-v1 has no motor or VMC constants)";
}  // namespace

bool TrainConfig::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!algorithm_named(algorithm)) return fail("--algorithm must be ppo or sac");
  if (env != "pendulum" && env != "fizzy") return fail("--env must be pendulum or fizzy");
  if (steps < 1) return fail("--steps must be >= 1");
  if (envs < 0 || envs > 4096) return fail("--envs must be in [1, 4096] (0: default)");
  if (threads < 1 || threads > 1024) return fail("--threads must be in [1, 1024]");
  if (out.empty()) return fail("--out is required");
  if (log_every < 0) return fail("--log-every must be >= 0");
  if (eval_every < 0) return fail("--eval-every must be >= 0");
  if (eval_episodes < 0) return fail("--eval-episodes must be >= 0");
  if (eval_every > 0 && eval_episodes == 0) return fail("--eval-every needs --eval-episodes");
  if (checkpoint_every < 0) return fail("--checkpoint-every must be >= 0");
  if (!options.is_object()) return fail("--options must hold a JSON object");
  if (!contact.empty() && contact != "rolling" && contact != "hybrid") {
    return fail("--contact: unknown contact model '" + contact + "' (allowed: rolling, hybrid)");
  }
  // (On --resume the env is the checkpoint's, checked once it is read.)
  if (contact == "hybrid" && env != "fizzy" && resume.empty()) {
    return fail("--contact applies to --env fizzy only");
  }
  if (!constants.empty() && env != "fizzy" && resume.empty()) return fail(kConstantsFizzyOnly);
  return true;
}

std::string TrainSummary::BriefReport() const {
  std::ostringstream s;
  const double rate = wall_seconds > 0 ? static_cast<double>(steps_this_run) / wall_seconds : 0.0;
  s << std::fixed << std::setprecision(1) << algorithm << " on " << env << ": " << steps
    << " steps, " << episodes << " episodes, " << wall_seconds << " s wall ("
    << std::setprecision(0) << rate << " steps/s; rollout " << std::setprecision(1)
    << rollout_seconds << " s, updates " << update_seconds << " s); last-100 return "
    << ep_return_mean;
  if (env == "fizzy") s << ", success " << 100.0 * success_rate << "%";
  if (std::isfinite(eval_return)) s << "; deterministic eval return " << eval_return;
  if (std::isfinite(eval_success_rate)) {
    s << ", success " << 100.0 * eval_success_rate << "%, median " << std::setprecision(2)
      << eval_median_time << " s";
  }
  return s.str();
}

nlohmann::json TrainSummary::ToJson() const { return json_fields::fields_to_json(*this); }

TrainSummary TrainSummary::FromJson(const nlohmann::json& j) {
  TrainSummary s;
  json_fields::fields_from_json(j, "training summary", s, json_fields::Missing::kRefuse,
                                json_fields::Unknown::kIgnore);
  return s;
}

EnvFactory make_env_factory(const std::string& env, const Model* model, ContactModel contact) {
  if (env == "pendulum") return [] { return std::make_unique<PendulumEnv>(); };
  if (env == "fizzy") {
    if (!model) throw std::invalid_argument("make_env_factory: fizzy needs a model");
    return [model, contact]() -> std::unique_ptr<Env> {
      return std::make_unique<FizzyEnv>(*model, TaskOptions{}, contact);
    };
  }
  throw InputError("--env '" + env + "' is unknown (allowed: pendulum, fizzy)");
}

TrainSummary train(const TrainConfig& config_in, std::ostream& log) {
  TrainConfig config = config_in;
  std::string why;
  if (!config.IsValid(&why)) throw InputError(why);
  // Never write over another run (as optimize refuses too): its checkpoint would be lost.
  if (config.resume.empty() && std::filesystem::exists(config.out / "checkpoint.json")) {
    throw InputError("--out: '" + config.out.string() + "' already holds a run; continue it with --resume " +
                     config.out.string() + " or choose another folder");
  }

  nlohmann::json checkpoint;
  // The constants the run is trained under (config.constants, or the checkpoint's).
  ModelConstants resolved_constants =
      config_in.constants.empty() ? ModelConstants{} : constants_preset(config_in.constants);
  std::string csv_prefix;
  double wall_before = 0.0;
  long episodes_before = 0;
  std::int64_t steps_before = 0;  // the checkpoint's trainer.steps
  if (!config.resume.empty()) {
    checkpoint = checkpoint::read_checkpoint(config.resume / "checkpoint.json", kCheckpointFormat,
                                             {"config", "wall_seconds_total", "episodes_total", "trainer"});
    // The checkpoint's fields get the same checks as fresh options (a damaged or hand-edited
    // checkpoint is an input error, not a crash or a silently different run).
    try {
      const auto& c = checkpoint.at("config");
      config.algorithm = c.at("algorithm").get<std::string>();
      config.env = c.at("env").get<std::string>();
      config.design = c.at("design").get<std::string>();
      config.seed = c.at("seed").get<std::uint64_t>();
      config.envs = c.at("envs").get<int>();
      config.options = c.at("options");
      // The contact model is part of the dynamics the policy was trained on: continuing
      // under another would mix two tasks in one run. (Checkpoints from before the flag
      // were all rolling.)
      const ContactModel ck_contact =
          recorded_contact(c, resume_record_where(config.resume / "checkpoint.json", "config"));
      require_recorded_contact(config_in.contact.empty() ? ck_contact : parse_contact_model(config_in.contact),
                               ck_contact, config.resume.string());
      config.contact = to_string(ck_contact);
      if (config.env != "fizzy" && !config_in.constants.empty()) throw InputError(kConstantsFizzyOnly);
      // The motor constants likewise (checkpoints from before the flag: the SPEC set).
      const nlohmann::json ck_constants = c.contains("constants") ? c.at("constants") : ModelConstants{}.ToJson();
      if (!config_in.constants.empty() && constants_preset(config_in.constants).ToJson() != ck_constants) {
        throw InputError("--constants " + config_in.constants + ": the run in '" + config.resume.string() +
                         "' was trained with other constants (" + ck_constants.dump() + ")");
      }
      resolved_constants = ModelConstants::FromJson(ck_constants);
      wall_before = checkpoint.at("wall_seconds_total").get<double>();
      episodes_before = checkpoint.at("episodes_total").get<long>();
      if (!checkpoint.at("trainer").is_object()) throw InputError("--resume: checkpoint field 'trainer' must be an object");
      steps_before = checkpoint.at("trainer").at("steps").get<std::int64_t>();
      if (steps_before < 0) throw InputError("--resume: checkpoint field 'trainer.steps' must be >= 0");
    } catch (const nlohmann::json::exception& e) {
      throw InputError(std::string("--resume: malformed checkpoint: ") + e.what());
    }
    if (!std::isfinite(wall_before) || wall_before < 0 || episodes_before < 0) {
      throw InputError("--resume: checkpoint fields 'wall_seconds_total' and 'episodes_total' must be >= 0");
    }
    if (config.envs < 1 || !config.IsValid(&why)) {
      throw InputError("--resume: checkpoint config: " + (config.envs < 1 ? "envs must be in [1, 4096]" : why));
    }
    // progress.csv as of the checkpoint (a kill after the CSV's rename and before the
    // checkpoint's leaves the file ahead of it; a damaged file is not used).
    csv_prefix = checkpoint::companion_text(checkpoint, "progress.csv");
    if (csv_prefix.empty()) {  // a checkpoint from before companions were stored
      const auto csv = config.resume / "progress.csv";
      if (std::filesystem::exists(csv)) {
        csv_prefix = read_text_file(csv);
        if (csv_prefix.rfind(kCsvHeader, 0) != 0) {
          log << "warning: " << csv.string() << " is not a progress file; starting a new one\n";
          csv_prefix.clear();
        }
      }
    } else if (csv_prefix.rfind(kCsvHeader, 0) != 0) {
      throw InputError("--resume: checkpoint field 'files.progress.csv' is not a progress file");
    }
  }
  // Killed after the final checkpoint (the commit point) but before every file was in place:
  // the run is complete, so its files are restored from the checkpoint and nothing is
  // retrained (a rerun must finish the run, not refuse "--steps N is not beyond N").
  if (!checkpoint.is_null() && checkpoint.value("complete", false) &&
      steps_before == config.steps &&
      !checkpoint::companion_text(checkpoint, "summary.json").empty()) {
    ensure_output_folder(config.out, "--out");
    const FolderLock out_lock(config.out, "--out");
    write_json_atomic(config.out / "config.json", checkpoint.at("config"));
    checkpoint::restore_files(config.out, checkpoint);
    if (!std::filesystem::equivalent(config.out, config.resume)) {
      write_json_atomic(config.out / "checkpoint.json", checkpoint);
    }
    TrainSummary s = TrainSummary::FromJson(parse_json_text(
        checkpoint::companion_text(checkpoint, "summary.json"), "checkpoint field 'files.summary.json'"));
    s.steps_this_run = 0;
    s.wall_seconds = 0.0;
    log << config.algorithm << " " << config.env << ": already complete at " << s.steps
        << " steps (final checkpoint); files restored from it\n";
    return s;
  }

  // Options first, so that a bad option fails before anything is built or written.
  const LearnerOptions options =
      learner_options(*algorithm_named(config.algorithm), config.options, config.env == "pendulum");
  if (config.envs == 0) {
    config.envs = config.env == "fizzy" ? 16 : std::visit([](const auto& o) { return pendulum_envs(o); }, options);
  }
  const double obs = config.env == "fizzy" ? kObsDim : 3, per_transition = 8.0 * (2 * obs + 8);
  std::visit([&](const auto& o) { check_memory(o, config.envs, per_transition); }, options);
  const ArchitectureOptions& net =
      std::visit([](const auto& o) -> const ArchitectureOptions& { return o.network; }, options);
  if (config.env == "fizzy" && net.kind == "two_branch" && net.goal_dim != 2) {
    throw InputError("network.goal_dim must be 2 for fizzy (the goal vector)");
  }
  if (config.env == "pendulum" && net.kind == "two_branch") {
    throw InputError("network.kind two_branch needs a goal vector; use mlp for pendulum");
  }
  // One const model shared by all envs and the evaluation (const model, mutable data).
  // Loaded before --out is created, so a bad --design leaves no empty folder behind.
  std::unique_ptr<const Model> model;
  if (config.env == "fizzy") {
    model = std::make_unique<const Model>(load_design_arg(config.design, resolved_constants.motor()));
  }
  ensure_output_folder(config.out, "--out");
  // One writer per run folder: a second `train` on it (or a stage engine's rerun while an
  // orphaned trainer still runs) is refused instead of interleaving checkpoints.
  const FolderLock out_lock(config.out, "--out");
  // The task's model for a new fizzy run (a resume has the checkpoint's by now); Pendulum
  // has no contact and keeps the "rolling" its config.json always had.
  if (config.contact.empty()) config.contact = config.env == "fizzy" ? to_string(kTaskContactModel) : "rolling";
  const EnvFactory factory =
      make_env_factory(config.env, model.get(), parse_contact_model(config.contact));
  std::vector<std::unique_ptr<Env>> envs;
  for (int i = 0; i < config.envs; ++i) envs.push_back(factory());
  ThreadPool pool(config.threads);
  // A resumed run draws fresh episode seeds from (seed, steps done).
  const std::uint64_t env_seed = steps_before == 0
                                     ? derive_seed(config.seed, kEnvStream)
                                     : derive_seed(derive_seed(config.seed, kEnvStream),
                                                   static_cast<std::uint64_t>(steps_before));
  VecEnv venv(std::move(envs), env_seed, pool);
  const std::unique_ptr<Learner> learner =
      std::visit([&](const auto& o) { return make_learner(o, venv, config); }, options);
  if (!checkpoint.is_null()) learner->LoadState(checkpoint.at("trainer"));
  if (learner->steps() >= config.steps) {
    throw InputError("--steps " + std::to_string(config.steps) + " is not beyond the checkpoint's " +
                     std::to_string(learner->steps()) + " steps");
  }
  const std::int64_t log_every =
      config.log_every > 0 ? config.log_every
                           : std::max<std::int64_t>(learner->iteration_steps(), config.steps / 200);

  nlohmann::json run_config = {{"algorithm", config.algorithm}, {"env", config.env},
                               {"design", config.design},       {"seed", config.seed},
                               {"envs", config.envs},           {"options", learner->options()},
                               {"contact", config.contact},     {"constants", resolved_constants.ToJson()}};
  write_json_atomic(config.out / "config.json", run_config);

  std::ostringstream csv;
  csv << std::setprecision(10);
  if (csv_prefix.empty()) {
    csv << kCsvHeader;
  } else {
    csv << csv_prefix;
  }
  Window window;
  window.total = episodes_before;
  const RunClock clock(wall_before);
  auto wall = [&] { return clock.session(); };
  const std::int64_t steps0 = learner->steps();

  // policy.json and progress.csv first, checkpoint.json last (the commit point); the
  // checkpoint holds both, so a resume or a stage engine restores them as they were.
  auto save_checkpoint = [&](bool complete, const std::string& summary_json) {
    nlohmann::json ck = {{"format", kCheckpointFormat.name},
                         {"version", kCheckpointFormat.version},
                         {"config", run_config},
                         {"wall_seconds_total", clock.total()},
                         {"episodes_total", window.total},
                         {"complete", complete},
                         {"trainer", learner->SaveState()}};
    std::vector<checkpoint::Companion> files = {
        {"policy.json", learner->policy(config.env).ToJson().dump() + "\n"}, {"progress.csv", csv.str()}};
    if (!summary_json.empty()) files.emplace_back("summary.json", summary_json);
    checkpoint::write_checkpoint(config.out, std::move(ck), files);
  };

  // A learner stops at whole iterations (PPO: rollouts of n_steps x envs, as SB3's
  // total_timesteps), so the progress line counts toward the rounded-up total and says so once.
  const std::int64_t per_iteration = learner->iteration_steps();
  const std::int64_t planned = (config.steps + per_iteration - 1) / per_iteration * per_iteration;
  if (planned != config.steps && learner->steps() < config.steps) {
    log << config.algorithm << " " << config.env << ": --steps " << config.steps << " runs as "
        << planned << " (whole iterations of " << per_iteration << " steps)\n";
  }
  std::int64_t next_log = (learner->steps() / log_every + 1) * log_every;
  std::int64_t next_ck = config.checkpoint_every > 0
                             ? (learner->steps() / config.checkpoint_every + 1) * config.checkpoint_every
                             : -1;
  std::int64_t next_eval = config.eval_every > 0
                               ? (learner->steps() / config.eval_every + 1) * config.eval_every
                               : -1;
  EvalResult last_eval;
  std::int64_t last_eval_steps = -1;
  bool logged_last = false;
  auto log_row = [&](const EvalResult* ev) {
    const double w = wall();
    const double done = static_cast<double>(learner->steps() - steps0);
    const double sps = w > 0 ? done / w : 0.0;
    const double rsps = learner->times().rollout_seconds > 0 ? done / learner->times().rollout_seconds : 0.0;
    csv << learner->steps() << "," << wall_before + w << "," << window.total << ","
        << window.mean_return() << "," << window.mean_length() << ","
        << csv_number(config.env == "fizzy" ? window.success_rate() : NAN)
        << "," << sps << "," << rsps << "," << csv_number(ev ? ev->mean_return : NAN) << ","
        << csv_number(ev ? ev->success_rate : NAN) << "," << csv_number(ev ? ev->median_time : NAN)
        << "\n";
    log << config.algorithm << " " << config.env << ": steps " << learner->steps() << "/"
        << planned << "  " << std::fixed << std::setprecision(0) << sps << " steps/s"
        << " (rollout " << rsps << ")  return " << std::setprecision(1) << window.mean_return();
    if (config.env == "fizzy") log << "  success " << 100.0 * window.success_rate() << "%";
    log << "  episodes " << window.total;
    if (ev) {
      log << "  | eval return " << ev->mean_return;
      if (config.env == "fizzy") {
        log << " success " << 100.0 * ev->success_rate << "% median " << std::setprecision(2)
            << ev->median_time << " s";
      }
    }
    log << "\n" << std::defaultfloat;
    log.flush();
  };
  while (learner->steps() < config.steps) {
    learner->iterate();
    for (const auto& e : learner->take_episodes()) window.add(e);
    logged_last = false;
    const bool eval_now = next_eval > 0 && learner->steps() >= next_eval;
    if (eval_now) {
      // The evaluated policy is kept (snapshots/policy_<steps>.json) so that any point of the
      // curve can be re-evaluated, e.g. the first one past a success target.
      const Policy snapshot = learner->policy(config.env);
      std::filesystem::create_directories(config.out / "snapshots");
      snapshot.Save(config.out / "snapshots" / ("policy_" + std::to_string(learner->steps()) + ".json"));
      last_eval = evaluate_policy(snapshot, config, model.get());
      last_eval_steps = learner->steps();
      while (next_eval <= learner->steps()) next_eval += config.eval_every;
    }
    if (learner->steps() >= next_log || eval_now) {
      log_row(eval_now ? &last_eval : nullptr);
      logged_last = true;
      while (next_log <= learner->steps()) next_log += log_every;
    }
    // The checkpoint at the budget is the final one, written after the loop (complete).
    if (next_ck > 0 && learner->steps() >= next_ck && learner->steps() < config.steps) {
      save_checkpoint(false, "");
      while (next_ck <= learner->steps()) next_ck += config.checkpoint_every;
    }
  }
  EvalResult final_eval;
  if (config.eval_episodes > 0 && last_eval_steps == learner->steps()) {
    final_eval = last_eval;  // the loop's last row already holds this evaluation
  } else if (config.eval_episodes > 0) {
    final_eval = evaluate_policy(learner->policy(config.env), config, model.get());
    if (logged_last) {
      // Replace the last row's empty eval columns rather than repeating the row.
      std::string text = csv.str();
      text.erase(text.rfind('\n', text.size() - 2) + 1);
      csv.str("");
      csv << text;
    }
    log_row(&final_eval);
  } else if (!logged_last) {
    log_row(nullptr);
  }

  TrainSummary s;
  s.algorithm = config.algorithm;
  s.env = config.env;
  s.steps = learner->steps();
  s.steps_this_run = s.steps - steps0;
  s.episodes = window.total;
  s.wall_seconds = clock.session();
  s.rollout_seconds = learner->times().rollout_seconds;
  s.update_seconds = learner->times().update_seconds;
  s.ep_return_mean = window.mean_return();
  s.success_rate = config.env == "fizzy" ? window.success_rate() : std::nan("");  // no success notion
  s.eval_return = final_eval.mean_return;
  s.eval_success_rate = final_eval.success_rate;
  s.eval_median_time = final_eval.median_time;
  nlohmann::json sj = s.ToJson();
  sj["wall_seconds_total"] = clock.before() + s.wall_seconds;
  sj["threads"] = config.threads;
  sj["envs"] = config.envs;
  sj["seed"] = config.seed;
  sj["eval_episodes"] = config.eval_episodes;
  // summary.json is the final checkpoint's companion (written just before its commit), so
  // a run killed after the commit restores it on the rerun.
  save_checkpoint(true, sj.dump(2) + "\n");
  return s;
}

}  // namespace fizzy::learning
