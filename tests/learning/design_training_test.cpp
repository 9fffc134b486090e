#include <catch2/catch.hpp>

#include <filesystem>
#include <sstream>
#include <string>

#include "common/error.hpp"
#include "common/io.hpp"
#include "controllers/evaluation.hpp"
#include "dynamics/design.hpp"
#include "dynamics/model.hpp"
#include "learning/design_training.hpp"
#include "learning/policy_controller.hpp"
#include "learning/train.hpp"

using namespace fizzy;
using namespace fizzy::learning;

namespace {

// A budget of two rollouts on two lanes with a small network: seconds, not minutes.
DesignTrainingOptions tiny() {
  DesignTrainingOptions o;
  o.envs = 2;
  o.ppo.n_steps = 64;
  o.ppo.batch_size = 64;
  o.ppo.n_epochs = 1;
  o.steps = 2 * 2 * 64;
  o.eval_trials = 6;
  return o;
}

// The independent path: the training driver behind `fizzy train` with the same seed (42),
// envs and options as `o`, under `contact` (empty: rolling); the policy it writes.
std::unique_ptr<Policy> train_by_driver(const DesignTrainingOptions& o, const std::string& tag,
                                        const std::string& contact = "") {
  const auto dir = std::filesystem::temp_directory_path() / ("fizzy_design_training_" + tag);
  std::filesystem::remove_all(dir);
  TrainConfig c;
  c.algorithm = "ppo";
  c.env = "fizzy";
  c.design = "original";
  c.steps = o.steps;
  c.envs = o.envs;
  c.seed = 42;
  c.out = dir;
  c.contact = contact;
  c.options = o.ppo.ToJson();
  std::ostringstream log;
  train(c, log);
  auto policy = load_policy(dir / "policy.json");
  std::filesystem::remove_all(dir);
  return policy;
}

}  // namespace

TEST_CASE("train_and_score trains the policy `fizzy train` trains with the same seed",
          "[learning][design_training]") {
  const DesignTrainingOptions o = tiny();
  const auto trials = random_trials(11, o.eval_trials);
  std::unique_ptr<Policy> policy;
  const DesignTrainingResult r = train_and_score(preset_design("original"), o, 42, trials, 1, &policy);
  CHECK(r.steps == o.steps);

  const auto by_driver = train_by_driver(o, "test");
  REQUIRE(policy);
  // Same policy: identical actions on a spread of observations (the policy file prints
  // doubles round-trip exact, so equality is exact).
  for (int k = 0; k < 20; ++k) {
    Vector obs = Vector::LinSpaced(policy->obs_dim(), -1.0 + 0.1 * k, 1.0 - 0.07 * k);
    CHECK(policy->act(obs) == by_driver->act(obs));
  }

  // The score is the mean time to target over the trials, failures counting the limit,
  // which is the Table I mean of the same trials.
  CHECK(r.score == Approx(r.summary.mean_time).epsilon(1e-12));
  CHECK(r.score > 0.0);
  CHECK(r.score <= o.task.time_limit);
}

TEST_CASE("train_and_score does not depend on the thread count", "[learning][design_training]") {
  const DesignTrainingOptions o = tiny();
  const auto trials = random_trials(3, o.eval_trials);
  const Design d = preset_design("optimized");
  const double s1 = train_and_score(d, o, 7, trials, 1).score;
  const double s2 = train_and_score(d, o, 7, trials, 2).score;
  CHECK(s1 == s2);
}

TEST_CASE("Design-training options are checked", "[learning][design_training]") {
  DesignTrainingOptions o = tiny();
  std::string why;
  CHECK(o.IsValid(&why));
  o.steps = 0;
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why.find("--ppo-steps") != std::string::npos);
  o = tiny();
  o.eval_trials = 0;
  CHECK_FALSE(o.IsValid(&why));
  o = tiny();
  CHECK_THROWS_AS(train_and_score(preset_design("original"), o, 0, {}, 1), InputError);
  CHECK(measured_ppo_recipe().n_steps == 512);
  CHECK(measured_ppo_recipe().batch_size == 512);
  CHECK(measured_ppo_recipe().lr_schedule == "linear");
}

TEST_CASE("Design-training options as records before the field list wrote them load and write back the same bytes",
          "[learning][design_training][options]") {
  // objective.training of a `fizzy optimize --objective ppo` checkpoint, as written by the
  // hand-written ToJson (this session's binary before the change; same keys and kinds).
  const std::string before =
      R"({"envs":4,"eval_trials":3,"ppo":{"adam_epsilon":1e-05,"batch_size":512,"clip_range":0.2,"ent_coef":0.0,)"
      R"("gae_lambda":0.95,"gamma":0.995,"learning_rate":0.0003,"log_std_init":0.0,"lr_schedule":"linear",)"
      R"("max_grad_norm":0.5,"n_epochs":3,"n_steps":512,"network":{"activation":"tanh","goal_dim":2,)"
      R"("hidden":[64,64],"kind":"two_branch","precision":"float32"},"normalize_advantage":true,)"
      R"("normalize_obs":true,"normalize_reward":true,"vf_coef":0.5},"steps":4096,"time_limit_s":20.0})";
  const DesignTrainingOptions o = DesignTrainingOptions::FromJson(nlohmann::json::parse(before));
  CHECK((o.steps == 4096 && o.envs == 4 && o.eval_trials == 3 && o.task.time_limit == 20.0));
  CHECK((o.ppo.n_steps == 512 && o.ppo.lr_schedule == "linear"));
  CHECK(o.ToJson().dump() == before);
  // Every field is required; unknown ones are refused.
  auto message = [](const nlohmann::json& j) {
    try {
      DesignTrainingOptions::FromJson(j);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  nlohmann::json j = nlohmann::json::parse(before);
  j.erase("time_limit_s");
  CHECK(message(j) == "missing field 'training.time_limit_s'");
  j = nlohmann::json::parse(before);
  j["seed"] = 1;
  CHECK(message(j) == "unknown field 'training.seed' (allowed: steps, envs, eval_trials, time_limit_s, ppo)");
  j = nlohmann::json::parse(before);
  j["ppo"]["gamma"] = "high";
  CHECK(message(j) == "'ppo.gamma' must be a number");
}

TEST_CASE("train_and_score under the hybrid contact trains `fizzy train --contact hybrid`'s policy and scores under it",
          "[learning][design_training][hybrid]") {
  DesignTrainingOptions o = tiny();
  o.contact = ContactModel::kHybrid;
  const auto trials = random_trials(11, o.eval_trials);
  std::unique_ptr<Policy> policy;
  const DesignTrainingResult r = train_and_score(preset_design("original"), o, 42, trials, 1, &policy);
  REQUIRE(policy);

  // The independent path: the training driver with --contact hybrid.
  const auto by_driver = train_by_driver(o, "hybrid_test", "hybrid");
  for (int k = 0; k < 20; ++k) {
    Vector obs = Vector::LinSpaced(policy->obs_dim(), -1.0 + 0.1 * k, 1.0 - 0.07 * k);
    CHECK(policy->act(obs) == by_driver->act(obs));
  }
  // Trained on the other model, the policy differs (the hybrid env is not the rolling one).
  std::unique_ptr<Policy> rolling_policy;
  DesignTrainingOptions rolling = tiny();
  rolling.contact = ContactModel::kRolling;
  train_and_score(preset_design("original"), rolling, 42, trials, 1, &rolling_policy);
  bool differs = false;
  for (int k = 0; k < 20 && !differs; ++k) {
    Vector obs = Vector::LinSpaced(policy->obs_dim(), -1.0 + 0.1 * k, 1.0 - 0.07 * k);
    differs = policy->act(obs) != rolling_policy->act(obs);
  }
  CHECK(differs);

  // The score is the policy's mean time under the hybrid model (the proxy's integrator),
  // which the evaluation reports with its mode shares.
  IntegratorOptions io = proxy_integrator();
  io.contact = ContactModel::kHybrid;
  EvaluationOptions eo;
  const auto results = run_trials(Model(preset_design("original")), policy_controller_factory(*policy),
                                  analytic_simulator(io), trials, eo);
  CHECK(r.score == mean_time_to_target(results, o.task.time_limit));
  CHECK(r.summary.has_modes);
}

TEST_CASE("Design-training records name the contact model only when it is not rolling",
          "[learning][design_training][options]") {
  DesignTrainingOptions o = tiny();
  CHECK(o.contact == ContactModel::kHybrid);  // the task's default (kTaskContactModel)
  CHECK(o.ToJson().at("contact") == "hybrid");
  o.contact = ContactModel::kRolling;
  const nlohmann::json rolling = o.ToJson();
  CHECK_FALSE(rolling.contains("contact"));  // the bytes (and cache keys) of every rolling record
  o.contact = ContactModel::kHybrid;
  nlohmann::json hybrid = o.ToJson();
  CHECK(hybrid.at("contact") == "hybrid");
  CHECK(DesignTrainingOptions::FromJson(hybrid).contact == ContactModel::kHybrid);
  CHECK(DesignTrainingOptions::FromJson(hybrid).ToJson() == hybrid);
  CHECK(DesignTrainingOptions::FromJson(rolling).contact == ContactModel::kRolling);
  hybrid["contact"] = "soft";
  CHECK_THROWS_WITH(DesignTrainingOptions::FromJson(hybrid),
                    R"(training: "contact" must be "rolling" or "hybrid" (absent: rolling), not "soft")");
  hybrid["contact"] = 3;
  CHECK_THROWS_AS(DesignTrainingOptions::FromJson(hybrid), InputError);
}
