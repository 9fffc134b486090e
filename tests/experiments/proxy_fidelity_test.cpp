// experiments/proxy_fidelity: the contact model of the study (--contact rolling|hybrid).
// A rolling study's record is the one from before the option; a hybrid study scores the
// same designs, and its proxy, VMC rows and PPO scores are the hybrid model's, each equal
// to the same measurement made directly (the independent path: the library calls the
// study's jobs stand for); a resume under the other model is refused naming "contact".
#include <catch2/catch.hpp>

#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.hpp"
#include "common/io.hpp"
#include "common/random.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/model.hpp"
#include "experiments/design_objectives.hpp"
#include "experiments/job_pool.hpp"
#include "experiments/jobs.hpp"
#include "experiments/proxy_fidelity.hpp"
#include "learning/design_training.hpp"
#include "learning/vec_env.hpp"
#include "optimize/vmc_objective.hpp"
#include "tests/scratch.hpp"

using namespace fizzy;
using namespace fizzy::experiments;

namespace {

// The CLI tests' small study (tests/experiments/cli_test.cpp kStudy): 5 designs, seconds.
ProxyFidelityOptions tiny() {
  ProxyFidelityOptions o;
  o.contact = ContactModel::kRolling;  // the rolling study (the hybrid tests set hybrid)
  o.designs = 2;
  o.path_designs = 1;
  o.path_population = 4;
  o.path_generations = 1;
  o.ppo_steps = 128;
  o.ppo_envs = 2;
  o.trials = 4;
  o.proxy_trials = 2;
  o.bootstrap = 50;
  o.seed = 2;
  o.threads = 1;
  return o;
}

nlohmann::json run(const ProxyFidelityOptions& o, const std::filesystem::path& dir, bool resume = false) {
  JobPool pool(run_job);
  std::ostringstream log;
  return run_proxy_fidelity(o, dir, resume, /*plot=*/false, pool, log);
}

std::string resume_error(const ProxyFidelityOptions& o, const std::filesystem::path& dir) {
  try {
    run(o, dir, true);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("Proxy-fidelity settings name the contact model only when it is not rolling",
          "[experiments][proxy_fidelity]") {
  // The default study is the task's hybrid model's, and says so.
  CHECK(ProxyFidelityOptions{}.contact == ContactModel::kHybrid);
  CHECK(ProxyFidelityOptions{}.settings().at("contact") == "hybrid");
  // The record of a rolling study as written before --contact existed.
  ProxyFidelityOptions o;
  o.contact = ContactModel::kRolling;
  CHECK(o.settings().dump() ==
        R"({"bootstrap":2000,"designs":24,"path_designs":6,"path_generations":12,"path_population":16,)"
        R"("ppo_envs":16,"ppo_steps":1000000,"proxy_trials":20,"seed":0,"top_fraction":0.2,"trials":500})");
  ProxyFidelityOptions h;
  h.contact = ContactModel::kHybrid;
  CHECK(h.settings().at("contact") == "hybrid");
  CHECK(settings_differences(h.settings(), o.settings()) == R"(contact = "hybrid" (checkpoint: missing))");
  CHECK(settings_differences(o.settings(), h.settings()) == R"(contact missing (checkpoint: "hybrid"))");
}

TEST_CASE("A proxy-fidelity study.json with a malformed contact model is refused in the resume wording",
          "[experiments][proxy_fidelity]") {
  fizzy::test::ScratchDir s("proxy_fidelity_bad_contact");
  ProxyFidelityOptions o = tiny();
  nlohmann::json settings = o.settings();
  settings["contact"] = "soft";
  const std::filesystem::path study = s.path("study.json");
  write_json_atomic(study, {{"format", "fizzy-proxy-fidelity"}, {"version", 1}, {"settings", settings}});
  CHECK(resume_error(o, s.dir) == resume_record_where(study, "settings") +
                                      ": \"contact\" must be \"rolling\" or \"hybrid\" (absent: rolling), not \"soft\"");
}

TEST_CASE("A hybrid proxy-fidelity study scores the rolling study's designs under the hybrid model",
          "[experiments][proxy_fidelity][hybrid]") {
  fizzy::test::ScratchDir s("proxy_fidelity_contact");
  ProxyFidelityOptions ro = tiny(), ho = tiny();
  ho.contact = ContactModel::kHybrid;
  const nlohmann::json rolling = run(ro, s.path("rolling"));
  const nlohmann::json hybrid = run(ho, s.path("hybrid"));

  // The same designs, label for label (the path is the rolling proxy's in both).
  const auto& rd = rolling.at("designs");
  const auto& hd = hybrid.at("designs");
  REQUIRE(rd.size() == 5);
  REQUIRE(hd.size() == rd.size());
  std::size_t diverged = 0;
  for (std::size_t i = 0; i < rd.size(); ++i) {
    CHECK(hd[i].at("label") == rd[i].at("label"));
    CHECK(hd[i].at("design") == rd[i].at("design"));
    // Only the hybrid model reports mode shares.
    CHECK_FALSE(rd[i].at("vmc").contains("modes"));
    CHECK_FALSE(rd[i].at("ppo").at("summary").contains("modes"));
    CHECK(hd[i].at("vmc").contains("modes"));
    // A design whose hybrid training blew up is scored the time limit and named (at this
    // seed lhs_01's, in the model of this writing: the check holds either way).
    const auto& hp = hd[i].at("ppo");
    if (hp.contains("diverged")) {
      CHECK(hp.at("score").get<double>() == 20.0);
      CHECK(hp.at("summary").is_null());
      ++diverged;
    } else {
      CHECK(hp.at("summary").contains("modes"));
    }
  }
  CHECK(hybrid.at("summary").at("ppo_diverged").size() == diverged);
  CHECK_FALSE(rolling.at("summary").contains("ppo_diverged"));
  CHECK_FALSE(rolling.at("settings").contains("contact"));
  CHECK(hybrid.at("settings").at("contact") == "hybrid");

  // Each measurement of `original` (design 0) is the hybrid model's, made directly.
  const Design original = preset_design("original");
  REQUIRE(hd[0].at("label") == "original");
  const std::uint64_t proxy_seed = derive_seed(ho.seed, 3), trial_seed = derive_seed(ho.seed, 4);
  optimize::ProxyOptions proxy;
  proxy.n_trials = ho.proxy_trials;
  proxy.integrator.contact = ContactModel::kHybrid;
  const Model model(original);
  CHECK(hd[0].at("proxy").get<double>() == optimize::vmc_proxy_scores({model}, proxy_seed, proxy, 1).at(0));
  IntegratorOptions io = rollout_integrator();
  io.contact = ContactModel::kHybrid;
  EvaluationOptions eo;
  const VmcOptions vmc;
  const auto vmc_results = run_trials(model, [vmc] { return std::make_unique<VmcController>(vmc); },
                                      analytic_simulator(io), random_trials(trial_seed, ho.trials), eo);
  CHECK(hd[0].at("vmc") == to_json(summarize(vmc_results)));
  learning::DesignTrainingOptions t;
  t.steps = ho.ppo_steps;
  t.envs = ho.ppo_envs;
  t.eval_trials = ho.trials;
  t.contact = ContactModel::kHybrid;
  const auto ppo = learning::train_and_score(original, t, ppo_design_seed(ho.seed, design_params(original)),
                                             random_trials(trial_seed, ho.trials), 1);
  CHECK(hd[0].at("ppo").at("score").get<double>() == ppo.score);
  // ... and not the rolling model's (the rolling study's own numbers).
  bool differs = false;
  for (std::size_t i = 0; i < rd.size(); ++i) differs = differs || hd[i].at("vmc") != rd[i].at("vmc");
  CHECK(differs);

  // A resume under the other contact model is refused, naming both (the wording of every
  // resuming command, require_recorded_contact); under the same one it trains nothing and
  // writes the same result.
  CHECK(resume_error(ho, s.path("rolling")) == "--contact hybrid: the run in '" + s.path("rolling").string() +
                                                   "' is under --contact rolling; resume it without --contact (or with "
                                                   "--contact rolling)");
  CHECK(resume_error(ro, s.path("hybrid")) == "--contact rolling: the run in '" + s.path("hybrid").string() +
                                                  "' is under --contact hybrid; resume it without --contact (or with "
                                                  "--contact hybrid)");
  CHECK(run(ho, s.path("hybrid"), true) == hybrid);
}

TEST_CASE("A PPO design job whose simulation diverges under rolling stays an error; under hybrid it trains",
          "[experiments][proxy_fidelity][hybrid]") {
  // An ideal torque source (no no_load_speed) spins the block without bound and the rolling
  // model's RK4 blows up within the first rollout (issue 13). The hybrid RK4 used to as well
  // (then the job scored the time limit, named as diverged); since it bounds its step by the
  // rotation rate it follows the spin (docs/dynamics.md §12.2 "The ideal torque source"), so
  // the job trains and is scored. (jobs.cpp's hybrid "diverged" branch has no trigger here
  // now: the next test reaches it through run_ppo_design_job.)
  Design ideal = preset_design("original");
  ideal.no_load_speed.reset();
  learning::DesignTrainingOptions t;
  t.steps = 4096;
  t.envs = 2;
  t.eval_trials = 3;
  t.contact = ContactModel::kRolling;
  CHECK_THROWS_AS(run_job(ppo_design_job(ideal, 1, 2, t, 1)), learning::EnvDiverged);
  t.contact = ContactModel::kHybrid;
  const nlohmann::json r = run_job(ppo_design_job(ideal, 1, 2, t, 1));
  CHECK_FALSE(r.contains("diverged"));
  CHECK(r.at("score").get<double>() <= t.task.time_limit);
  CHECK_FALSE(r.at("summary").is_null());
}

TEST_CASE("A hybrid proxy-fidelity study scores a design whose PPO training diverged as the time limit and names it",
          "[experiments][proxy_fidelity][hybrid]") {
  // jobs.cpp's "diverged" branch, through the study as it runs: no known training under the
  // task's hybrid RK4 diverges any more (the case above), so the pool's work runs every job as
  // run_job does, but trains `optimized` with a trainer that throws the EnvDiverged a
  // blown-up simulation gives (run_ppo_design_job, the PPO job's one seam). The job's catch,
  // the cache, the records, the statistics and the files are the study's own.
  fizzy::test::ScratchDir s("proxy_fidelity_diverged");
  const std::string message = "environment 1 diverged (non-finite observation or reward): injected by the test";
  const nlohmann::json victim = design_to_json(preset_design("optimized"));
  int injected = 0;
  const Work work = [&](const nlohmann::json& job) {
    if (job.at("kind") != "ppo_design" || job.at("design") != victim) return run_job(job);
    ++injected;
    return run_ppo_design_job(job, [&](const Design&, const learning::DesignTrainingOptions&, std::uint64_t,
                                       const std::vector<TrialSpec>&, int) -> learning::DesignTrainingResult {
      throw learning::EnvDiverged(message);
    });
  };
  ProxyFidelityOptions o = tiny();
  o.contact = ContactModel::kHybrid;
  const std::filesystem::path dir = s.path("hybrid");
  std::ostringstream log;
  JobPool pool(work);
  const nlohmann::json result = run_proxy_fidelity(o, dir, false, /*plot=*/false, pool, log);
  REQUIRE(injected == 1);

  // Its record: scored the time limit (a failure on every trial), no summary or steps, the
  // divergence's message; every other design trained and scored as usual.
  const auto& designs = result.at("designs");
  REQUIRE(designs.size() == 5);
  REQUIRE(designs[1].at("label") == "optimized");
  CHECK(designs[1].at("ppo") == nlohmann::json{{"score", 20.0}, {"summary", nullptr}, {"steps", nullptr},
                                               {"diverged", message}});
  for (std::size_t i = 0; i < designs.size(); ++i) {
    if (i == 1) continue;
    CHECK_FALSE(designs[i].at("ppo").contains("diverged"));
    CHECK_FALSE(designs[i].at("ppo").at("summary").is_null());
  }
  // The summary names it, and its statistics are those of the scores with the time limit in.
  CHECK(result.at("summary").at("ppo_diverged") == nlohmann::json::array({"optimized"}));
  std::vector<double> proxy, vmc, ppo;
  std::vector<std::string> labels;
  for (const auto& d : designs) {
    proxy.push_back(d.at("proxy").get<double>());
    vmc.push_back(d.at("vmc").at("mean_time_s").get<double>());
    ppo.push_back(d.at("ppo").at("score").get<double>());
    labels.push_back(d.at("label").get<std::string>());
  }
  nlohmann::json summary = proxy_fidelity_summary(proxy, vmc, ppo, labels, o);
  summary["ppo_diverged"] = nlohmann::json::array({"optimized"});
  CHECK(result.at("summary") == summary);
  // The files: result.json as returned; designs.csv's row scores it 20 s with no success
  // rate or median (nan); timing.csv gives it no training time.
  CHECK(read_json_file(dir / "result.json") == result);
  const std::string csv = read_text_file(dir / "designs.csv");
  const auto row = csv.find("\noptimized,preset,");
  REQUIRE(row != std::string::npos);
  const std::string line = csv.substr(row + 1, csv.find('\n', row + 1) - row - 1);
  const std::string scored = ",20,nan,nan";  // ppo_score, ppo_success, ppo_median
  REQUIRE(line.size() > scored.size());
  CHECK(line.substr(line.size() - scored.size()) == scored);
  CHECK(read_text_file(dir / "timing.csv").find("\noptimized,0,0\n") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dir / "partial.json"));

  // The record is cached like a trained one: a resume (with the plain jobs) trains nothing
  // and gives the same result, the divergence still named.
  CHECK(run(o, dir, true) == result);

  // Under rolling the same divergence ends the study (no rolling record says "diverged"):
  // the error carries the message, and no result is written.
  ProxyFidelityOptions r = tiny();
  JobPool rolling_pool(work);
  CHECK_THROWS_WITH(run_proxy_fidelity(r, s.path("rolling"), false, false, rolling_pool, log),
                    Catch::Contains(message));
  CHECK_FALSE(std::filesystem::exists(s.path("rolling") / "result.json"));
}
