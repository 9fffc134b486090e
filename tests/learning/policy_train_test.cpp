#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <iostream>
#include <sstream>

#include "common/error.hpp"
#include "common/io.hpp"
#include "learning/pendulum.hpp"
#include "learning/pendulum_eval.hpp"
#include "controllers/evaluation.hpp"
#include "dynamics/design.hpp"
#include "dynamics/simulator.hpp"
#include "learning/fizzy_env.hpp"
#include "learning/policy.hpp"
#include "learning/policy_controller.hpp"
#include "learning/ppo.hpp"
#include "learning/sac.hpp"
#include "learning/train.hpp"

using namespace fizzy;
using namespace fizzy::learning;

namespace {

std::vector<std::unique_ptr<Env>> pendulums(int n) {
  std::vector<std::unique_ptr<Env>> envs;
  for (int i = 0; i < n; ++i) envs.push_back(std::make_unique<PendulumEnv>());
  return envs;
}

PpoOptions small_ppo() {
  PpoOptions o = PpoOptions::Pendulum();
  o.n_steps = 32;
  o.batch_size = 16;
  o.n_epochs = 2;
  o.network.hidden = {8, 8};
  return o;
}

SacOptions small_sac() {
  SacOptions o = SacOptions::Pendulum();
  o.batch_size = 16;
  o.learning_starts = 16;
  o.buffer_size = 1000;
  o.gradient_steps = 2;
  o.normalize_obs = true;  // exercise the normalizer paths too
  o.normalize_reward = true;
  o.network.hidden = {8, 8};
  return o;
}

std::filesystem::path temp_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("fizzy_learning_test_" + name);
  std::filesystem::remove_all(p);
  return p;
}

}  // namespace

TEST_CASE("PPO and SAC results do not depend on the thread count", "[learning][determinism]") {
  auto ppo_state = [](int threads) {
    ThreadPool pool(threads);
    VecEnv env(pendulums(4), 3, pool);
    PpoTrainer t(small_ppo(), env, 21);
    for (int k = 0; k < 3; ++k) t.iterate();
    return t.SaveState();
  };
  CHECK(ppo_state(1) == ppo_state(3));
  auto sac_state = [](int threads) {
    ThreadPool pool(threads);
    VecEnv env(pendulums(4), 3, pool);
    SacTrainer t(small_sac(), env, 21);
    for (int k = 0; k < 12; ++k) t.iterate();
    return t.SaveState();
  };
  const auto a = sac_state(1), b = sac_state(2);
  CHECK(a == b);
  CHECK(a.at("adam_q1").at("t").get<int>() > 0);  // updates did happen
  // A different seed gives a different run.
  ThreadPool pool(1);
  VecEnv env(pendulums(4), 3, pool);
  SacTrainer t(small_sac(), env, 22);
  for (int k = 0; k < 12; ++k) t.iterate();
  CHECK(t.SaveState() != a);
}

TEST_CASE("PPO linear learning-rate schedule reaches zero at the horizon", "[learning][ppo]") {
  ThreadPool pool(1);
  VecEnv env(pendulums(4), 3, pool);
  PpoOptions o = small_ppo();
  o.lr_schedule = "linear";
  PpoTrainer t(o, env, 5);
  const std::int64_t per_iteration = static_cast<std::int64_t>(o.n_steps) * 4;
  t.set_schedule_horizon(2 * per_iteration);
  const auto p0 = t.SaveState().at("actor");
  t.iterate();  // updates after per_iteration steps: lr = lr0 / 2
  CHECK(t.current_learning_rate() == Approx(0.5 * o.learning_rate));
  const auto p1 = t.SaveState().at("actor");
  t.iterate();  // at the horizon: lr = 0, the update leaves the parameters alone
  CHECK(t.current_learning_rate() == 0.0);
  CHECK(p1 != p0);
  CHECK(t.SaveState().at("actor") == p1);
  o.lr_schedule = "cosine";
  CHECK_FALSE(o.IsValid());
}

TEST_CASE("Policy save/load round trip gives bit-identical actions", "[learning][policy]") {
  ThreadPool pool(1);
  VecEnv env(pendulums(4), 3, pool);
  PpoTrainer ppo(small_ppo(), env, 1);
  ppo.iterate();
  SacTrainer sac(small_sac(), env, 1);
  for (int k = 0; k < 8; ++k) sac.iterate();
  const auto dir = temp_dir("policy");
  std::filesystem::create_directories(dir);
  Rng rng(4);
  for (const Policy& p : {ppo.policy("pendulum"), sac.policy("pendulum")}) {
    p.Save(dir / "policy.json");
    const auto q = load_policy(dir);  // folder form
    Eigen::MatrixXd obs(3, 50);
    for (Eigen::Index j = 0; j < obs.cols(); ++j)
      for (Eigen::Index i = 0; i < 3; ++i) obs(i, j) = rng.normal(0.0, 3.0);
    const Eigen::MatrixXd a = p.actions(obs), b = q->actions(obs);
    CHECK((a - b).cwiseAbs().maxCoeff() == 0.0);  // bit-identical
    CHECK(a.cwiseAbs().maxCoeff() <= 2.0);        // inside the torque bounds
    // Single observations too (Eigen's matrix-vector path sums in another order than the
    // batched product, so compare single with single).
    CHECK(q->act(obs.col(0)) == p.act(obs.col(0)));
    CHECK(q->act(obs.col(0)) == Approx(a(0, 0)).epsilon(1e-12));
    CHECK(q->algorithm() == p.algorithm());
  }
  nlohmann::json bad = ppo.policy("pendulum").ToJson();
  bad["version"] = 99;
  CHECK_THROWS_AS(Policy::FromJson(bad), InputError);
  std::filesystem::remove_all(dir);
}

TEST_CASE("Training run writes its files and --resume continues it", "[learning][train]") {
  const auto dir = temp_dir("train");
  TrainConfig c;
  c.algorithm = "ppo";
  c.env = "pendulum";
  c.steps = 2 * 4 * 32;
  c.seed = 5;
  c.out = dir;
  c.options = {{"n_steps", 32}, {"batch_size", 32}, {"n_epochs", 1}, {"network", {{"kind", "mlp"}, {"hidden", {8}}}}};
  std::ostringstream log;
  const TrainSummary s = train(c, log);
  CHECK(s.steps == 256);
  for (const char* f : {"policy.json", "checkpoint.json", "progress.csv", "summary.json", "config.json"}) {
    CHECK(std::filesystem::exists(dir / f));
  }
  CHECK(log.str().find("steps/s") != std::string::npos);
  TrainConfig r;
  r.steps = 4 * 4 * 32;
  r.out = dir;
  r.resume = dir;
  const TrainSummary s2 = train(r, log);
  CHECK(s2.steps == 512);
  CHECK(s2.steps_this_run == 256);
  const std::string csv = read_text_file(dir / "progress.csv");
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 5);  // header + 4 rows
  CHECK(read_json_file(dir / "config.json").at("options").at("n_steps") == 32);
  // The same budget again: the run is complete (as after a kill past its final checkpoint),
  // so its files are restored and nothing is retrained.
  const std::string policy = read_text_file(dir / "policy.json");
  std::filesystem::remove(dir / "summary.json");
  const TrainSummary s3 = train(r, log);
  CHECK(s3.steps == 512);
  CHECK(s3.steps_this_run == 0);
  CHECK(s3.episodes == s2.episodes);
  CHECK(read_text_file(dir / "policy.json") == policy);
  CHECK(read_json_file(dir / "summary.json").at("steps") == 512);
  // Fewer steps than the checkpoint holds: refused.
  r.steps = 2 * 4 * 32;
  CHECK_THROWS_AS(train(r, log), InputError);
  // Pendulum evaluation of the trained policy.
  std::ostringstream out;
  evaluate_pendulum_command((dir / "policy.json").string(), 3, 0, true, out);
  const auto j = nlohmann::json::parse(out.str());
  CHECK(j.at("episodes") == 3);
  CHECK(j.at("mean_return").get<double>() < 0.0);
  std::filesystem::remove_all(dir);
}

TEST_CASE("PPO rounds a budget up to whole rollouts and its progress line says so", "[learning][train]") {
  const auto dir = temp_dir("train_round");
  TrainConfig c;
  c.algorithm = "ppo";
  c.env = "pendulum";
  c.steps = 3 * 4 * 32 - 100;  // 284: not a whole number of 4 x 32 rollouts
  c.seed = 5;
  c.out = dir;
  c.options = {{"n_steps", 32}, {"batch_size", 32}, {"n_epochs", 1}, {"network", {{"kind", "mlp"}, {"hidden", {8}}}}};
  std::ostringstream log;
  const TrainSummary s = train(c, log);
  CHECK(s.steps == 384);
  const std::string text = log.str();
  CHECK(text.find("--steps 284 runs as 384 (whole iterations of 128 steps)") != std::string::npos);
  CHECK(text.find("steps 384/384") != std::string::npos);
  CHECK(text.find("/284") == std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST_CASE("Training checkpoints: commit point, companions restored, damaged fields refused", "[learning][train]") {
  const auto dir = temp_dir("train_ckpt");
  TrainConfig c;
  c.algorithm = "ppo";
  c.env = "pendulum";
  c.steps = 2 * 4 * 32;
  c.checkpoint_every = 4 * 32;
  c.seed = 5;
  c.out = dir;
  c.options = {{"n_steps", 32}, {"batch_size", 32}, {"n_epochs", 1}, {"network", {{"kind", "mlp"}, {"hidden", {8}}}}};
  std::ostringstream log;
  train(c, log);
  const nlohmann::json ck = read_json_file(dir / "checkpoint.json");
  // The final checkpoint is marked complete and holds the files as written with it.
  CHECK(ck.at("complete") == true);
  CHECK(ck.at("files").at("progress.csv") == read_text_file(dir / "progress.csv"));
  CHECK(ck.at("files").at("policy.json") == read_text_file(dir / "policy.json"));
  const std::string rows = read_text_file(dir / "progress.csv");
  // A kill between the CSV's rename and the checkpoint's (the CSV ahead), or a damaged CSV:
  // the resume continues from the checkpoint's rows, none lost, none doubled.
  write_text_atomic(dir / "progress.csv", rows + "999,1,2,3\ngarbage");
  TrainConfig r;
  r.steps = 3 * 4 * 32;
  r.out = dir;
  r.resume = dir;
  train(r, log);
  const std::string resumed = read_text_file(dir / "progress.csv");
  CHECK(resumed.rfind(rows, 0) == 0);
  CHECK(std::count(resumed.begin(), resumed.end(), '\n') == std::count(rows.begin(), rows.end(), '\n') + 1);
  // Checkpoint fields get the checks fresh options get: exit-2 errors, not crashes.
  const nlohmann::json good = read_json_file(dir / "checkpoint.json");
  auto refused = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& says) {
    nlohmann::json bad = good;
    edit(bad);
    write_text_atomic(dir / "checkpoint.json", bad.dump());
    TrainConfig rr = r;
    rr.steps = 10 * 4 * 32;
    INFO(says);
    CHECK_THROWS_AS(train(rr, log), InputError);
    CHECK_THROWS_WITH(train(rr, log), Catch::Contains(says));
  };
  refused([](nlohmann::json& j) { j["config"]["envs"] = -1; }, "envs");
  refused([](nlohmann::json& j) { j["config"]["envs"] = 100000; }, "--envs must be in [1, 4096]");
  refused([](nlohmann::json& j) { j["config"]["algorithm"] = "dqn"; }, "--algorithm must be ppo or sac");
  refused([](nlohmann::json& j) { j["config"] = "a string"; }, "malformed checkpoint");
  refused([](nlohmann::json& j) { j["trainer"] = 3; }, "'trainer' must be an object");
  refused([](nlohmann::json& j) { j["trainer"]["steps"] = -5; }, "'trainer.steps' must be >= 0");
  refused([](nlohmann::json& j) { j["wall_seconds_total"] = -1.0; }, "wall_seconds_total");
  refused([](nlohmann::json& j) { j["version"] = 2; }, "is not a fizzy-checkpoint checkpoint (version 1)");
  refused([](nlohmann::json& j) { j["files"]["progress.csv"] = "not,a,progress,file\n"; }, "not a progress file");
  // A malformed contact model: the wording of every resuming command, naming file and record.
  refused([](nlohmann::json& j) { j["config"]["contact"] = "soft"; },
          resume_record_where(dir / "checkpoint.json", "config") +
              ": \"contact\" must be \"rolling\" or \"hybrid\" (absent: rolling), not \"soft\"");
  std::filesystem::remove_all(dir);
}

TEST_CASE("Training configuration errors are InputErrors", "[learning][train]") {
  TrainConfig c;
  c.steps = 10;
  c.out = temp_dir("bad");
  c.algorithm = "dqn";
  CHECK_THROWS_AS(train(c, std::cerr), InputError);
  c.algorithm = "sac";
  c.options = {{"learning_rate", -1.0}};
  CHECK_THROWS_AS(train(c, std::cerr), InputError);
  c.options = {{"network", {{"kind", "two_branch"}}}};
  CHECK_THROWS_AS(train(c, std::cerr), InputError);  // pendulum has no goal vector
  CHECK_FALSE(std::filesystem::exists(c.out));      // nothing written
}

TEST_CASE("A Fizzy policy runs in the evaluation harness; a Pendulum policy is refused",
          "[learning][policy]") {
  const Model model(preset_design("original"));
  ThreadPool pool(1);
  std::vector<std::unique_ptr<Env>> envs;
  for (int i = 0; i < 2; ++i) envs.push_back(std::make_unique<FizzyEnv>(model));
  VecEnv env(std::move(envs), 1, pool);
  PpoOptions o;  // the paper's two-branch network
  o.n_steps = 8;
  o.batch_size = 8;
  o.n_epochs = 1;
  PpoTrainer t(o, env, 3);
  t.iterate();
  const Policy p = t.policy("fizzy");
  EvaluationOptions eo;
  eo.threads = 1;
  const auto trials = random_trials(5, 2);
  const auto results = run_trials(model, policy_controller_factory(p),
                                  analytic_simulator(rollout_integrator()), trials, eo);
  REQUIRE(results.size() == 2);
  // The harness's return equals the return of the same deterministic policy in FizzyEnv.
  FizzyEnv direct(model);
  Eigen::VectorXd obs(kObsDim);
  GoalTask probe(model, TaskOptions{}, analytic_simulator(rollout_integrator())(model));
  const TaskStart start = sample_task_start(model, TaskOptions{}, trials[0].seed);
  Observation ob = probe.reset(start.x0, start.target);
  double ret = 0.0;
  for (;;) {
    const StepResult r = probe.step(p.act(ob));
    ret += r.reward;
    ob = r.obs;
    if (r.done) break;
  }
  CHECK(results[0].episode_return == Approx(ret).epsilon(1e-12));

  ThreadPool pool2(1);
  VecEnv penv(pendulums(2), 1, pool2);
  PpoTrainer pt(small_ppo(), penv, 1);
  const Policy pp = pt.policy("pendulum");
  CHECK_THROWS_AS(policy_controller_factory(pp), InputError);
}

TEST_CASE("Deterministic evaluations fill the eval columns", "[learning][train]") {
  const auto dir = temp_dir("eval");
  TrainConfig c;
  c.algorithm = "sac";
  c.env = "pendulum";
  c.steps = 300;
  c.out = dir;
  c.eval_every = 150;
  c.eval_episodes = 2;
  c.options = {{"batch_size", 16}, {"learning_starts", 100}, {"network", {{"kind", "mlp"}, {"hidden", {8}}}}};
  std::ostringstream log;
  const TrainSummary s = train(c, log);
  CHECK(std::isfinite(s.eval_return));
  const std::string csv = read_text_file(dir / "progress.csv");
  CHECK(csv.find("eval_return") != std::string::npos);
  CHECK(log.str().find("eval return") != std::string::npos);
  // Two evaluations (150 and 300 steps), one row each.
  const auto rows = std::count(csv.begin(), csv.end(), '\n') - 1;
  CHECK(rows >= 2);
  std::filesystem::remove_all(dir);
}

TEST_CASE("SAC improves on Pendulum in a short run", "[learning][slow]") {
  // 4000 steps with a small network: the swing-up is usually found after ~3000 steps
  // (docs/learning.md); the deterministic return must improve by a wide margin.
  ThreadPool pool(1);
  VecEnv env(pendulums(1), 8, pool);
  SacOptions o = SacOptions::Pendulum();
  o.network.hidden = {32, 32};
  SacTrainer t(o, env, 8);
  const double before = evaluate_pendulum(t.policy("pendulum"), 10, 77).mean_return;
  while (t.steps() < 4000) t.iterate();
  const double after = evaluate_pendulum(t.policy("pendulum"), 10, 77).mean_return;
  INFO("before " << before << " after " << after);
  CHECK(after > before + 300.0);
  CHECK(after > -700.0);
}

TEST_CASE("PPO learns the Fizzy goal task in a short run", "[learning][slow]") {
  // The paper's settings, 400k steps (~15 s on 2 cores): the untrained policy reaches
  // ~5 % of 100 targets, docs/learning.md's runs pass 60 % by 500k steps.
  const Model model(preset_design("original"));
  const EnvFactory factory = make_env_factory("fizzy", &model);
  std::vector<std::unique_ptr<Env>> envs;
  for (int i = 0; i < 16; ++i) envs.push_back(factory());
  ThreadPool pool(2);
  VecEnv env(std::move(envs), 4, pool);
  PpoTrainer t(PpoOptions{}, env, 4);
  auto success = [&] {
    EvaluationOptions eo;
    eo.threads = 2;
    const auto policy = t.policy("fizzy");
    return summarize(run_trials(model, policy_controller_factory(policy),
                                analytic_simulator(rollout_integrator()), random_trials(99, 100), eo))
        .success_rate;
  };
  const double before = success();
  while (t.steps() < 400000) t.iterate();
  const double after = success();
  INFO("success before " << before << " after " << after);
  CHECK(before < 0.2);
  CHECK(after > 0.4);
}

TEST_CASE("summary.json as written before the field list reads back and is written again byte for byte",
          "[learning][train][options]") {
  // `fizzy train --env fizzy --algorithm ppo --steps 4096 --seed 3 --eval-episodes 10` and
  // `--env pendulum --algorithm sac --steps 1500 --seed 3 --eval-episodes 2` (nulls: no
  // success notion on pendulum), as this session's binary wrote them before the change. The
  // file also records the run's settings (threads, envs, seed, ...), which FromJson ignores.
  const std::string ppo = R"({
  "algorithm": "ppo",
  "env": "fizzy",
  "envs": 16,
  "ep_return_mean": -101.15641162073626,
  "episodes": 17,
  "eval_episodes": 10,
  "eval_median_time_s": 20.0,
  "eval_return": -102.04003626310525,
  "eval_success_rate": 0.0,
  "rollout_seconds": 0.093957205,
  "seed": 3,
  "steps": 4096,
  "steps_this_run": 4096,
  "success_rate": 0.11764705882352941,
  "threads": 1,
  "update_seconds": 0.269000806,
  "wall_seconds": 0.504005751,
  "wall_seconds_total": 0.504005751
})" "\n";
  const std::string sac = R"({
  "algorithm": "sac",
  "env": "pendulum",
  "envs": 1,
  "ep_return_mean": -1508.523216376159,
  "episodes": 7,
  "eval_episodes": 2,
  "eval_median_time_s": null,
  "eval_return": -1282.7040782261686,
  "eval_success_rate": null,
  "rollout_seconds": 0.010412752999999992,
  "seed": 3,
  "steps": 1500,
  "steps_this_run": 1500,
  "success_rate": null,
  "threads": 1,
  "update_seconds": 1.6676712680000005,
  "wall_seconds": 1.701898422,
  "wall_seconds_total": 1.701898422
})" "\n";
  for (const std::string& before : {ppo, sac}) {
    const nlohmann::json file = nlohmann::json::parse(before);
    const TrainSummary s = TrainSummary::FromJson(file);
    nlohmann::json again = s.ToJson();
    for (const auto& [key, value] : file.items()) {
      if (!again.contains(key)) again[key] = value;
    }
    CHECK(again.dump(2) + "\n" == before);
  }
  nlohmann::json j = nlohmann::json::parse(sac);
  j.erase("steps");
  CHECK_THROWS_WITH(TrainSummary::FromJson(j), "missing field 'training summary.steps'");
  j = nlohmann::json::parse(sac);
  j["wall_seconds"] = nullptr;
  CHECK_THROWS_WITH(TrainSummary::FromJson(j), "'training summary.wall_seconds' must be a number");
}
