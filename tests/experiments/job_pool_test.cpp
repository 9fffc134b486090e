#include <catch2/catch.hpp>

#include <filesystem>
#include <stdexcept>

#include "common/io.hpp"
#include "experiments/design_objectives.hpp"
#include "experiments/job_pool.hpp"
#include "experiments/jobs.hpp"
#include "optimize/vmc_objective.hpp"

using namespace fizzy;
using namespace fizzy::experiments;

namespace {
std::filesystem::path scratch(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("fizzy_experiments_test_" + name);
  std::filesystem::remove_all(p);
  return p;
}

learning::DesignTrainingOptions tiny_training() {
  learning::DesignTrainingOptions o;
  o.envs = 2;
  o.ppo.n_steps = 64;
  o.ppo.batch_size = 64;
  o.ppo.n_epochs = 1;
  o.steps = 128;
  o.eval_trials = 4;
  return o;
}
}  // namespace

TEST_CASE("A one-process pool runs jobs in order and reports a failed job", "[experiments][pool]") {
  int calls = 0;
  JobPool pool([&](const nlohmann::json& j) {
    ++calls;
    if (j.at("x") == 3) throw std::runtime_error("three");
    return nlohmann::json(j.at("x").get<int>() * 10);
  });
  CHECK(pool.size() == 1);
  std::vector<std::size_t> seen;
  const auto r = pool.run({{{"x", 1}}, {{"x", 2}}}, [&](std::size_t i, const nlohmann::json&) { seen.push_back(i); });
  CHECK(r == std::vector<nlohmann::json>{10, 20});
  CHECK(seen == std::vector<std::size_t>{0, 1});
  CHECK_THROWS_WITH(pool.run({{{"x", 3}}, {{"x", 4}}}), Catch::Contains("three"));
  CHECK(calls == 4);  // the batch ran to its end before the failure was raised
}

TEST_CASE("The pooled VMC objective equals the proxy objective", "[experiments][objective]") {
  optimize::ProxyOptions proxy;
  proxy.n_trials = 3;
  const Design base = preset_design("original");
  const std::vector<Model> models = {Model(base), Model(preset_design("optimized"))};
  JobPool pool(run_job);
  const auto a = pooled_vmc_objective(base, proxy, 1, pool)(models, 9);
  const auto b = optimize::vmc_proxy_objective(proxy, 2)(models, 9);
  CHECK(a == b);
}

TEST_CASE("The PPO objective caches each design and never trusts a bad record", "[experiments][objective]") {
  const auto dir = scratch("ppo_cache");
  PpoObjectiveOptions o;
  o.training = tiny_training();
  o.seed = 4;
  o.cache_dir = dir;
  int trained = 0;
  JobPool pool([&](const nlohmann::json& j) {
    ++trained;
    return run_job(j);
  });
  const Design base = preset_design("original");
  const std::vector<DesignParams> thetas = {design_params(base), design_params(preset_design("optimized"))};
  const std::vector<Model> models = {Model(base), Model(preset_design("optimized"))};
  const auto objective = ppo_objective(o, pool);
  const auto first = objective(models, 1);
  CHECK(trained == 2);
  // Another generation seed: the score is a function of (run seed, design) only, so the
  // cache answers and nothing trains.
  CHECK(objective(models, 2) == first);
  CHECK(trained == 2);
  // The score is the one train_and_score gives directly.
  const auto direct = learning::train_and_score(with_design_params(base, thetas[1]), o.training,
                                                ppo_design_seed(4, thetas[1]),
                                                random_trials(ppo_trial_seed(4), o.training.eval_trials), 1);
  CHECK(direct.score == first[1]);
  // A corrupted record is recomputed (to the same score).
  int files = 0;
  for (const auto& f : std::filesystem::directory_iterator(dir)) {
    ++files;
    write_text_atomic(f.path(), "{\"format\": \"fizzy-job-rec");
    break;
  }
  CHECK(files == 1);
  CHECK(objective(models, 3) == first);
  CHECK(trained == 3);
  // Other settings: another record, not the cached one.
  PpoObjectiveOptions o2 = o;
  o2.training.steps = 256;
  ppo_objective(o2, pool)({models[0]}, 1);
  CHECK(trained == 4);
  std::filesystem::remove_all(dir);
}

TEST_CASE("settings_differences names the differing setting", "[experiments][objective]") {
  const nlohmann::json a = {{"name", "ppo"}, {"training", {{"steps", 1000}, {"envs", 16}}}};
  nlohmann::json b = a;
  CHECK(settings_differences(a, b).empty());
  b["training"]["steps"] = 2000;
  CHECK(settings_differences(a, b) == "training.steps = 1000 (checkpoint: 2000)");
  b["training"]["envs"] = 8;
  CHECK(settings_differences(a, b) == "training.envs = 16 (checkpoint: 8); training.steps = 1000 (checkpoint: 2000)");
  CHECK(settings_differences({{"name", "vmc_proxy"}}, a).rfind("name = \"vmc_proxy\"", 0) == 0);
}

TEST_CASE("Job keys: equal jobs equal keys, one ulp apart different", "[experiments][objective]") {
  const double x = 0.1;
  CHECK(json_key({{"x", x}}) == json_key({{"x", 0.1}}));
  CHECK(json_key({{"x", x}}) != json_key({{"x", std::nextafter(x, 1.0)}}));
  CHECK(hex_key(255).size() == 16);
}
