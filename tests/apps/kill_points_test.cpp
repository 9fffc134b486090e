// Kill points (issue 13, docs/reliability.md "Kills"): a training run and a design search
// are killed at every atomic file write they make — with the temporary file written but
// not renamed, and right after the rename (FIZZY_KILL_AT_WRITE, common/io.hpp) — and rerun
// as a user would (--resume when a checkpoint exists, else the same command). Every rerun
// must finish with complete files, no temporary left, and the result the kill allows:
// the uninterrupted one for the design search (it resumes bit-exactly) and for a training
// run that never committed a checkpoint; one result per committed checkpoint otherwise (a
// resumed training run draws fresh episodes, docs/learning.md).
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "tests/cli_runner.hpp"

using fizzy::test::CliRun;
using fizzy::test::CliScratch;
using fizzy::test::slurp;
namespace fs = std::filesystem;

namespace {

// Runs `fizzy args` with FIZZY_KILL_AT_WRITE=spec (the variable is the test process's own
// for the duration of the call; std::system passes it on).
CliRun fizzy_killed_at(const CliScratch& s, const std::string& spec, const std::string& args) {
  ::setenv("FIZZY_KILL_AT_WRITE", spec.c_str(), 1);
  CliRun r = s.fizzy(args);
  ::unsetenv("FIZZY_KILL_AT_WRITE");
  return r;
}

std::vector<std::string> temporaries(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.path().extension() == ".tmp") out.push_back(e.path().filename().string());
  }
  return out;
}

// Steps column of progress.csv: strictly increasing, ending at `last`.
void check_progress(const fs::path& csv, long last) {
  std::istringstream in(slurp(csv));
  std::string line;
  REQUIRE(std::getline(in, line));
  CHECK(line.rfind("steps,", 0) == 0);
  long prev = -1;
  int rows = 0;
  while (std::getline(in, line)) {
    const long steps = std::stol(line.substr(0, line.find(',')));
    CHECK(steps > prev);
    prev = steps;
    ++rows;
  }
  CHECK(rows >= 1);
  CHECK(prev == last);
}

// history.csv without its wall-clock column (the last): the numbers a resume must reproduce.
std::string without_wall_clock(const std::string& csv) {
  std::istringstream in(csv);
  std::string line, out;
  while (std::getline(in, line)) out += line.substr(0, line.rfind(',')) + "\n";
  return out;
}

}  // namespace

TEST_CASE("kill points: training killed at every file write finishes on the rerun", "[cli][reliability]") {
  CliScratch s("kill_train");
  const std::string run = "train --algorithm ppo --env pendulum --steps 4096 --envs 2 --checkpoint-every 1024"
                          " --log-every 1024 --no-plot --seed 1 --out ";
  const fs::path straight = s.path("straight");
  REQUIRE(s.fizzy(run + "'" + straight.string() + "'").status == 0);
  const std::string want_policy = slurp(straight / "policy.json");

  std::map<long, std::string> policy_after_resume_from;  // checkpoint steps -> policy.json
  int killed_runs = 0;
  for (const std::string mode : {"before", "after"}) {
    for (int k = 1;; ++k) {
      INFO("kill at write " << k << ":" << mode);
      const fs::path d = s.path("r_" + mode + std::to_string(k));
      const CliRun killed = fizzy_killed_at(s, std::to_string(k) + ":" + mode, run + "'" + d.string() + "'");
      if (killed.status == 0) break;  // fewer than k writes: every point has been tried
      REQUIRE((killed.status == -1 || killed.status == 128 + 9));  // really SIGKILLed, not an error exit
      ++killed_runs;
      long resumed_from = -1;
      CliRun rerun;
      if (fs::exists(d / "checkpoint.json")) {
        resumed_from = nlohmann::json::parse(slurp(d / "checkpoint.json")).at("trainer").at("steps").get<long>();
        rerun = s.fizzy("train --resume '" + d.string() + "' --out '" + d.string() + "' --steps 4096 --no-plot");
      } else {
        rerun = s.fizzy(run + "'" + d.string() + "'");
      }
      INFO(rerun.err);
      REQUIRE(rerun.status == 0);
      for (const char* f : {"config.json", "policy.json", "progress.csv", "checkpoint.json", "summary.json"}) {
        CHECK(fs::exists(d / f));
      }
      CHECK(temporaries(d).empty());
      const auto ck = nlohmann::json::parse(slurp(d / "checkpoint.json"));
      CHECK(ck.at("complete").get<bool>());
      CHECK(ck.at("trainer").at("steps").get<long>() == 4096);
      CHECK(nlohmann::json::parse(slurp(d / "summary.json")).at("steps").get<long>() == 4096);
      check_progress(d / "progress.csv", 4096);
      const std::string policy = slurp(d / "policy.json");
      if (resumed_from < 0 || resumed_from == 4096) {
        CHECK(policy == want_policy);  // rerun from scratch, or the final checkpoint restored
      } else {
        auto [it, first] = policy_after_resume_from.emplace(resumed_from, policy);
        if (!first) CHECK(policy == it->second);
      }
      fs::remove_all(d);
    }
  }
  // config, then (policy, progress, checkpoint) per checkpoint and the final summary: the
  // loop really walked through every write of both checkpoints.
  CHECK(killed_runs >= 2 * 8);
}

TEST_CASE("kill points: a design search killed at every file write reruns to the uninterrupted result",
          "[cli][reliability]") {
  CliScratch s("kill_search");
  const std::string search = "optimize --algorithm cmaes --population 6 --generations 3 --trials 2 --seed 5"
                             " --threads 1 --no-plot --json --out ";
  const fs::path straight = s.path("straight");
  const CliRun ref = s.fizzy(search + "'" + straight.string() + "'");
  REQUIRE(ref.status == 0);
  const std::string want_best = slurp(straight / "best_design.json");
  const std::string want_history = without_wall_clock(slurp(straight / "history.csv"));
  int killed_runs = 0;
  for (const std::string mode : {"before", "after"}) {
    for (int k = 1;; ++k) {
      INFO("kill at write " << k << ":" << mode);
      const fs::path d = s.path("r_" + mode + std::to_string(k));
      const CliRun killed = fizzy_killed_at(s, std::to_string(k) + ":" + mode, search + "'" + d.string() + "'");
      if (killed.status == 0) break;
      REQUIRE((killed.status == -1 || killed.status == 128 + 9));
      ++killed_runs;
      const CliRun rerun = fs::exists(d / "checkpoint.json")
                               ? s.fizzy("optimize --resume '" + d.string() + "' --no-plot --json")
                               : s.fizzy(search + "'" + d.string() + "'");
      INFO(rerun.err);
      REQUIRE(rerun.status == 0);
      CHECK(temporaries(d).empty());
      CHECK(slurp(d / "best_design.json") == want_best);
      CHECK(without_wall_clock(slurp(d / "history.csv")) == want_history);
      fs::remove_all(d);
    }
  }
  CHECK(killed_runs >= 2 * 3);  // at least one write per generation's checkpoint
}
