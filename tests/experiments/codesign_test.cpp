#include "experiments/codesign.hpp"

#include <map>
#include <sstream>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "common/error.hpp"
#include "common/io.hpp"
#include "tests/cli_runner.hpp"

using namespace fizzy;
using namespace fizzy::experiments;
namespace fs = std::filesystem;

namespace {

// A few seconds of design-conditioned training: 4 lanes, 32-step rollouts, 2 s episodes (so
// episodes finish and the distribution moves), a distribution update every 8 episodes.
ConditionedTrainingOptions tiny_training() {
  ConditionedTrainingOptions o;
  o.steps = 4 * 32 * 6;  // 6 PPO iterations
  o.envs = 4;
  o.ppo.n_steps = 32;
  o.ppo.batch_size = 64;
  o.distribution.batch_episodes = 8;
  o.distribution.sigma0 = 0.15;
  o.warmup_fraction = 0.1;
  o.segment_iterations = 2;
  o.task.time_limit = 2.0;
  return o;
}

struct Files {
  std::string policy, history, found;
};

Files read_files(const fs::path& d) {
  return {read_text_file(d / "policy.json"), read_text_file(d / "history.csv"), read_text_file(d / "found_design.json")};
}

// Every file under dir with its text (a run folder before and after a refused command).
std::map<std::string, std::string> folder_text(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    out[fs::relative(e.path(), dir).string()] = e.is_regular_file() ? read_text_file(e.path()) : "(folder)";
  }
  return out;
}

}  // namespace

TEST_CASE("Design-conditioned training: same seed, same result for any thread count; resume equals uninterrupted",
          "[experiments][codesign]") {
  test::CliScratch tmp("codesign_train");
  const ConditionedTrainingOptions o = tiny_training();
  std::ostringstream log;
  for (const char* d : {"one", "two", "cut", "other"}) fs::create_directories(tmp.path(d));
  const ConditionedTrainingResult r1 = train_design_conditioned(o, 7, 1, tmp.path("one"), false, log);
  const ConditionedTrainingResult r2 = train_design_conditioned(o, 7, 2, tmp.path("two"), false, log);
  REQUIRE(r1.finished);
  CHECK(r1.steps == o.steps);
  CHECK(r1.updates >= 2);  // the distribution moved during the run
  const Files f1 = read_files(tmp.path("one")), f2 = read_files(tmp.path("two"));
  CHECK(f1.policy == f2.policy);
  CHECK(f1.found == f2.found);
  // history.csv rows end in the wall clock; everything before it must agree.
  auto strip_wall = [](const std::string& csv) {
    std::string out;
    std::istringstream in(csv);
    for (std::string line; std::getline(in, line);) out += line.substr(0, line.rfind(',')) + "\n";
    return out;
  };
  CHECK(strip_wall(f1.history) == strip_wall(f2.history));
  CHECK(r1.mode_z != r1.sigma);  // trivially distinct, but both filled
  CHECK(r1.mode_z == r2.mode_z);

  // Killed after one segment (two PPO iterations), resumed: the uninterrupted run bit for bit.
  const ConditionedTrainingResult cut = train_design_conditioned(o, 7, 1, tmp.path("cut"), false, log, 1);
  CHECK_FALSE(cut.finished);
  CHECK_FALSE(fs::exists(tmp.path("cut") / "policy.json"));
  const ConditionedTrainingResult resumed = train_design_conditioned(o, 7, 2, tmp.path("cut"), true, log);
  CHECK(resumed.finished);
  const Files fr = read_files(tmp.path("cut"));
  CHECK(fr.policy == f1.policy);
  CHECK(fr.found == f1.found);
  CHECK(strip_wall(fr.history) == strip_wall(f1.history));

  // Another seed trains another policy; a resume with other settings is refused, named.
  train_design_conditioned(o, 8, 1, tmp.path("other"), false, log);
  CHECK(read_text_file(tmp.path("other") / "policy.json") != f1.policy);
  ConditionedTrainingOptions changed = o;
  changed.distribution.mean_rate = 0.9;
  CHECK_THROWS_WITH(train_design_conditioned(changed, 7, 1, tmp.path("cut"), true, log),
                    Catch::Contains("settings differ") && Catch::Contains("distribution"));
  CHECK_THROWS_WITH(train_design_conditioned(o, 9, 1, tmp.path("cut"), true, log), Catch::Contains("seed 9"));
}

TEST_CASE("Co-design budgets and options are checked", "[experiments][codesign]") {
  CHECK(codesign_budget("quick").population == 32);
  CHECK(codesign_budget("full").population == 200);
  CHECK(codesign_budget("full").ppo_steps == 5'000'000);
  CHECK_THROWS_WITH(codesign_budget("huge"), Catch::Contains("quick, full"));
  CodesignOptions o;
  o.out = "/tmp/x";
  std::string why;
  CHECK(o.IsValid(&why));
  o.route = "both";
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why.find("--route") != std::string::npos);
  o.route = "learner";
  o.warmup_fraction = 1.0;
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why.find("warmup_fraction") != std::string::npos);
  CHECK(penalty_return(TaskOptions{}) == -100.0);
}

TEST_CASE("Co-design stage weights are expected seconds in one unit", "[experiments][codesign]") {
  // The stage engine's time left is elapsed / done weight x weight left, so the stages must
  // be weighed alike: the search was weighed 1 and the fresh PPO by its step count (1e6),
  // which printed ~10^7 s left after a 9 s search (session 11).
  CodesignOptions o;
  o.contact = ContactModel::kHybrid;
  for (const char* budget : {"quick", "full"}) {
    o.budget = codesign_budget(budget);
    o.route = "proxy";
    const auto p = codesign_stage_seconds(o);
    // Measured, quick, hybrid, one thread, load ~5: search 9 s, fresh PPO 101 s, rows 3 s.
    CHECK(p[0] / p[1] > 0.01);
    CHECK(p[0] / p[1] < 1.0);
    CHECK(p[2] / p[1] < 0.1);
    o.route = "learner";
    const auto l = codesign_stage_seconds(o);
    // Measured: 2M conditioned steps 167 s against 1M fresh steps at ~13,000-23,000 steps/s.
    CHECK(l[0] / l[1] > 1.0);
    CHECK(l[0] / l[1] < 10.0);
    CHECK(l[1] == p[1]);
  }
  o.budget = codesign_budget("quick");
  o.route = "proxy";
  const double hybrid = codesign_stage_seconds(o)[1];
  o.contact = ContactModel::kRolling;
  CHECK(codesign_stage_seconds(o)[1] < hybrid);  // the rolling PPO is the faster
}

TEST_CASE("fizzy codesign: bad input exits 2 with one line and writes nothing", "[cli][experiments][codesign]") {
  test::CliScratch tmp("codesign_cli_bad");
  const std::string out = tmp.path("run").string();
  struct Bad {
    std::string args, names;
  };
  const std::vector<Bad> cases = {
      {"codesign --route both --out " + out, "--route"},
      {"codesign --route proxy --budget huge --out " + out, "--budget"},
      {"codesign --route proxy --seed -1 --out " + out, "--seed"},
      {"codesign --route proxy --threads 0 --out " + out, "--threads"},
      {"codesign --route learner --population 8 --out " + out, "--population"},
      {"codesign --route proxy --conditioned-steps 100 --out " + out, "--conditioned-steps"},
      {"codesign --route proxy", "--out"},
      {"codesign --out " + out, "--route"},
      {"codesign --resume " + tmp.path("nothing").string(), "nothing"},
      {"codesign --route proxy --out " + out + " --resume " + tmp.path("elsewhere").string(), "different folders"},
      {"codesign --route proxy --out /proc/fizzy_codesign", "--out"},
      {"codesign --route proxy --contact soft --out " + out, "soft"},
  };
  for (const auto& c : cases) {
    INFO(c.args);
    const test::CliRun r = tmp.fizzy(c.args);
    CHECK(r.status == 2);
    CHECK(test::count_lines(r.err) == 1);
    CHECK(r.err.find(c.names) != std::string::npos);
    CHECK_FALSE(fs::exists(out));
  }
}

TEST_CASE("fizzy codesign runs both routes end to end and resumes", "[cli][experiments][codesign]") {
  test::CliScratch tmp("codesign_cli_run");
  const std::string common = " --seed 3 --ppo-steps 1024 --envs 2 --eval-trials 4 --threads 1 --json";
  const std::string proxy = tmp.path("proxy").string();
  test::CliRun r = tmp.fizzy("codesign --route proxy --population 4 --generations 2 --proxy-trials 2 --out " + proxy +
                             common);
  REQUIRE(r.status == 0);
  const nlohmann::json p = nlohmann::json::parse(r.out);
  CHECK(p.at("route") == "proxy");
  CHECK(p.at("rows").contains("fresh_ppo"));
  CHECK(p.at("rows").contains("vmc"));
  CHECK(p.at("rows").at("vmc").at("trials") == 4);
  CHECK(p == nlohmann::json::parse(read_text_file(fs::path(proxy) / "result.json")));
  // The found design is what `fizzy optimize` with the same flags finds, under the same
  // contact model: the task's default (hybrid) without --contact, rolling with it.
  CHECK(p.at("contact") == "hybrid");
  CHECK(read_json_file(fs::path(proxy) / "checkpoint.json").at("settings").at("contact") == "hybrid");
  const std::string rolling = tmp.path("rolling").string();
  r = tmp.fizzy("codesign --route proxy --population 4 --generations 2 --proxy-trials 2 --contact rolling --out " +
                rolling + common);
  REQUIRE(r.status == 0);
  const nlohmann::json pr = nlohmann::json::parse(r.out);
  CHECK(pr.at("contact") == "rolling");
  // A rolling run's settings are those of the runs from before the flag: no "contact".
  CHECK_FALSE(read_json_file(fs::path(rolling) / "checkpoint.json").at("settings").contains("contact"));
  CHECK(pr.at("found_design").at("proxy_score") != p.at("found_design").at("proxy_score"));
  CHECK(pr.at("rows").at("vmc") != p.at("rows").at("vmc"));
  for (const auto& [flag, run] : {std::pair{std::string(), p}, std::pair{std::string(" --contact rolling"), pr}}) {
    INFO(flag);
    const std::string opt = tmp.path(flag.empty() ? "opt_default" : "opt_rolling").string();
    r = tmp.fizzy("optimize --population 4 --generations 2 --trials 2 --seed 3 --threads 1 --no-plot --json" + flag +
                  " --out " + opt);
    REQUIRE(r.status == 0);
    CHECK(nlohmann::json::parse(r.out).at("best_design") == run.at("found_design").at("design"));
  }
  // A resume under the other model exits 2 with one line naming both and writes nothing;
  // without --contact the run continues under its own (rolling: every stage cached).
  for (const auto& [dir, other, own] : {std::tuple{proxy, "rolling", "hybrid"}, std::tuple{rolling, "hybrid", "rolling"}}) {
    const auto before = folder_text(dir);
    r = tmp.fizzy("codesign --resume " + dir + " --contact " + other);
    CHECK(r.status == 2);
    CHECK(test::count_lines(r.err) == 1);
    CHECK(r.err.find(std::string("--contact ") + other + ": the run in '" + dir + "' is under --contact " + own) !=
          std::string::npos);
    CHECK(folder_text(dir) == before);
  }
  // A malformed contact model in a run's checkpoint: refused naming file and record (the
  // wording of every resuming command), when the options are read and when the run resumes.
  {
    const fs::path bad_dir = tmp.path("bad_contact");
    fs::create_directories(bad_dir);
    nlohmann::json ck = read_json_file(fs::path(rolling) / "checkpoint.json");
    ck["settings"]["contact"] = "soft";
    write_json_atomic(bad_dir / "checkpoint.json", ck);
    const std::string want = resume_record_where(bad_dir / "checkpoint.json", "settings") +
                             ": \"contact\" must be \"rolling\" or \"hybrid\" (absent: rolling), not \"soft\"";
    CHECK_THROWS_WITH(codesign_options_from_run(bad_dir), want);
    CodesignOptions o = codesign_options_from_run(rolling);
    o.out = bad_dir;
    std::ostringstream log;
    CHECK_THROWS_WITH(run_codesign(o, log), want);
  }
  r = tmp.fizzy("codesign --resume " + rolling + " --json");
  REQUIRE(r.status == 0);
  const nlohmann::json rolled = nlohmann::json::parse(r.out);
  CHECK(rolled.at("contact") == "rolling");
  CHECK(rolled.at("rows") == pr.at("rows"));
  for (const char* stage : {"search", "fresh_ppo", "evaluate"}) CHECK(rolled.at("stages").at(stage).at("outcome") == "cached");
  CHECK(tmp.fizzy("codesign --help").out.find("--contact TEXT=hybrid") != std::string::npos);
  // A second run into the same folder is refused; a resume of a finished run reuses every stage.
  r = tmp.fizzy("codesign --route proxy --out " + proxy + common);
  CHECK(r.status == 2);
  CHECK(r.err.find("--resume") != std::string::npos);
  r = tmp.fizzy("codesign --resume " + proxy + " --seed 4");
  CHECK(r.status == 2);
  CHECK(r.err.find("seed 4 (checkpoint: 3)") != std::string::npos);
  r = tmp.fizzy("codesign --resume " + proxy + " --json");
  REQUIRE(r.status == 0);
  const nlohmann::json again = nlohmann::json::parse(r.out);
  CHECK(again.at("rows") == p.at("rows"));
  CHECK(again.at("stages").at("fresh_ppo").at("outcome") == "cached");

  // Learner route, stopped after its first segment and resumed: the uninterrupted result.
  const std::string lcommon = " --route learner --conditioned-steps 3072 --segment-iterations 1" + common;
  const std::string whole = tmp.path("whole").string(), cut = tmp.path("cut").string();
  r = tmp.fizzy("codesign" + lcommon + " --out " + whole);
  REQUIRE(r.status == 0);
  const nlohmann::json w = nlohmann::json::parse(r.out);
  CHECK(w.at("rows").contains("conditioned_ppo"));
  r = tmp.fizzy("codesign" + lcommon + " --out " + cut + " --stop-after 1");
  REQUIRE(r.status == 0);
  CHECK(nlohmann::json::parse(r.out).at("finished") == false);
  r = tmp.fizzy("codesign --resume " + cut + " --json");
  REQUIRE(r.status == 0);
  const nlohmann::json c = nlohmann::json::parse(r.out);
  CHECK(c.at("rows") == w.at("rows"));
  CHECK(c.at("found_design") == w.at("found_design"));
  CHECK(read_text_file(fs::path(cut) / "stages/conditioned/policy.json") ==
        read_text_file(fs::path(whole) / "stages/conditioned/policy.json"));
}
