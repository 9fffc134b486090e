// `fizzy optimize --objective vmc|ppo` and `fizzy study proxy-fidelity` as users run them,
// alone and under `mpirun -n K` (K = 2, 3 on this machine with --oversubscribe): results
// byte-identical for any K, a run stopped under one K resumed under another to the
// uninterrupted result, bad input refused (exit 2, one line, nothing written).
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "common/folder_lock.hpp"
#include "tests/cli_runner.hpp"

namespace {

namespace fs = std::filesystem;
using fizzy::test::CliRun;
using fizzy::test::CliScratch;
using fizzy::test::count_lines;
using fizzy::test::slurp;

// `fizzy ARGS` under mpirun with K ranks (K = 0: no mpirun at all).
CliRun ranks(const CliScratch& s, int k, const std::string& args) {
  if (k == 0) return s.fizzy(args);
  // OpenMPI refuses root without these (containers run tests as root); --oversubscribe lets
  // three ranks share two cores. When a rank dies, mpirun sends the others SIGCONT, then
  // SIGTERM, then SIGKILL, odls_base_sigkill_timeout seconds apart (1 by default): rank 0's
  // one line is its answer to SIGTERM, so a rank 0 that does not run within that second is
  // killed without a word (with 0 it always is), the likely cause of the one failure of "A
  // rank that dies" at load 8. 5 s: a margin under load, for 8 s more per killed run (the two
  // waits are fixed), nothing for a run that ends normally.
  const std::string cmd = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 "
                          "OMPI_MCA_odls_base_sigkill_timeout=5 "
                          "mpirun --oversubscribe -n " + std::to_string(k) + " '" + FIZZY_EXE + "' " + args +
                          " >'" + s.path("stdout").string() + "' 2>'" + s.path("stderr").string() + "'";
  const int raw = std::system(cmd.c_str());
  CliRun r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = slurp(s.path("stdout"));
  r.err = slurp(s.path("stderr"));
  return r;
}

// history.csv without its wall_s column (wall time is not a result).
std::string history_without_wall(const fs::path& dir) {
  std::istringstream in(slurp(dir / "history.csv"));
  std::string line, out;
  while (std::getline(in, line)) out += line.substr(0, line.rfind(',')) + "\n";
  return out;
}

const std::string kVmcSearch = "optimize --population 7 --generations 4 --trials 3 --seed 3 --threads 1 --no-plot";
const std::string kPpoSearch =
    "optimize --objective ppo --ppo-steps 128 --ppo-envs 2 --ppo-trials 3 --population 4 --generations 2 "
    "--seed 8 --threads 1 --no-plot";
const std::string kStudyTail =
    " --path-designs 1 --path-population 4 --path-generations 1 "
    "--ppo-steps 128 --ppo-envs 2 --trials 4 --proxy-trials 2 --bootstrap 50 --seed 2 --threads 1 --no-plot";
const std::string kStudy = "study proxy-fidelity --designs 2" + kStudyTail;

}  // namespace

TEST_CASE("fizzy optimize and study reject bad new flags: exit 2, one line, nothing written", "[cli][experiments]") {
  CliScratch s("codesign_bad");
  const std::string out = s.path("run").string();
  for (const std::string& flags : {std::string("--objective foo"), std::string("--objective ppo --ppo-steps 0"),
                                   std::string("--objective ppo --ppo-trials 0"), std::string("--ppo-steps 100"),
                                   std::string("--objective ppo --trials 5"), std::string("--objective ppo --ppo-envs 0")}) {
    const CliRun r = s.fizzy("optimize --generations 1 " + flags + " --out " + out);
    INFO(flags << ": " << r.err);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK_FALSE(fs::exists(out));
  }
  for (const std::string& flags : {std::string("--designs -1"), std::string("--ppo-steps 0"), std::string("--trials 0"),
                                   std::string("--path-designs 20"), std::string("--designs 0 --path-designs 0")}) {
    const CliRun r = s.fizzy("study proxy-fidelity " + flags + " --out " + out);
    INFO(flags << ": " << r.err);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK_FALSE(fs::exists(out));
  }
  const CliRun none = s.fizzy("study proxy-fidelity --designs 3");
  CHECK(none.status == 2);
  CHECK(count_lines(none.err) == 1);
}

TEST_CASE("fizzy optimize and study refuse a folder another fizzy is writing", "[cli][experiments][reliability]") {
  // Held here as a running optimize would hold it (flock on DIR/.lock).
  CliScratch s("codesign_locked");
  const fs::path dir = s.path("busy");
  fs::create_directories(dir);
  {
    const fizzy::FolderLock held(dir, "--out");
    for (const std::string& cmd : {kVmcSearch + " --out " + dir.string(), kStudy + " --out " + dir.string()}) {
      const CliRun r = s.fizzy(cmd);
      INFO(cmd << ": " << r.err);
      CHECK(r.status == 2);
      CHECK(count_lines(r.err) == 1);
      CHECK(r.err.find("in use by another fizzy process") != std::string::npos);
      CHECK_FALSE(fs::exists(dir / "checkpoint.json"));
      CHECK_FALSE(fs::exists(dir / "study.json"));
    }
  }
  // Released (the writer ended): the same command runs.
  CHECK(s.fizzy(kVmcSearch + " --out " + dir.string()).status == 0);
}

TEST_CASE("study proxy-fidelity --contact: hybrid is the default, rolling keeps the old bytes; a resume keeps the study's model",
          "[cli][experiments][proxy_fidelity]") {
  CliScratch s("study_contact");
  const CliRun bad = s.fizzy(kStudy + " --contact soft --out " + s.path("bad").string());
  CHECK(bad.status == 2);
  CHECK(count_lines(bad.err) == 1);
  CHECK(bad.err.find("unknown contact model 'soft'") != std::string::npos);
  CHECK_FALSE(fs::exists(s.path("bad")));
  // No flag and --contact hybrid: the same files, byte for byte (the task's default).
  const fs::path plain = s.path("plain"), rolling = s.path("rolling"), hybrid = s.path("hybrid");
  REQUIRE(s.fizzy(kStudy + " --out " + plain.string()).status == 0);
  REQUIRE(s.fizzy(kStudy + " --contact hybrid --json --out " + hybrid.string()).status == 0);
  for (const char* f : {"study.json", "result.json", "designs.csv"}) {
    INFO(f);
    CHECK(slurp(plain / f) == slurp(hybrid / f));
  }
  CHECK(slurp(plain / "study.json").find("hybrid") != std::string::npos);
  std::vector<std::string> names_plain, names_hybrid;
  for (const auto& e : fs::directory_iterator(plain / "designs")) names_plain.push_back(e.path().filename().string());
  for (const auto& e : fs::directory_iterator(hybrid / "designs")) names_hybrid.push_back(e.path().filename().string());
  std::sort(names_plain.begin(), names_plain.end());
  std::sort(names_hybrid.begin(), names_hybrid.end());
  CHECK(names_plain == names_hybrid);
  // --contact rolling: the record of a study from before the flag (no "contact" in study.json).
  REQUIRE(s.fizzy(kStudy + " --contact rolling --out " + rolling.string()).status == 0);
  CHECK(slurp(rolling / "study.json").find("contact") == std::string::npos);
  // Resumed under the other model: exit 2, one line naming contact, nothing written.
  const std::string before = slurp(rolling / "result.json");
  const CliRun other = s.fizzy(kStudy + " --contact hybrid --resume " + rolling.string());
  CHECK(other.status == 2);
  CHECK(count_lines(other.err) == 1);
  CHECK(other.err.find("contact") != std::string::npos);
  CHECK(slurp(rolling / "result.json") == before);
  // Resumed without the flag: the study's own model, so a rolling study (as every study from
  // before the hybrid default) continues as rolling and writes the same result.
  const CliRun keep = s.fizzy(kStudy + " --resume " + rolling.string());
  INFO(keep.err);
  CHECK(keep.status == 0);
  CHECK(keep.out.find("contact") == std::string::npos);
  CHECK(slurp(rolling / "result.json") == before);
  const CliRun back = s.fizzy(kStudy + " --contact rolling --resume " + hybrid.string());
  CHECK(back.status == 2);
  CHECK(count_lines(back.err) == 1);
  CHECK(back.err.find("--contact rolling: the run in '" + hybrid.string() + "' is under --contact hybrid") !=
        std::string::npos);
  const CliRun same = s.fizzy(kStudy + " --resume " + hybrid.string());
  INFO(same.err);
  CHECK(same.status == 0);
  CHECK(same.out.find("contact hybrid") != std::string::npos);
}

#ifdef FIZZY_TEST_MPI
TEST_CASE("VMC design search: identical results for K = 1, 2, 3 ranks, and resumed under another K",
          "[cli][experiments][mpi]") {
  CliScratch s("codesign_vmc_mpi");
  const fs::path ref = s.path("k0");
  REQUIRE(ranks(s, 0, kVmcSearch + " --out " + ref.string()).status == 0);
  for (int k : {1, 2, 3}) {
    std::string name = "k";  // not "k" + to_string(k): GCC 12's -Wrestrict false positive there
    name += std::to_string(k);
    const fs::path d = s.path(name);
    const CliRun r = ranks(s, k, kVmcSearch + " --json --out " + d.string());
    INFO("K = " << k << ": " << r.err);
    REQUIRE(r.status == 0);
    CHECK(nlohmann::json::parse(r.out).at("ranks") == k);
    CHECK(history_without_wall(d) == history_without_wall(ref));
    CHECK(slurp(d / "best_design.json") == slurp(ref / "best_design.json"));
  }
  // Stopped after 2 generations under K = 2, resumed under K = 3.
  const fs::path part = s.path("part");
  REQUIRE(ranks(s, 2, kVmcSearch + " --stop-after 2 --out " + part.string()).status == 0);
  REQUIRE(ranks(s, 3, "optimize --resume " + part.string() + " --no-plot --threads 1").status == 0);
  CHECK(history_without_wall(part) == history_without_wall(ref));
  CHECK(slurp(part / "best_design.json") == slurp(ref / "best_design.json"));
}

// Lines of `text` starting with "fizzy:" (the launcher adds its own report around them).
std::vector<std::string> fizzy_lines(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("fizzy:", 0) == 0) out.push_back(line);
  }
  return out;
}

TEST_CASE("A rank that dies ends the run with one line saying how to continue; the run then finishes unchanged",
          "[cli][experiments][mpi]") {
  CliScratch s("codesign_rank_death");
  const fs::path ref = s.path("ref");
  REQUIRE(ranks(s, 0, kVmcSearch + " --out " + ref.string()).status == 0);
  // Rank 1 killed at its 3rd job (generation 2): generation 1's checkpoint is on disk.
  const fs::path late = s.path("late");
  setenv("FIZZY_KILL_RANK_AT_JOB", "1:3", 1);
  CliRun r = ranks(s, 2, kVmcSearch + " --out " + late.string());
  unsetenv("FIZZY_KILL_RANK_AT_JOB");
  INFO(r.err);
  CHECK(r.status != 0);
  std::vector<std::string> said = fizzy_lines(r.err);
  REQUIRE(said.size() == 1);
  CHECK(said[0].find("a rank died") != std::string::npos);
  CHECK(said[0].find("--resume " + late.string()) != std::string::npos);
  REQUIRE(ranks(s, 3, "optimize --resume " + late.string() + " --no-plot --threads 1").status == 0);
  CHECK(history_without_wall(late) == history_without_wall(ref));
  CHECK(slurp(late / "best_design.json") == slurp(ref / "best_design.json"));

  // Killed at its first job: nothing to resume yet, the advice is to rerun the same command.
  const fs::path early = s.path("early");
  setenv("FIZZY_KILL_RANK_AT_JOB", "1:1", 1);
  r = ranks(s, 2, kVmcSearch + " --out " + early.string());
  unsetenv("FIZZY_KILL_RANK_AT_JOB");
  CHECK(r.status != 0);
  said = fizzy_lines(r.err);
  REQUIRE(said.size() == 1);
  CHECK(said[0].find("rerun the same command") != std::string::npos);
  CHECK_FALSE(fs::exists(early / "checkpoint.json"));
  REQUIRE(ranks(s, 2, kVmcSearch + " --out " + early.string()).status == 0);
  CHECK(history_without_wall(early) == history_without_wall(ref));
}

TEST_CASE("PPO design search: identical for K = 1 and 2, resumed with the cache, conflicting resumes named",
          "[cli][experiments][mpi]") {
  CliScratch s("codesign_ppo_mpi");
  const fs::path ref = s.path("k0"), two = s.path("k2");
  REQUIRE(ranks(s, 0, kPpoSearch + " --out " + ref.string()).status == 0);
  const CliRun r2 = ranks(s, 2, kPpoSearch + " --out " + two.string());
  INFO(r2.err);
  REQUIRE(r2.status == 0);
  CHECK(history_without_wall(two) == history_without_wall(ref));
  CHECK(slurp(two / "best_design.json") == slurp(ref / "best_design.json"));
  // Each design's record (its training and evaluation) is the same whichever rank ran it
  // (records also hold wall times, which are not compared).
  int records = 0;
  for (const auto& f : fs::directory_iterator(ref / "designs")) {
    const auto a = nlohmann::json::parse(slurp(f.path()));
    const auto b = nlohmann::json::parse(slurp(two / "designs" / f.path().filename()));
    CHECK(a.at("job") == b.at("job"));
    CHECK(a.at("result").at("score") == b.at("result").at("score"));
    CHECK(a.at("result").at("summary") == b.at("result").at("summary"));
    ++records;
  }
  CHECK(records >= 2);
  CHECK(records <= 8);  // one per distinct design (4 x 2 candidates)

  // Conflicting resumes name the setting.
  CliRun bad = ranks(s, 0, "optimize --resume " + ref.string() + " --generations 3 --ppo-steps 256 --no-plot");
  CHECK(bad.status == 2);
  CHECK(count_lines(bad.err) == 1);
  CHECK(bad.err.find("training.steps") != std::string::npos);
  bad = ranks(s, 0, "optimize --resume " + ref.string() + " --generations 3 --objective vmc --no-plot");
  CHECK(bad.status == 2);
  CHECK(bad.err.find("--objective") != std::string::npos);
}

TEST_CASE("Proxy-fidelity study: identical for K = 1 and 3, reruns reuse records, resumes checked",
          "[cli][experiments][mpi]") {
  CliScratch s("codesign_study_mpi");
  const fs::path ref = s.path("k0"), three = s.path("k3");
  const CliRun r0 = ranks(s, 0, kStudy + " --json --out " + ref.string());
  INFO(r0.err);
  REQUIRE(r0.status == 0);
  const auto summary = nlohmann::json::parse(r0.out);
  CHECK(summary.at("designs") == 5);  // original, optimized, 1 path design, 2 LHS
  const CliRun r3 = ranks(s, 3, kStudy + " --out " + three.string());
  INFO(r3.err);
  REQUIRE(r3.status == 0);
  CHECK(slurp(three / "result.json") == slurp(ref / "result.json"));
  CHECK(slurp(three / "designs.csv") == slurp(ref / "designs.csv"));
  // A rank killed mid-study: one line says to resume (the settings are on disk from the
  // start); resumed under another K, the result is the uninterrupted one.
  const fs::path study = s.path("study");
  setenv("FIZZY_KILL_RANK_AT_JOB", "1:1", 1);
  CliRun r = ranks(s, 2, kStudy + " --out " + study.string());
  unsetenv("FIZZY_KILL_RANK_AT_JOB");
  CHECK(r.status != 0);
  const std::vector<std::string> said = fizzy_lines(r.err);
  REQUIRE(said.size() == 1);
  CHECK(said[0].find("--resume " + study.string()) != std::string::npos);
  CHECK_FALSE(fs::exists(study / "result.json"));
  REQUIRE(ranks(s, 1, kStudy + " --resume " + study.string()).status == 0);
  CHECK(slurp(study / "result.json") == slurp(three / "result.json"));
  // A resume trains nothing again and writes the same result.
  fs::remove(ref / "result.json");
  const CliRun again = ranks(s, 0, kStudy + " --resume " + ref.string());
  REQUIRE(again.status == 0);
  CHECK(slurp(ref / "result.json") == slurp(three / "result.json"));
  // Other settings: refused, named.
  const CliRun bad = ranks(s, 0, "study proxy-fidelity --designs 3" + kStudyTail + " --resume " + ref.string());
  CHECK(bad.status == 2);
  CHECK(count_lines(bad.err) == 1);
  CHECK(bad.err.find("designs = 3 (checkpoint: 2)") != std::string::npos);
  const CliRun exists = ranks(s, 0, kStudy + " --out " + ref.string());
  CHECK(exists.status == 2);
}
#endif
