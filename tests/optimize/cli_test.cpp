// `fizzy optimize` as a user runs it: benchmark JSON, bad input (exit 2, one line, nothing
// written), and a design search that is SIGKILLed mid-run and resumed to exactly the result
// of an uninterrupted run.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "common/io.hpp"
#include "tests/scratch.hpp"

namespace {

namespace fs = std::filesystem;

struct Run {
  int status = -1;
  std::string out, err;
};

// This test process's own folder (named with its pid): concurrent checkouts never collide.
const fizzy::test::ScratchDir& scratch() {
  static const fizzy::test::ScratchDir dir("optimize_cli");
  return dir;
}

// Runs `fizzy ARGS` through the shell, capturing stdout and stderr.
Run fizzy(const std::string& args) {
  const fs::path err_file = scratch().path("stderr.txt");
  const std::string cmd = std::string(FIZZY_EXE) + " " + args + " 2>" + err_file.string();
  Run r;
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  char buf[4096];
  std::size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.err = fizzy::read_text_file(err_file);
  return r;
}

fs::path fresh(const std::string& name) {
  const fs::path d = scratch().path(name);
  fs::remove_all(d);
  return d;
}

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// A small real search: 12 designs x 4 VMC trials per generation.
const std::string kSearch = "optimize --algorithm cmaes --population 12 --generations 6 --trials 4 "
                            "--seed 5 --threads 2 --no-plot";

TEST_CASE("fizzy optimize --benchmark prints evaluations and best_f", "[cli]") {
  const Run r = fizzy("optimize --benchmark sphere --dim 10 --target 1e-8 --seed 3 --no-active --json");
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j.at("best_f").get<double>() < 1e-8);
  CHECK(j.at("evaluations").get<long>() > 500);
  CHECK(j.at("evaluations").get<long>() < 2000);
  const Run b = fizzy("optimize --benchmark ellipsoid --dim 3 --target 1e-6 --algorithm LN_BOBYQA --json");
  REQUIRE(b.status == 0);
  CHECK(nlohmann::json::parse(b.out).at("best_f").get<double>() < 1e-6);
}

TEST_CASE("fizzy optimize rejects bad input with exit 2, one line, nothing written", "[cli]") {
  const fs::path dir = fresh("bad");
  for (const std::string& args :
       {std::string("--benchmark sphere --dim 0 --target 1e-8"),
        std::string("--benchmark sphere --dim -3 --target 1e-8"),
        std::string("--benchmark cigar --dim 3 --target 1e-8"),
        std::string("--benchmark sphere --dim 3 --target 1e-8 --algorithm GN_FOO"),
        "--benchmark sphere --dim 3 --target 1e-8 --out " + dir.string(),
        "--algorithm simplex --out " + dir.string(),
        "--population 1 --out " + dir.string(),
        "--generations 0 --out " + dir.string(),
        "--trials 0 --out " + dir.string(),
        "--sigma0 2 --out " + dir.string(),
        "--threads -1 --out " + dir.string(),
        "--design nosuchpreset --out " + dir.string(),
        "--contact sticky --out " + dir.string(),
        "--objective ppo --contact soft --out " + dir.string(),
        "--resume " + dir.string()}) {
    INFO(args);
    const Run r = fizzy("optimize " + args);
    CHECK(r.status == 2);
    CHECK(lines(r.err) == 1);
    CHECK(r.out.empty());
    CHECK_FALSE(fs::exists(dir));
  }
}

TEST_CASE("fizzy optimize refuses a conflicting or malformed resume", "[cli]") {
  const fs::path dir = fresh("conflict");
  REQUIRE(fizzy(kSearch + " --stop-after 1 --out " + dir.string()).status == 0);
  const std::string before = fizzy::read_text_file(dir / "checkpoint.json");
  for (const std::string& extra : {std::string("--population 20"), std::string("--seed 6"),
                                   std::string("--trials 5"), std::string("--algorithm GN_ISRES"),
                                   std::string("--no-active"), std::string("--design optimized")}) {
    INFO(extra);
    const Run r = fizzy("optimize --resume " + dir.string() + " " + extra);
    CHECK(r.status == 2);
    CHECK(lines(r.err) == 1);
  }
  CHECK(fizzy::read_text_file(dir / "checkpoint.json") == before);
  // A second run into the same folder without --resume is refused too.
  CHECK(fizzy(kSearch + " --out " + dir.string()).status == 2);
  fizzy::write_text_atomic(dir / "checkpoint.json", "[1, 2");
  CHECK(fizzy("optimize --resume " + dir.string()).status == 2);
}

TEST_CASE("fizzy optimize --contact: kept in the checkpoint, another refused on resume", "[cli][hybrid]") {
  const fs::path dir = fresh("contact");
  const std::string small = "optimize --algorithm cmaes --population 6 --generations 2 --trials 2 "
                            "--seed 5 --threads 2 --no-plot --contact hybrid --stop-after 1 --out ";
  const Run first = fizzy(small + dir.string());
  INFO(first.err);
  REQUIRE(first.status == 0);
  const std::string before = fizzy::read_text_file(dir / "checkpoint.json");
  const nlohmann::json ck = nlohmann::json::parse(before);
  CHECK(ck.at("settings").at("objective").at("contact") == "hybrid");
  const Run other = fizzy("optimize --resume " + dir.string() + " --contact rolling --no-plot");
  INFO(other.err);
  CHECK(other.status == 2);
  CHECK(lines(other.err) == 1);
  CHECK(other.err.find("contact") != std::string::npos);
  CHECK(fizzy::read_text_file(dir / "checkpoint.json") == before);
  // Without the flag the resume continues under the checkpoint's model.
  const Run same = fizzy("optimize --resume " + dir.string() + " --no-plot");
  INFO(same.err);
  CHECK(same.status == 0);
  // A malformed "contact" in the checkpoint: one line naming the file and the field.
  nlohmann::json bad = nlohmann::json::parse(fizzy::read_text_file(dir / "checkpoint.json"));
  bad["settings"]["objective"]["contact"] = "soft";
  fizzy::write_text_atomic(dir / "checkpoint.json", bad.dump());
  const Run malformed = fizzy("optimize --resume " + dir.string() + " --no-plot");
  CHECK(malformed.status == 2);
  CHECK(lines(malformed.err) == 1);
  CHECK(malformed.err.find("'" + (dir / "checkpoint.json").string() +
                           "' settings.objective: \"contact\" must be \"rolling\" or \"hybrid\"") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("fizzy optimize: a rolling checkpoint (no contact in its record, as before the hybrid default) resumes as rolling",
          "[cli][hybrid]") {
  const std::string small = "optimize --algorithm cmaes --population 6 --generations 2 --trials 2 "
                            "--seed 5 --threads 2 --no-plot";
  const fs::path straight = fresh("rolling_straight"), dir = fresh("rolling_resumed"), dflt = fresh("default");
  REQUIRE(fizzy(small + " --contact rolling --out " + straight.string()).status == 0);
  REQUIRE(fizzy(small + " --contact rolling --stop-after 1 --out " + dir.string()).status == 0);
  const nlohmann::json ck = nlohmann::json::parse(fizzy::read_text_file(dir / "checkpoint.json"));
  CHECK_FALSE(ck.at("settings").at("objective").contains("contact"));
  const Run resumed = fizzy("optimize --resume " + dir.string() + " --no-plot");
  INFO(resumed.err);
  REQUIRE(resumed.status == 0);
  CHECK(fizzy::read_text_file(dir / "best_design.json") == fizzy::read_text_file(straight / "best_design.json"));
  // A new run without the flag is the task's hybrid model's, and records it.
  REQUIRE(fizzy(small + " --out " + dflt.string()).status == 0);
  const nlohmann::json dk = nlohmann::json::parse(fizzy::read_text_file(dflt / "checkpoint.json"));
  CHECK(dk.at("settings").at("objective").at("contact") == "hybrid");
  for (const fs::path& d : {straight, dir, dflt}) fs::remove_all(d);
}

TEST_CASE("a SIGKILLed design search resumes to exactly the uninterrupted result", "[cli]") {
  const fs::path straight = fresh("straight");
  const Run s = fizzy(kSearch + " --json --out " + straight.string());
  REQUIRE(s.status == 0);

  const fs::path killed = fresh("killed");
  const std::string cmd = std::string(FIZZY_EXE) + " " + kSearch + " --out " + killed.string();
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    std::freopen("/dev/null", "w", stderr);
    execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Kill as soon as the first checkpoint exists (the run is then between generations 1 and 6).
  const auto t0 = std::chrono::steady_clock::now();
  while (!fs::exists(killed / "checkpoint.json") &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  kill(pid, SIGKILL);
  int st = 0;
  waitpid(pid, &st, 0);
  REQUIRE(WIFSIGNALED(st));  // it really was killed, not finished
  const auto ckpt = nlohmann::json::parse(fizzy::read_text_file(killed / "checkpoint.json"));
  CHECK(ckpt.at("state").at("generation").get<int>() < 6);

  const Run r = fizzy("optimize --resume " + killed.string() + " --json --no-plot");
  REQUIRE(r.status == 0);
  CHECK(fizzy::read_text_file(killed / "best_design.json") ==
        fizzy::read_text_file(straight / "best_design.json"));
  auto a = nlohmann::json::parse(r.out), b = nlohmann::json::parse(s.out);
  for (auto* j : {&a, &b}) {
    j->erase("wall_s");
    j->erase("out");
  }
  CHECK(a == b);
  // The written design is accepted by --design FILE.
  const Run e = fizzy("evaluate --controller vmc --design " + (killed / "best_design.json").string() +
                      " --trials 2 --seed 1 --json");
  CHECK(e.status == 0);
}

TEST_CASE("fizzy optimize draws Figure 3 and prints Table II", "[cli]") {
  const fs::path dir = fresh("figure");
  const Run r = fizzy("optimize --population 6 --generations 2 --trials 2 --seed 1 --out " + dir.string());
  REQUIRE(r.status == 0);
  CHECK(fs::file_size(dir / "figure3.png") > 1000);
  CHECK(r.out.find("Table II") != std::string::npos);
  CHECK(r.out.find("m_b (g)") != std::string::npos);
  CHECK(r.out.find("b (cm)") != std::string::npos);
  CHECK(lines(r.err) == 2);  // one progress line per generation
}

}  // namespace
