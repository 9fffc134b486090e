// `fizzy evaluate`, `fizzy singularity` and `fizzy reproduce` through the real binary.
#include <catch2/catch.hpp>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "tests/cli_runner.hpp"

using fizzy::test::CliScratch;
namespace fs = std::filesystem;


TEST_CASE("evaluate: JSON row, byte-identical for any thread count", "[cli]") {
  CliScratch s("eval");
  const auto one = s.fizzy("evaluate --controller vmc --design original --trials 40 --seed 5 --threads 1 --json");
  const auto two = s.fizzy("evaluate --controller vmc --design original --trials 40 --seed 5 --threads 2 --json");
  REQUIRE(one.status == 0);
  REQUIRE(two.status == 0);
  CHECK(one.out == two.out);
  const auto j = nlohmann::json::parse(one.out);
  for (const char* k : {"success_rate", "median_time_s", "p05_time_s", "p95_time_s", "trials"}) {
    CHECK(j.contains(k));
  }
  CHECK(j["trials"] == 40);
  CHECK(j["success_rate"].get<double>() >= 0.0);
  CHECK(j["success_rate"].get<double>() <= 1.0);
}

TEST_CASE("evaluate --contact hybrid: the summary reports the time in each mode", "[cli][hybrid]") {
  CliScratch s("evalhybrid");
  const std::string base = "evaluate --controller vmc --design original --trials 6 --seed 5 --threads 1 --json";
  const auto roll = s.fizzy(base + " --contact rolling");
  const auto hyb = s.fizzy(base + " --contact hybrid");
  const auto dflt = s.fizzy(base);
  INFO(roll.err << hyb.err << dflt.err);
  REQUIRE(roll.status == 0);
  REQUIRE(hyb.status == 0);
  REQUIRE(dflt.status == 0);
  const auto a = nlohmann::json::parse(roll.out), b = nlohmann::json::parse(hyb.out);
  // The task's default is the hybrid model: the run without --contact is the hybrid run.
  auto d = nlohmann::json::parse(dflt.out), bh = b;
  d.erase("wall_s");
  bh.erase("wall_s");
  CHECK(d == bh);
  CHECK(a["contact"] == "rolling");
  CHECK(b["contact"] == "hybrid");
  CHECK_FALSE(a.contains("modes"));  // the rolling model has no modes to report
  const auto& m = b["modes"];
  const double shares = m["rolling_time_share"].get<double>() + m["sliding_time_share"].get<double>() +
                        m["flight_time_share"].get<double>();
  CHECK(std::abs(shares - 1.0) <= 1e-12);
  CHECK(m["rolling_time_share"].get<double>() > 0.0);
  CHECK(m["impacts_per_trial"].get<double>() >= 0.0);
  // The text row names the modes too.
  const auto text = s.fizzy("evaluate --trials 2 --seed 5 --threads 1 --contact hybrid");
  REQUIRE(text.status == 0);
  CHECK(text.out.find("modes: rolling ") != std::string::npos);
}

TEST_CASE("train --contact: kept in the checkpoint, a resume under another model refused", "[cli][hybrid]") {
  CliScratch s("trainhybrid");
  const std::string out = s.path("run").string();
  s.write("opts.json", R"({"n_steps": 16, "batch_size": 16, "n_epochs": 1})");
  const std::string opts = " --options '" + s.path("opts.json").string() + "' --no-plot --threads 1";
  const auto first = s.fizzy("train --algorithm ppo --env fizzy --envs 2 --steps 32 --contact hybrid --out '" +
                             out + "'" + opts);
  INFO(first.err);
  REQUIRE(first.status == 0);
  CHECK(nlohmann::json::parse(fizzy::test::slurp(fs::path(out) / "config.json"))["contact"] == "hybrid");
  const std::string ck_before = fizzy::test::slurp(fs::path(out) / "checkpoint.json");
  const auto other = s.fizzy("train --steps 64 --contact rolling --resume '" + out + "' --out '" + out + "'" + opts);
  INFO(other.err);
  CHECK(other.status == 2);
  CHECK(fizzy::test::count_lines(other.err) == 1);
  CHECK(other.err.find("--contact rolling") != std::string::npos);
  CHECK(other.err.find("--contact hybrid") != std::string::npos);
  CHECK(fizzy::test::slurp(fs::path(out) / "checkpoint.json") == ck_before);  // nothing written
  // Without --contact the resume keeps the checkpoint's model.
  const auto same = s.fizzy("train --steps 64 --resume '" + out + "' --out '" + out + "'" + opts);
  INFO(same.err);
  REQUIRE(same.status == 0);
  CHECK(nlohmann::json::parse(fizzy::test::slurp(fs::path(out) / "config.json"))["contact"] == "hybrid");
}

TEST_CASE("train --constants: refused for the pendulum, which has no motor or VMC constants", "[cli]") {
  CliScratch s("trainconst");
  const std::string out = s.path("run").string();
  for (const std::string& flags : {std::string("--env pendulum --constants paper-calibrated"),
                                   std::string("--constants spec"),  // --env defaults to pendulum
                                   std::string("--env pendulum --constants '") + s.path("none.json").string() + "'"}) {
    INFO(flags);
    const auto r = s.fizzy("train --algorithm ppo --steps 64 --no-plot --out '" + out + "' " + flags);
    CHECK(r.status == 2);
    CHECK(fizzy::test::count_lines(r.err) == 1);
    CHECK(r.err.find("--constants applies to --env fizzy only") != std::string::npos);
    CHECK_FALSE(fs::exists(out));  // nothing written
  }
  // A pendulum run resumed with --constants: refused too, the checkpoint untouched.
  s.write("opts.json", R"({"n_steps": 16, "batch_size": 16, "n_epochs": 1})");
  const std::string opts = " --options '" + s.path("opts.json").string() + "' --no-plot --threads 1";
  const auto first = s.fizzy("train --algorithm ppo --env pendulum --envs 2 --steps 32 --out '" + out + "'" + opts);
  INFO(first.err);
  REQUIRE(first.status == 0);
  const std::string ck_before = fizzy::test::slurp(fs::path(out) / "checkpoint.json");
  const auto again = s.fizzy("train --steps 64 --constants paper-calibrated --resume '" + out + "' --out '" + out +
                             "'" + opts);
  CHECK(again.status == 2);
  CHECK(fizzy::test::count_lines(again.err) == 1);
  CHECK(again.err.find("--constants applies to --env fizzy only") != std::string::npos);
  CHECK(fizzy::test::slurp(fs::path(out) / "checkpoint.json") == ck_before);
}

TEST_CASE("evaluate --json records the --constants preset's values", "[cli]") {
  CliScratch s("evalconst");
  const std::string base = "evaluate --controller vmc --design original --trials 4 --seed 5 --threads 1 --json";
  const auto spec = s.fizzy(base);
  const auto cal = s.fizzy(base + " --constants paper-calibrated");
  REQUIRE(spec.status == 0);
  REQUIRE(cal.status == 0);
  const auto a = nlohmann::json::parse(spec.out), b = nlohmann::json::parse(cal.out);
  CHECK(a["constants"] == nlohmann::json::parse(
                             R"({"K": 30.0, "carrot": 1.0, "epsilon": 0.5, "no_load_speed": 20.0, "tau_max": 0.2})"));
  CHECK(b["constants"]["K"] != a["constants"]["K"]);
  // The design record holds the motor the trials ran with: the preset's.
  CHECK(b["design"]["tau_max"] == b["constants"]["tau_max"]);
  CHECK(b["design"]["no_load_speed"] == b["constants"]["no_load_speed"]);
}

TEST_CASE("the task's contact model is hybrid by default; --contact rolling gives the rolling model's published row",
          "[cli][hybrid]") {
  CliScratch s("evaldefault");
  // Every command that takes --contact names hybrid as its default.
  for (const std::string cmd : {"evaluate", "simulate", "optimize", "train", "study proxy-fidelity",
                                "validate stats", "validate sensitivity", "reproduce", "calibrate", "codesign"}) {
    const auto h = s.fizzy(cmd + " --help");
    INFO(cmd);
    REQUIRE(h.status == 0);
    const auto at = h.out.find("--contact");
    REQUIRE(at != std::string::npos);
    const std::string line = h.out.substr(at, h.out.find('\n', at) - at);
    CHECK((line.find("=hybrid") != std::string::npos || line.find("hybrid (default") != std::string::npos));
  }
  // README's VMC row on `original` (500 trials, seed 0): the rolling model's exact numbers
  // under --contact rolling, the hybrid model's without the flag (docs/dynamics.md §12.2).
  const std::string base = "evaluate --controller vmc --design original --trials 500 --seed 0 --threads 1 --json";
  const auto roll = s.fizzy(base + " --contact rolling");
  const auto dflt = s.fizzy(base);
  REQUIRE(roll.status == 0);
  REQUIRE(dflt.status == 0);
  const auto a = nlohmann::json::parse(roll.out), b = nlohmann::json::parse(dflt.out);
  CHECK(a["contact"] == "rolling");
  CHECK(a["success_rate"].get<double>() == 0.646);
  CHECK(a["median_time_s"].get<double>() == 14.268224141001665);
  CHECK(b["contact"] == "hybrid");
  CHECK(b["success_rate"].get<double>() == 0.652);
  CHECK(b["median_time_s"].get<double>() == 14.12744897037741);
  // MuJoCo without --contact runs (the flag is the analytic model's); an explicit hybrid is refused.
  const auto mj = s.fizzy("evaluate --backend mujoco --trials 2 --seed 0 --threads 1 --json");
  INFO(mj.err);
  CHECK(mj.status == 0);
  const auto mjh = s.fizzy("evaluate --backend mujoco --contact hybrid --trials 2 --seed 0 --json");
  CHECK(mjh.status == 2);
  CHECK(mjh.err.find("analytic backend only") != std::string::npos);
}

TEST_CASE("evaluate: trajectories CSV for the figure scripts", "[cli]") {
  CliScratch s("evaltraj");
  // The rolling model's columns (the hybrid ones append mode,z,vx,vy,vz: trajectories_test).
  const auto r = s.fizzy("evaluate --goals 2 --trials 3 --seed 1 --contact rolling --trajectories '" +
                         s.path("t.csv").string() + "'");
  REQUIRE(r.status == 0);
  const std::string csv = fizzy::test::slurp(s.path("t.csv"));
  // The figure scripts' path columns first, then the full state (controllers/trajectories.hpp).
  CHECK(csv.rfind("trial,goal,success,target_x,target_y,tick,t,x,y,qw,qx,qy,qz,phi,wx,wy,wz,phidot,"
                  "u,energy,normal_force,friction_ratio\n", 0) == 0);
  CHECK(csv.find("\n5,1,") != std::string::npos);  // 2 goals x 3 trials: last trial 5, goal 1
  // Under the hybrid model the mode columns follow (tests/controllers/trajectories_test.cpp
  // checks their values).
  const auto h = s.fizzy("evaluate --goals 2 --trials 1 --seed 1 --contact hybrid --trajectories '" +
                         s.path("h.csv").string() + "'");
  REQUIRE(h.status == 0);
  const std::string hcsv = fizzy::test::slurp(s.path("h.csv"));
  CHECK(hcsv.rfind("trial,goal,success,target_x,target_y,tick,t,x,y,qw,qx,qy,qz,phi,wx,wy,wz,phidot,"
                   "u,energy,normal_force,friction_ratio,mode,z,vx,vy,vz\n", 0) == 0);
  CHECK(hcsv.find(",rolling,0.1,") != std::string::npos);
}

TEST_CASE("evaluate, reproduce and train: bad input is one line on stderr, exit 2, nothing written", "[cli]") {
  CliScratch s("evalbad");
  struct Bad {
    const char* args;
    const char* says;
  };
  const Bad bad[] = {
      {"evaluate --trials 0", "--trials"},
      {"evaluate --design nowhere.json", "nowhere.json"},
      {"evaluate --backend bogus", "bogus"},
      {"evaluate --vmc-eps 1.5", "epsilon"},
      {"evaluate --controller missing_policy.json", "missing_policy.json"},
      {"evaluate --env pendulum", "--controller"},
      {"singularity --trials 5", "--out"},
      {"reproduce --budget huge --out OUT", "huge"},
      {"reproduce --skip-validation --validation-trials 20 --out OUT", "conflicts"},
      {"train --algorithm sac --env fizzy --steps 1000 --lr-schedule linear --out OUT", "--lr-schedule"},
      {"train --algorithm ppo --env fizzy --steps 1000 --lr-schedule cosine --out OUT", "--lr-schedule"},
      {"evaluate --contact sticky", "--contact: unknown contact model 'sticky'"},
      {"evaluate --backend mujoco --contact hybrid", "analytic backend only"},
      {"train --env fizzy --steps 1000 --contact sticky --out OUT", "--contact: unknown contact model"},
      {"train --env pendulum --steps 1000 --contact hybrid --out OUT", "--contact applies to --env fizzy"},
  };
  for (const Bad& b : bad) {
    std::string args = b.args;
    if (const auto p = args.find("OUT"); p != std::string::npos) args.replace(p, 3, s.path("rep").string());
    // evaluate is asked for a trajectories file too: it must not appear.
    if (args.rfind("evaluate", 0) == 0) args += " --trajectories '" + s.path("t.csv").string() + "'";
    const auto r2 = s.fizzy(args);
    INFO(b.args << " -> " << r2.err);
    CHECK(r2.status == 2);
    CHECK(fizzy::test::count_lines(r2.err) == 1);
    CHECK(r2.err.find(b.says) != std::string::npos);
    CHECK(r2.out.empty());
    CHECK_FALSE(fs::exists(s.path("t.csv")));
    CHECK_FALSE(fs::exists(s.path("rep")));
  }
}

TEST_CASE("reproduce: tiny pipeline end to end, cached rerun, report matches its JSON", "[cli][slow]") {
  CliScratch s("reproduce");
  const std::string out = s.path("rep").string();
  const std::string sizes = " --eval-trials 20 --population 6 --generations 2 --design-trials 2"
                            " --ppo-steps 2000 --sac-steps 300 --validation-trials 10 --seed 3";
  const auto r = s.fizzy("reproduce --budget quick --out '" + out + "'" + sizes);
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto report = nlohmann::json::parse(fizzy::test::slurp(fs::path(out) / "report.json"));
  const std::string md = fizzy::test::slurp(fs::path(out) / "REPORT.md");
  for (const char* f : {"fig2", "fig3", "fig4", "fig5"}) {
    CHECK(fs::exists(fs::path(out) / "figures" / (std::string(f) + ".png")));
    CHECK(md.find("![" + std::string(f) + "](figures/" + f + ".png)") != std::string::npos);
    CHECK(report["figures_drawn"][f] == true);
  }
  // Every Table I number in REPORT.md is the one in report.json, which is the stage's own.
  for (const char* body : {"original", "found"}) {
    for (const char* ctrl : {"ppo", "sac", "vmc"}) {
      const auto& row = report["table1"][body][ctrl];
      const auto stage = nlohmann::json::parse(fizzy::test::slurp(
          fs::path(out) / "stages" / (std::string("eval_") + ctrl + "_" + body) / "result.json"));
      CHECK(row == stage);
      char cell[64];
      std::snprintf(cell, sizeof cell, "%.1f%% | %.2f [%.2f, %.2f]", 100 * row["success_rate"].get<double>(),
                    row["median_time_s"].get<double>(), row["p05_time_s"].get<double>(),
                    row["p95_time_s"].get<double>());
      CHECK(md.find(cell) != std::string::npos);
    }
  }
  // Second run: every stage cached. A changed evaluation size reruns only evaluations.
  const auto again = s.fizzy("reproduce --budget quick --out '" + out + "'" + sizes);
  REQUIRE(again.status == 0);
  CHECK(again.err.find("running") == std::string::npos);
  // Without the plot scripts (a binary copied out of its tree) the figures are named as not
  // drawn, not linked to the files an earlier run left.
  const fs::path no_scripts = s.path("no_scripts");
  fs::create_directories(no_scripts);
  ::setenv("FIZZY_SCRIPTS_DIR", no_scripts.c_str(), 1);
  const auto bare = s.fizzy("reproduce --budget quick --out '" + out + "'" + sizes);
  ::unsetenv("FIZZY_SCRIPTS_DIR");
  REQUIRE(bare.status == 0);
  CHECK(bare.err.find("Figure 4 not drawn") != std::string::npos);
  const std::string bare_md = fizzy::test::slurp(fs::path(out) / "REPORT.md");
  CHECK(bare_md.find("![fig4]") == std::string::npos);
  CHECK(bare_md.find("Fig. 4 (training curves): not drawn") != std::string::npos);
  CHECK(bare_md.find("![fig3](figures/fig3.png)") != std::string::npos);  // copied from the search stage
  const auto bare_report = nlohmann::json::parse(fizzy::test::slurp(fs::path(out) / "report.json"));
  CHECK(bare_report["figures_drawn"]["fig4"] == false);
  CHECK(bare_report["figures_drawn"]["fig3"] == true);
  const auto changed = s.fizzy("reproduce --budget quick --out '" + out + "'" +
                               std::string(sizes).replace(sizes.find("20"), 2, "30"));
  REQUIRE(changed.status == 0);
  CHECK(changed.err.find("optimize cached") != std::string::npos);
  CHECK(changed.err.find("train_ppo_original cached") != std::string::npos);
  CHECK(changed.err.find("eval_vmc_original running") != std::string::npos);

  // Kill points (issue 13): a training stage killed after its final checkpoint but before
  // its record says done completes from the checkpoint (its files restored from it); a
  // truncated record or cached result reruns that stage only.
  const std::string sizes30 = std::string(sizes).replace(sizes.find("20"), 2, "30");
  const fs::path train_dir = fs::path(out) / "stages" / "train_sac_original";
  const std::string progress = fizzy::test::slurp(train_dir / "progress.csv");
  auto record = nlohmann::json::parse(fizzy::test::slurp(train_dir / "stage.json"));
  record["complete"] = false;
  std::ofstream(train_dir / "stage.json") << record.dump();
  std::ofstream(train_dir / "progress.csv") << progress.substr(0, progress.size() / 2);
  fs::remove(train_dir / "summary.json");
  const fs::path eval_dir = fs::path(out) / "stages" / "eval_vmc_found";
  const std::string eval_result = fizzy::test::slurp(eval_dir / "result.json");
  std::ofstream(eval_dir / "result.json") << eval_result.substr(0, 10);
  const std::string opt_record = fizzy::test::slurp(fs::path(out) / "stages" / "optimize" / "stage.json");
  std::ofstream(fs::path(out) / "stages" / "fig2_vmc_found" / "stage.json") << opt_record.substr(0, 30);
  const auto killed = s.fizzy("reproduce --budget quick --out '" + out + "'" + sizes30);
  INFO(killed.err);
  REQUIRE(killed.status == 0);
  CHECK(killed.err.find("train_sac_original complete in its folder") != std::string::npos);
  CHECK(fizzy::test::slurp(train_dir / "progress.csv") == progress);
  CHECK(killed.err.find("eval_vmc_found running") != std::string::npos);
  CHECK(fizzy::test::slurp(eval_dir / "result.json") == eval_result);
  CHECK(killed.err.find("fig2_vmc_found running") != std::string::npos);
  CHECK(killed.err.find("optimize cached") != std::string::npos);
  CHECK(killed.err.find("eval_sac_found cached") != std::string::npos);
}
